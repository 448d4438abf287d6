"""PyBullet for softfix: imported once with its build banner silenced, and what it prints heard.

PyBullet's C++ code writes to the process's standard output and error directly (its banner at
import, the reason a URDF failed to load), where Python cannot catch it. `captured()` points both
file descriptors at a temporary file for the length of a block and hands back what was written,
so the banner goes nowhere and a load error can name its cause in softfix's one-line message.
Every softfix module that needs PyBullet imports `pb` from here.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import sys
import tempfile
from collections.abc import Iterator

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def captured() -> Iterator[list[str]]:
    """Capture what C code writes to file descriptors 1 and 2 inside the block; the yielded list
    holds its lines afterwards."""
    lines: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile() as sink:
        saved = os.dup(1), os.dup(2)
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            _LIBC.fflush(None)  # C's buffered stdout must reach the file, not the restored terminal
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            lines.extend(line for line in sink.read().decode(errors="replace").splitlines() if line.strip())


def reason(lines: list[str]) -> str:
    """The cause PyBullet gave for a failure, from what it printed: its first error message (and a
    file it could not find, which it reports only as a warning)."""
    text = " ".join(lines)
    parts = re.split(r"(b3(?:Error|Warning)\[[^\]]*\]:)", text)
    errors, missing = [], []
    for marker, message in zip(parts[1::2], parts[2::2]):
        message = " ".join(message.split())
        if "cannot find" in message:
            missing.append(message)
        elif marker.startswith("b3Error") and message:
            errors.append(message)
    found = "; ".join(missing[:1] + errors[:1])
    return found or (" ".join(text.split())[-200:] if text else "no reason given")


with captured():
    import pybullet as pb  # noqa: E402 (inside the capture: its banner)

__all__ = ["pb", "captured", "reason"]
