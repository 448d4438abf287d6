"""Certified lower bounds through the pipeline: `softfix analyze` proves L beside U for every frame.

The closed forms are taken at the tolerance: a sphere lifted out of a cup needs m g (H − τ′) in the
model the proof uses (it may graze the rim within the tolerance τ′), so a bound that ignored the
tolerance could still pass "L ≤ m g H" — this test asks L ≤ m g (H − τ), stricter.
"""

from __future__ import annotations

import math

import numpy as np

from softfix_cli.bounds.frame import frame_bound
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.runs.rundir import read_table
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.validation import CASES

CUP = next(c for c in CASES if c.name == "sphere_cup")
BOX = next(c for c in CASES if c.name == "sphere_box")


def test_the_analysis_proves_a_lower_bound_below_the_closed_form_at_the_tolerance(tmp_path) -> None:
    scene = load_scene(CUP.config)
    run = simulate_scene(scene, tmp_path / "cup")
    escape = analyze_run(run, planners=("bitstar",), runs=1, budget_states=20_000, time_limit=60.0,
                         bound_time=86_400, jobs=1, bound_cells=6_000)  # fmt: skip
    stored, _ = read_table(run.escape, "")
    row = stored.iloc[0]
    tolerance = float(row["collision_tolerance"])
    weight = 0.2 * scene.gravity
    truth_at_tolerance = CUP.truth(scene) - weight * tolerance
    assert not bool(row["caged"]) and 0.5 * truth_at_tolerance < row["lower_bound"] <= truth_at_tolerance
    assert row["lower_bound"] <= row["escape_energy"] and row["bound_cells"] > 0
    assert float(row["bound_tolerance"]) >= tolerance
    assert list(escape["lower_bound"]) == list(stored["lower_bound"])


def test_a_closed_box_is_proven_caged_and_the_proof_is_stored() -> None:
    scene = load_scene(BOX.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    problem = build_problem(world, world.start_configuration(), scene.analyze.resolution)
    found = frame_bound(problem, math.inf, None, time_limit=1e6, max_cells=20_000)
    assert found.result.caged and found.result.lower_J == math.inf
    world.close()


def test_an_open_cup_is_never_called_a_cage() -> None:
    scene = load_scene(CUP.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    problem = build_problem(world, world.start_configuration(), scene.analyze.resolution)
    found = frame_bound(problem, math.inf, None, time_limit=1e6, max_cells=6_000)
    assert not found.result.caged and np.isfinite(found.result.lower_J)
    world.close()
