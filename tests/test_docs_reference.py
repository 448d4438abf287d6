"""The manual's generated references (docs/reference/) say what the code does: regenerated, they
are the committed pages; every scene key the YAML reader allows and every command-line option the
Typer app has appears in them; and a new option or a stale page is caught."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

import typer

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "docs" / "reference"


def _generator() -> ModuleType:
    spec = importlib.util.spec_from_file_location("gen_reference", ROOT / "docs" / "gen_reference.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("gen_reference", gen)
    spec.loader.exec_module(gen)
    return gen


GEN = _generator()


def test_the_committed_pages_are_what_the_code_gives(tmp_path: Path) -> None:
    assert GEN.main([str(tmp_path)]) == 0
    for name in GEN.PAGES:
        fresh = (tmp_path / name).read_text(encoding="utf-8")
        committed = (REFERENCE / name).read_text(encoding="utf-8")
        assert committed == fresh, f"docs/reference/{name} is out of date with the code: run `make docs`"


def _sections(page: str) -> dict[str, str]:
    """A page's text under each `## heading`, by heading."""
    parts = re.split(r"^## (.+)$", page, flags=re.M)
    return {parts[k].strip("` "): parts[k + 1] for k in range(1, len(parts) - 1, 2)}


def test_every_scene_key_is_in_the_config_reference() -> None:
    sections = _sections((REFERENCE / "config.md").read_text(encoding="utf-8"))
    config = GEN.module(GEN.CONFIG_MODULE)
    for section in GEN.SECTIONS:
        text = sections[section.path]
        keys = GEN.allowed_keys(section)
        assert keys, section.path
        for key in keys:
            rows = [line for line in text.splitlines() if line.startswith(f"| `{key}` |")]
            assert len(rows) == 1, f"{section.path}.{key} is not in docs/reference/config.md"
        # Each declared range's unit is in its key's row (the range the reader enforces).
        cls = getattr(config, section.cls)
        for name, field in cls.__dataclass_fields__.items():
            rng = field.metadata.get("range")
            if rng is not None and rng.unit and name in keys:
                (row,) = [line for line in text.splitlines() if line.startswith(f"| `{name}` |")]
                assert row.rstrip(" |").endswith(rng.unit), (section.path, name, row)


def test_every_command_and_option_is_in_the_command_reference() -> None:
    page = (REFERENCE / "commands.md").read_text(encoding="utf-8")
    sections = _sections(page)
    group = typer.main.get_command(GEN.module(GEN.CLI_MODULE).app)
    root = group.context_class(group, info_name="softfix")
    names = group.list_commands(root)
    assert {"simulate", "analyze", "report", "verify", "validate", "perturb", "replay"} <= set(names)
    for name in names:
        # (the first cell of each row: how the argument or option is written, e.g. `--a / --no-a`)
        rows = sections[f"softfix {name}"].splitlines()
        cells = [line.split(" | ")[0] for line in rows if line.startswith("| `")]
        for param in group.get_command(root, name).params:
            for opt in [*param.opts, *param.secondary_opts]:
                shown = opt if opt.startswith("-") else param.name
                token = re.compile(rf"(?<![\w-]){re.escape(shown)}(?![\w-])")
                assert any(token.search(cell) for cell in cells), f"softfix {name} {shown} is not documented"


def test_an_option_added_to_the_app_appears_in_its_page() -> None:
    app = typer.Typer()

    @app.command()
    def knead(
        depth: float = typer.Option(0.25, "--dough-depth", help="How deep to press, in m."),
        folds: int = typer.Option(3, "--folds", help="Times to fold."),
    ) -> None:
        """Knead the dough."""

    @app.command()
    def rest() -> None:
        """Let it rest."""

    page = GEN.commands_page(app)
    sections = _sections(page)
    (row,) = [line for line in sections["softfix knead"].splitlines() if "--dough-depth" in line]
    assert row == "| `--dough-depth <float>` | 0.25 | How deep to press, in m. |"
    assert "| `--folds <int>` | 3 | Times to fold. |" in page
    assert "Let it rest." in sections["softfix rest"]


def test_a_stale_page_is_reported(tmp_path: Path) -> None:
    assert GEN.main([str(tmp_path)]) == 0
    assert GEN.main(["--check", str(tmp_path)]) == 0
    page = tmp_path / "commands.md"
    text = page.read_text(encoding="utf-8")
    page.write_text(text.replace("| `--force` |", "| `--forced` |"), encoding="utf-8")
    assert GEN.main(["--check", str(tmp_path)]) == 1
