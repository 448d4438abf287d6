"""The pages people read, opened where they read them: a real run's report (`index.html`) and the
built manual, in headless Chromium (Debian's `chromium`, driven by Playwright's Python package).

On each page: every image loads (decoded by the browser, at the size its PNG header gives) and is
shown, nothing is written to the console as an error, no script throws, no request fails or goes
off the machine; the report's summary table holds the numbers read from escape.parquet; each
manual page has the headings, tables, images and API entries its Markdown source asks for. Every
internal link of the built manual resolves (a crawl of its HTML, no browser). Planted faults show
the checkers report what they should.

Without Chromium (or Playwright) the browser tests are skipped, saying how to get it; `.ci/run`
installs Chromium and sets SOFTFIX_REQUIRE_BROWSER=1, which makes a missing browser a failure.
"""

from __future__ import annotations

import base64
import functools
import html.parser
import http.server
import math
import os
import posixpath
import re
import shutil
import struct
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn
from urllib.parse import unquote, urlsplit

import numpy as np
import pandas as pd
import pytest

import softfix_cli as sf
from tests.conftest import ROOT

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page, Route

NO_BROWSER = "no Chromium: apt-get install chromium (.ci/run does)"
NO_PLAYWRIGHT = "no Playwright: pip install -e '.[dev]' (make install does)"
#: As root on a closed network: no sandbox (Playwright adds --no-sandbox), and none of Chromium's
#: own background connections (updates, sync), which this machine's network refuses.
CHROMIUM_FLAGS = [
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def find_chromium() -> str | None:
    """Debian's Chromium (`chromium`; `chromium-browser` elsewhere), or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _no_browser(reason: str) -> NoReturn:
    if os.environ.get("SOFTFIX_REQUIRE_BROWSER"):
        pytest.fail(f"{reason} (SOFTFIX_REQUIRE_BROWSER is set)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    chromium = find_chromium()
    if chromium is None:
        _no_browser(NO_BROWSER)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _no_browser(NO_PLAYWRIGHT)
    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        yield launched
        launched.close()


# ----------------------------------------------------------------------------- the checker

#: Each <img> of the page: its src as written, whether the browser finished it, the size it decoded
#: (px; 0 for an image that failed) and the size it is shown at (CSS px).
IMAGES_JS = """() => Array.from(document.images, (img) => {
    const box = img.getBoundingClientRect();
    return {src: img.getAttribute("src") || "", complete: img.complete, width: img.naturalWidth,
            height: img.naturalHeight, shown: box.width * box.height};
})"""


def _short(src: str) -> str:
    """A URL for a message (a data: URI cut short)."""
    return src[:57] + "..." if src.startswith("data:") and len(src) > 60 else src


def image_problems(images: list[dict[str, Any]]) -> list[str]:
    """What is wrong with a page's images (from IMAGES_JS): not loaded, or loaded but not shown."""
    problems = []
    for image in images:
        if not image["complete"] or image["width"] == 0:
            problems.append(f"image did not load: {_short(image['src'])}")
        elif image["shown"] == 0:
            problems.append(f"image not shown: {_short(image['src'])}")
    return problems


@contextmanager
def opened(browser: Browser, url: str, local: str, until: str = "load") -> Iterator[tuple[Page, list[str]]]:
    """The page at `url`, loaded (its images too; with `until="networkidle"`, also until no request
    has been open for 0.5 s), with the list of its problems: console errors, uncaught exceptions,
    failed requests and HTTP errors, requests that leave the machine (blocked: only `local` URLs,
    file: and data: go through) and images that did not load."""
    page = browser.new_page()
    problems: list[str] = []

    def console(message: Any) -> None:
        if message.type == "error":
            problems.append(f"console error: {message.text}")

    def response(answer: Any) -> None:
        if answer.status >= 400:
            problems.append(f"HTTP {answer.status}: {answer.url}")

    def only_local(route: Route) -> None:
        target = route.request.url
        if target.startswith((local, "data:", "file:")):
            route.continue_()
        else:
            problems.append(f"request off the machine: {target}")
            route.abort()

    page.on("console", console)
    page.on("pageerror", lambda error: problems.append(f"uncaught exception: {error}"))
    page.on("requestfailed", lambda r: problems.append(f"failed request: {_short(r.url)} ({r.failure})"))
    page.on("response", response)
    page.route("**/*", only_local)
    try:
        page.goto(url, wait_until=until)  # type: ignore[arg-type]
        problems += image_problems(page.evaluate(IMAGES_JS))
        yield page, problems
    finally:
        page.close()


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height (px) from a PNG's IHDR chunk."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR", "not a PNG"
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


# ----------------------------------------------------------------------------- the report


@pytest.fixture(scope="module")  # (after `browser`: no run is made where the browser tests are skipped)
def report_run(browser: Browser, tmp_path_factory: pytest.TempPathFactory) -> sf.RunDir:
    """A real run of the ring-hook demo, small: 3 frames of a 2 s drop (the ring above the hook,
    caught, hanging), both planners twice per frame with a work budget (the same numbers on any
    machine), kicks at one frame, and its report with the escape pictures."""
    scene = sf.load_scene(ROOT / "configs" / "ring_hook.yaml")
    scene = replace(scene, simulate=replace(scene.simulate, frames=3, duration=2.0))
    run = sf.simulate_scene(scene, tmp_path_factory.mktemp("report") / "ring_hook")
    sf.analyze_run(run, jobs=1, planners=("bitstar", "incremental"), runs=2, time_limit=600.0,
                   budget_states=5_000)  # fmt: skip
    sf.perturb_run(run, frames="1", energies=[0.5, 3.0], trials=3, jobs=1)
    sf.write_report(run)
    return run


SUMMARY_JS = """(title) => {
    const heading = Array.from(document.querySelectorAll("h2")).find((h) => h.textContent === title);
    let table = heading && heading.nextElementSibling;
    while (table && table.tagName !== "TABLE") table = table.nextElementSibling;
    if (!table) return null;
    const cells = (row) => Array.from(row.cells).flatMap((c) => Array(c.colSpan).fill(c.innerText.trim()));
    return {head: Array.from(table.tHead.rows[0].cells, (c) => c.innerText.trim()),
            rows: Array.from(table.tBodies[0].rows, cells),
            shown: table.getBoundingClientRect().height};
}"""


def _close(text: str, value: float) -> bool:
    """A number as the report prints it (4 significant digits) against the value it stands for."""
    return math.isclose(float(text), value, rel_tol=6e-4, abs_tol=1e-12)


def test_the_report_in_a_browser(browser: Browser, report_run: sf.RunDir) -> None:
    index = report_run.report / "index.html"
    with opened(browser, index.as_uri(), local=index.as_uri()) as (page, problems):
        assert problems == []
        assert page.title() == "softfix report: ring_hook"
        assert page.locator("h1").inner_text() == "Escape energies: ring_hook"
        images = page.evaluate(IMAGES_JS)
        summary = page.evaluate(SUMMARY_JS, "Summary")
        check = page.evaluate(SUMMARY_JS, "Perturbation cross-check")

    # Every picture the report stage wrote is on the page, as the browser decoded it.
    written = sorted(report_run.report.glob("*.png"))
    assert {p.name for p in written} >= {"energy_curves.png", "convergence.png", "perturbation.png"}
    assert any(p.name.startswith("critical_") for p in written)
    assert len(images) == len(written)
    decoded = sorted((image["width"], image["height"]) for image in images)
    assert decoded == sorted(png_size(p.read_bytes()) for p in written)
    for image in images:
        assert image["src"].startswith("data:image/png;base64,")  # one self-contained file
        assert (image["width"], image["height"]) == png_size(base64.b64decode(image["src"].split(",")[1]))

    # The summary: one row per frame and planner, the numbers of escape.parquet.
    assert summary is not None and summary["shown"] > 0
    column = {name: k for k, name in enumerate(summary["head"])}
    escape = pd.read_parquet(report_run.escape)
    frames = pd.read_parquet(report_run.frames)
    rows = {(row[column["frame"]], row[column["planner"]]): row for row in summary["rows"]}
    assert len(rows) == len(summary["rows"]) == escape.groupby(["frame", "planner"]).ngroups == 3 * 2
    assert {int(frame) for frame, _ in rows} == set(frames["frame"].astype(int))
    outcomes = set()
    for (frame, planner), runs in escape.groupby(["frame", "planner"]):
        row = rows[(str(frame), str(planner))]
        assert _close(row[column["start energy [J]"]], float(runs["start_energy"].mean()))
        energies = runs["escape_energy"].to_numpy(dtype=float)
        found = energies[np.isfinite(energies)]
        assert row[column["runs found / runs"]] == f"{len(found)} / {len(runs)}"
        mean, std = row[column["escape energy mean [J]"]], row[column["escape energy std [J]"]]
        if len(found):
            assert _close(mean, float(np.mean(found))) and _close(std, float(np.std(found)))
            outcomes.add("zero" if np.mean(found) == 0 else "lifted")
        else:
            assert mean == std == "no escape found"
            outcomes.add("none")
    assert outcomes == {"zero", "lifted", "none"}  # (the three frames: above the hook, caught, hanging)

    # The cross-check of the kicks at frame 1.
    assert check is not None and check["shown"] > 0
    assert [row[0] for row in check["rows"]] == ["1"]
    assert check["rows"][0][check["head"].index("kicks")] == str(2 * 3)


def _plant(page: str) -> str:
    """The report with faults planted: the first image's bytes broken, the second linked to a file
    that is not there, the third hidden, a script that logs an error, one that throws and a
    stylesheet from off the machine."""
    first, second, third = re.findall(r'<img src="(data:[^"]+)"', page)[:3]
    page = page.replace(first, first[:40] + "AAAA" + first[60:200], 1)
    page = page.replace(second, "missing.png", 1)
    page = page.replace(f'src="{third}"', f'style="display: none" src="{third}"', 1)
    planted = (
        '<link rel="stylesheet" href="https://fonts.invalid/roboto.css">'
        "<script>console.error('planted error')</script><script>null.planted()</script>"
    )
    return page.replace("</head>", planted + "</head>", 1)


def test_the_checker_reports_planted_faults(browser: Browser, report_run: sf.RunDir, tmp_path: Path) -> None:
    page = (report_run.report / "index.html").read_text(encoding="utf-8")
    broken = tmp_path / "index.html"
    broken.write_text(_plant(page), encoding="utf-8")
    with opened(browser, broken.as_uri(), local=broken.as_uri()) as (_, problems):
        found = list(problems)
    said = "\n".join(found)
    assert len([p for p in found if p.startswith("image did not load")]) == 2, said
    assert "image did not load: missing.png" in found
    assert len([p for p in found if p.startswith("image not shown: data:image/png")]) == 1, said
    assert "console error: planted error" in found
    assert any(p.startswith("uncaught exception:") and "planted" in p for p in found), said
    assert "request off the machine: https://fonts.invalid/roboto.css" in found
    assert any(p.startswith("failed request:") and "missing.png" in p for p in found), said


# ----------------------------------------------------------------------------- the manual


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The manual built as `make docs` builds it (`mkdocs build --strict`), into a temporary folder,
    from the committed pages (tests/test_docs_reference.py checks the generated ones are current)."""
    pytest.importorskip("mkdocs", reason="no MkDocs: pip install -e '.[docs]' (make install does)")
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return out


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 (the base class's name)
        pass


@pytest.fixture(scope="module")
def served(site: Path) -> Iterator[str]:
    """The built manual served on 127.0.0.1 (its search needs http:, not file:); the base URL."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(site)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        thread.join()
        server.server_close()


class _Links(html.parser.HTMLParser):
    """The href/src values and the ids (and <a name>s) of one HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.links: list[str] = []
        self.ids: set[str] = set()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value is None:
                continue
            if name in ("href", "src"):
                self.links.append(value)
            elif name == "id" or (tag == "a" and name == "name"):
                self.ids.add(value)


#: MkDocs' page for a missing address: a server shows it at any depth, so its links start at the
#: server's root.
NOT_FOUND = "404.html"


def broken_links(site: Path) -> list[str]:
    """Every link between the site's own files that does not resolve: a file that is not there, an
    anchor the target page lacks, or a link from the server's root (`/...`, broken wherever the
    site is not served at the root; but for NOT_FOUND's, which resolve from the site's root). Links
    with a scheme (https:, mailto:, data:) are not followed."""
    pages: dict[str, _Links] = {}
    for path in sorted(site.rglob("*.html")):
        parsed = _Links()
        parsed.feed(path.read_text(encoding="utf-8"))
        pages[path.relative_to(site).as_posix()] = parsed
    problems = []
    for name, parsed in pages.items():
        for link in parsed.links:
            parts = urlsplit(link)
            if parts.scheme or parts.netloc:
                continue
            here = posixpath.dirname(name)
            if parts.path.startswith("/"):
                if name != NOT_FOUND:
                    problems.append(f"{name}: {link} (from the server's root)")
                    continue
                here = "/"
            target = posixpath.normpath(posixpath.join(here, unquote(parts.path))).lstrip("/")
            if parts.path and (parts.path.endswith("/") or (site / target).is_dir()):
                target = posixpath.join(target, "index.html")
            if not parts.path:
                target = name
            if target.startswith("..") or not (site / target).is_file():
                problems.append(f"{name}: {link} (no file {target})")
            elif parts.fragment and target in pages and unquote(parts.fragment) not in pages[target].ids:
                problems.append(f"{name}: {link} (no #{parts.fragment} in {target})")
    return problems


def test_every_internal_link_of_the_built_manual_resolves(site: Path) -> None:
    assert len(list(site.rglob("*.html"))) > 10
    assert broken_links(site) == []


def test_the_link_crawler_reports_planted_faults(tmp_path: Path) -> None:
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "index.html").write_text('<h1 id="here">b</h1><a href="../index.html#top">up</a>')
    (tmp_path / "index.html").write_text(
        '<a id="top" href="b/">b</a> <a href="b/#here">b here</a> <a href="#top">top</a>'
        '<a href="https://example.org/x">out</a> <img src="b/missing.png"> <a href="b/#gone">anchor</a>'
        '<link href="/assets/site.css">'
    )
    (tmp_path / NOT_FOUND).write_text('<a href="/b/#here">b</a> <a href="/b/gone/">gone</a>')
    assert broken_links(tmp_path) == [
        "404.html: /b/gone/ (no file b/gone/index.html)",
        "index.html: b/missing.png (no file b/missing.png)",
        "index.html: b/#gone (no #gone in b/index.html)",
        "index.html: /assets/site.css (from the server's root)",
    ]


def _plain(heading: str) -> str:
    """A Markdown heading's text as the page shows it (no `code` marks)."""
    return heading.replace("`", "").strip()


