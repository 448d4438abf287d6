"""The public API (`softfix_cli/__init__.py`): every name it lists is the one of its module, the
example in its docstring runs and finds the sphere-cup's closed-form escape energy, and importing
the package loads none of the heavy libraries."""

from __future__ import annotations

import ast
import contextlib
import importlib
import io
import subprocess
import sys
import textwrap

import softfix_cli
from tests.conftest import ROOT


def _type_checking_imports() -> dict[str, str]:
    """Name → module of the imports under `if TYPE_CHECKING:` in the package's __init__.py."""
    tree = ast.parse((ROOT / "softfix_cli" / "__init__.py").read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    return {alias.name: node.module for node in block.body if isinstance(node, ast.ImportFrom)
            for alias in node.names}  # fmt: skip


def test_every_public_name_is_listed_typed_and_the_one_of_its_module() -> None:
    homes = softfix_cli._HOMES
    assert set(softfix_cli.__all__) == set(homes) | {"__version__"}
    assert _type_checking_imports() == homes  # (what mypy sees is what is imported)
    for name, home in homes.items():
        assert getattr(softfix_cli, name) is getattr(importlib.import_module(f"softfix_cli.{home}"), name)
    namespace: dict[str, object] = {}
    exec("from softfix_cli import *", namespace)
    assert set(softfix_cli.__all__) <= set(namespace)


def test_an_unknown_name_is_an_attribute_error() -> None:
    try:
        softfix_cli.simulate  # noqa: B018 (the stage is simulate_scene)
    except AttributeError as exc:
        assert "'simulate'" in str(exc)
    else:
        raise AssertionError("softfix_cli.simulate should not exist")


def test_importing_the_package_and_its_cli_loads_no_heavy_library() -> None:
    heavy = "{'pybullet', 'ompl', 'matplotlib', 'pandas'}"
    code = f"import sys, softfix_cli, softfix_cli.cli; print(sorted({heavy} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


def test_the_docstring_example_runs_and_finds_the_closed_form_escape_energy(tmp_path) -> None:
    example = textwrap.dedent(softfix_cli.__doc__.split("For example:")[1].split("A name is imported")[0])
    example = example.replace('"configs/sphere_cup.yaml"', repr(str(ROOT / "configs" / "sphere_cup.yaml")))
    example = example.replace('"runs/sphere_cup"', repr(str(tmp_path / "sphere_cup")))
    assert len(example.strip().splitlines()) <= 12
    namespace: dict[str, object] = {}
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        exec(example, namespace)
    # m g H: the 0.2 kg sphere rises over the cup's 0.15 m wall (configs/sphere_cup.yaml), g = 9.81 m/s²
    truth = 0.2 * 9.81 * 0.15
    mean = float(namespace["escape"]["escape_energy"].mean())  # type: ignore[index]
    assert abs(mean - truth) <= 0.02 * truth  # (BIT*'s validation target)
    # Each frame's interval: the certified L (the bound stage's, analyze's default budget) at most the
    # truth, U the lowest escape energy of the frame's runs, and the gap (U − L) / U between them.
    intervals = softfix_cli.frame_intervals(namespace["escape"])  # type: ignore[arg-type]
    columns = ["frame", "lower_bound", "upper_bound", "gap", "caged", "trivial", "note", "state"]
    assert list(intervals.columns) == columns
    (row,) = intervals.itertuples()
    lowest = float(namespace["escape"]["escape_energy"].min())  # type: ignore[index]
    assert row.upper_bound == lowest and 0 < row.lower_bound <= truth and row.state == "bounded"
    assert row.gap == (lowest - row.lower_bound) / lowest and not row.caged
    assert "lower_bound" in printed.getvalue() and "upper_bound" in printed.getvalue()
    assert (tmp_path / "sphere_cup" / "report" / "index.html").is_file()
    assert str(tmp_path / "sphere_cup" / "report" / "index.html") in printed.getvalue()
