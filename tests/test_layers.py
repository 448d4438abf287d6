"""The layer check (tests/layers.py, run by `make lint`): the package passes it, and a copy of the
package with an import planted against the layering fails it, naming both modules and layers."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT
from tests.layers import LAYERS, check, layer_of, module_names

PACKAGE = ROOT / "softfix_cli"


def planted(tmp_path: Path, module: str, text: str) -> Path:
    """A copy of softfix_cli with `text` appended to `module` (a path inside the package)."""
    copy = tmp_path / "softfix_cli"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    path = copy / module
    path.write_text(path.read_text() + text if path.exists() else text)
    return copy


def test_the_package_keeps_its_layers() -> None:
    assert check(PACKAGE) == []


def test_every_module_is_in_a_layer_and_every_layer_has_modules() -> None:
    layers = {layer_of(name) for name in module_names(PACKAGE)}
    assert layers == set(range(len(LAYERS)))


@pytest.mark.parametrize(
    ("module", "text", "importer", "imported", "layers"),
    [
        # the import frames.py once had: the frames table computed energies with the physics' model
        ("scene/frames.py", "\nfrom ..physics.energy import EnergyModel  # noqa\n",
         "softfix_cli.scene.frames", "softfix_cli.physics.energy", ("scene", "physics")),
        # one inside a function counts as much as one at the top
        ("physics/world.py", "\n\ndef planted() -> None:\n    from ..runs.rundir import RunDir  # noqa\n",
         "softfix_cli.physics.world", "softfix_cli.runs.rundir", ("physics", "runs")),
        # and one under TYPE_CHECKING
        ("runs/taskstore.py", "\nif TYPE_CHECKING:\n    from ..stages.analyze import analyze_run  # noqa\n",
         "softfix_cli.runs.taskstore", "softfix_cli.stages.analyze", ("runs", "stages")),
        # an absolute import of the public API from a stage
        ("stages/verify.py", "\nfrom softfix_cli import __version__  # noqa\n", "softfix_cli.stages.verify",
         "softfix_cli", ("stages", "cli")),
    ],
)  # fmt: skip
def test_an_upward_import_fails_naming_both_modules_and_layers(
    tmp_path, module, text, importer, imported, layers
) -> None:
    problems = check(planted(tmp_path, module, text))
    low, high = layers
    said = [p for p in problems if f"{importer} (layer {low}) imports {imported} (layer {high})" in p]
    assert len(said) == 1, problems
    assert f"softfix_cli/{module}:" in said[0]  # (and the line: where to look)


def test_a_circle_sideways_fails(tmp_path) -> None:
    # scene/config.py imports scene/assets/; assets/ importing config would close a circle
    problems = check(planted(tmp_path, "scene/assets/search.py", "\nfrom ..config import Scene  # noqa\n"))
    assert len(problems) == 1, problems
    assert "circle in softfix_cli.scene" in problems[0]
    assert "softfix_cli.scene.assets -> softfix_cli.scene.config" in problems[0]


def test_a_circle_between_two_modules_of_a_layer_fails(tmp_path) -> None:
    # analyze imports bound (the lower bounds, inside a function); bound importing analyze would
    # close a circle
    text = "\n\ndef planted() -> None:\n    from .analyze import analyze_run  # noqa\n"
    problems = check(planted(tmp_path, "stages/bound.py", text))
    assert len(problems) == 1, problems
    circle = " -> ".join(f"softfix_cli.stages.{m}" for m in ("analyze", "bound", "analyze"))
    assert circle in problems[0]


def test_a_module_outside_every_layer_fails(tmp_path) -> None:
    problems = check(planted(tmp_path, "helpers.py", '"""Planted."""\n'))
    assert len(problems) == 1 and "softfix_cli.helpers is in no layer" in problems[0]


def test_a_folder_without_its_init_fails(tmp_path) -> None:
    copy = planted(tmp_path, "runs/__init__.py", "")
    (copy / "runs" / "__init__.py").unlink()
    problems = check(copy)
    assert len(problems) == 1 and "runs: a folder of modules without __init__.py" in problems[0]


def test_make_lint_runs_the_check_and_fails_on_a_bad_import(tmp_path) -> None:
    copy = planted(tmp_path, "scene/frames.py", "\nfrom ..physics.energy import EnergyModel  # noqa\n")
    script = ROOT / "tests" / "layers.py"
    bad = subprocess.run([sys.executable, str(script), str(copy)], capture_output=True, text=True)
    assert bad.returncode == 1 and "softfix_cli.physics.energy (layer physics)" in bad.stderr
    good = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
    assert good.returncode == 0, good.stderr
    assert "layers.py" in (ROOT / "Makefile").read_text()