TABLE_RULE = re.compile(r"^\|(\s*:?-+:?\s*\|)+\s*$", re.M)
PAGE_JS = """() => {
    const text = (e) => e.textContent.replace(/¶$/, "").trim();
    const article = document.querySelector("article");
    return {h1: Array.from(article.querySelectorAll("h1"), text),
            h2: Array.from(article.querySelectorAll("h2"), text),
            tables: Array.from(article.querySelectorAll("table"), (t) => t.getBoundingClientRect().height),
            images: article.querySelectorAll("img").length,
            ids: Array.from(article.querySelectorAll("[id]"), (e) => e.id),
            first_cells: Array.from(article.querySelectorAll("table tbody tr"),
                                    (row) => row.cells[0].innerText.trim())};
}"""
#: The pages opened: home, the config reference, the method, the API, and each page with pictures.
MANUAL_PAGES = ["index.md", "reference/config.md", "method.md", "api.md", "examples.md", "paper.md",
                "perturbation.md"]  # fmt: skip


def _url_path(source: str) -> str:
    """Where MkDocs puts a page (directory URLs): index.md → '', method.md → 'method/'."""
    stem = source.removesuffix(".md")
    return "" if stem == "index" else stem.removesuffix("/index") + "/"


def _api_entries(markdown: str) -> list[str]:
    """The objects an API page documents: each `::: module` and its listed members."""
    entries = []
    for match in re.finditer(r"^::: (\S+)\n((?:    .*\n)*)", markdown, re.M):
        entries.append(match.group(1))
        members = re.search(r"members: \[([^\]]*)\]", match.group(2))
        if members:
            entries += [f"{match.group(1)}.{m.strip()}" for m in members.group(1).split(",")]
    return entries


