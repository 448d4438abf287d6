"""MkDocs hooks: the repository's own files, linked from the manual, are part of the site.

The manual's pages link to files outside docs/ by their relative path in the repository —
`../benchmarks/RESULTS.md`, `../CHANGELOG.md`, `../configs/ring_hook.yaml` — so that the links work
where the Markdown is read as it is (GitHub, an editor). MkDocs knows only docs/: `on_files` adds
each such file that exists (and, for Markdown files, the files they link to in turn) to the site
under repo/, rendered as a page if it is Markdown and copied if not, and `on_page_markdown`
rewrites the links to point there. A link to a file that does not exist is left as it is, so
`mkdocs build --strict` fails on it as on any broken link.
"""

from __future__ import annotations

import posixpath
import re
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DOCS = "docs"
#: Where the repository's files go in the site.
PREFIX = "repo"
#: Inline links and images: [text](target) and ![alt](target), with an optional "title".
LINK = re.compile(r"(!?\[[^\]]*\]\()([^)\s#]+)(#[^)\s]*)?(\s+\"[^\"]*\")?\)")
SKIP = re.compile(r"^([a-z][a-z0-9+.-]*:|/|#)", re.IGNORECASE)


def _real_of_uri(src_uri: str) -> str:
    """The repository path of the file behind a site source URI."""
    if src_uri.startswith(PREFIX + "/"):
        return src_uri[len(PREFIX) + 1 :]
    return f"{DOCS}/{src_uri}"


def _target(real_page: str, link: str) -> str | None:
    """The repository path a relative link of the page at `real_page` names (None: not relative,
    or outside the repository)."""
    if SKIP.match(link):
        return None
    path = posixpath.normpath(posixpath.join(posixpath.dirname(real_page), link))
    return None if path.startswith("..") else path


def _uri_of_real(real: str) -> str:
    return real[len(DOCS) + 1 :] if real.startswith(DOCS + "/") else f"{PREFIX}/{real}"


def _outside(real: str) -> bool:
    """A file of the repository outside docs/ that exists (and is no build output)."""
    return (
        not real.startswith(DOCS + "/")
        and not real.startswith(("site/", ".venv/", ".git/"))
        and (ROOT / real).is_file()
    )


def on_files(files: Any, *, config: Any) -> Any:
    from mkdocs.structure.files import File

    queue = [(f.src_uri, Path(f.abs_src_path)) for f in files.documentation_pages()]
    added: set[str] = set()
    while queue:
        src_uri, abs_path = queue.pop()
        real_page = _real_of_uri(src_uri)
        for match in LINK.finditer(abs_path.read_text(encoding="utf-8")):
            real = _target(real_page, match.group(2))
            if real is None or not _outside(real) or real in added:
                continue
            added.add(real)
            uri = _uri_of_real(real)
            files.append(File.generated(config, uri, abs_src_path=str(ROOT / real)))
            if real.endswith(".md"):
                queue.append((uri, ROOT / real))
    return files


def on_page_markdown(markdown: str, *, page: Any, config: Any, files: Any) -> str:
    src_uri = page.file.src_uri
    real_page = _real_of_uri(src_uri)

    def rewrite(match: re.Match[str]) -> str:
        real = _target(real_page, match.group(2))
        if real is None or not (real.startswith(DOCS + "/") or _outside(real)):
            return match.group(0)
        link = posixpath.relpath(_uri_of_real(real), posixpath.dirname(src_uri) or ".")
        return f"{match.group(1)}{link}{match.group(3) or ''}{match.group(4) or ''})"

    return LINK.sub(rewrite, markdown)
