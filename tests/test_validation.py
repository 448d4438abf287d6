"""The validation suite's machinery on its quickest scenes (short budgets)."""

from __future__ import annotations

import math

import pytest

from softfix_cli.config import load_scene
from softfix_cli.validation import CASES, validate

G = 9.81


def test_truths_follow_from_the_scene_parameters() -> None:
    truths = {c.name: c.truth(load_scene(c.config)) for c in CASES}
    assert truths["sphere_cup"] == pytest.approx(0.2 * G * 0.15)
    assert truths["sphere_notched_cup"] == pytest.approx(0.2 * G * (0.15 - 0.08))
    assert truths["sphere_box"] == math.inf
    assert truths["capsule_cup"] == pytest.approx(0.2 * G * 0.15)
    assert truths["chain_plate"] == 0.0
    assert truths["ring_peg"] == pytest.approx(0.102 * G * 0.13 / math.cos(math.pi / 16))
    assert truths["box_slot"] == pytest.approx(0.2 * G * 0.17)
    # pybullet_data's tray: the walls' inner top edge, by hand from traybox.urdf (θ the walls' tilt).
    theta = 0.575469961
    z_top = 0.059 + 0.01 * math.sin(theta) + 0.075 * math.cos(theta)
    assert truths["sphere_tray"] == pytest.approx(0.1 * G * (z_top + 0.03 - 0.045))


def test_validate_scores_the_quick_cases(tmp_path) -> None:
    quick = tuple(c for c in CASES if c.name in ("sphere_cup", "sphere_box", "chain_plate"))
    table = validate(("bitstar", "incremental"), time_limit=3.0, runs=1, out=tmp_path, jobs=2, cases=quick)
    assert len(table) == 12 and set(table["descent"]) == {True, False}
    by = {(r.scene, r.planner): r for r in table.itertuples() if r.descent}
    for planner in ("bitstar", "incremental"):
        cup = by[("sphere_cup", planner)]
        # The accuracy claims come from full `softfix validate` runs; this checks the scoring.
        assert cup.found == 1 and abs(cup.relative_error) < 0.1 and not cup.below_floor
        assert cup.ok == (cup.relative_error <= (0.02 if planner == "bitstar" else 0.05))
        assert by[("sphere_box", planner)].estimate_mean == math.inf and by[("sphere_box", planner)].ok
        assert by[("chain_plate", planner)].estimate_mean == 0.0 and by[("chain_plate", planner)].ok
    text = (tmp_path / "validation.md").read_text()
    assert "| sphere_cup | bitstar | on | 0.2943 |" in text
    assert "| sphere_cup | bitstar | off | 0.2943 |" in text
    assert (tmp_path / "validation.csv").is_file() and (tmp_path / "validation.parquet").is_file()