@pytest.mark.parametrize("source", MANUAL_PAGES)
def test_a_manual_page_in_a_browser(browser: Browser, served: str, site: Path, source: str) -> None:
    markdown = (ROOT / "docs" / source).read_text(encoding="utf-8")
    url = served + _url_path(source)
    # The home page waits until the network is quiet, so that the late requests and errors of the
    # theme's scripts (its search worker fetches and indexes the site after loading) are seen too;
    # they are the same on every page, which the others then skip.
    until = "networkidle" if source == "index.md" else "load"
    with opened(browser, url, local=served, until=until) as (page, problems):
        assert problems == []
        seen = page.evaluate(PAGE_JS)
        images = page.evaluate(IMAGES_JS)
    # The headings, tables and pictures the Markdown asks for (read from the source, not the site).
    assert seen["h1"] == [_plain(re.search(r"^# (.+)$", markdown, re.M).group(1))]  # type: ignore[union-attr]
    assert set(map(_plain, re.findall(r"^## (.+)$", markdown, re.M))) <= set(seen["h2"])
    if ":::" not in markdown:  # (mkdocstrings' tables are its own)
        assert len(seen["tables"]) == len(TABLE_RULE.findall(markdown))
    assert all(height > 0 for height in seen["tables"])
    assert seen["images"] == markdown.count("![")
    for image in images:
        if not image["src"].startswith("data:"):
            file = site / posixpath.normpath(posixpath.join(_url_path(source), image["src"]))
            assert (image["width"], image["height"]) == png_size(file.read_bytes()), image["src"]
    assert set(_api_entries(markdown)) <= set(seen["ids"])
    if source == "api.md":
        assert len(_api_entries(markdown)) > 10 and "softfix_cli.analyze_run" in seen["ids"]
    if source == "reference/config.md":  # every key's row of the generated reference is on the page
        keys = re.findall(r"^\| `([^`]+)` \|", markdown, re.M)
        assert len(keys) > 50 and seen["first_cells"] == keys
