"""The softfix version (in every table's metadata and every task's key) and a digest of its source
code (in every task's key): a bottom module, so the stages read them without importing the
package's public API."""

from __future__ import annotations

import hashlib
from functools import cache
from pathlib import Path

__version__ = "0.3.12"


def sources_digest(root: Path) -> str:
    """A SHA-256 hex digest of the Python sources under `root`: every `*.py` file's path relative to
    `root` and its bytes, in sorted order (compiled files and data are left out)."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py"), key=lambda p: p.relative_to(root).as_posix()):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


@cache
def source_digest() -> str:
    """`sources_digest` of softfix's own package, computed once per process. A task's key holds it
    beside the version, so that an analysis never resumes from results that other code computed —
    an edited checkout still numbered as before, say (`make paper` after a change of a planner)."""
    return sources_digest(Path(__file__).resolve().parent)
