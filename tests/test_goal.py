"""The goal region: every configuration out of the obstacles' reach has escaped (0 J at once)."""

from __future__ import annotations

import numpy as np
import pytest

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem, goal_distance, in_goal
from softfix_cli.planning.run import run_planner
from softfix_cli.runs.rundir import read_frames
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.verify import verify_run
from tests.conftest import make_scene

PLATE = {"asset": "plate", "params": {"width": 0.6, "thickness": 0.02}}  # top face at z = 0


def test_goal_distance_is_the_depth_inside_the_reach_box() -> None:
    lo, hi = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 2.0, 0.5])
    at = lambda *p: make_configuration(p, [0, 0, 0, 1])  # noqa: E731
    assert goal_distance(lo, hi, at(0.0, 0.0, 0.4)) == pytest.approx(0.1)  # 0.1 m below the top
    assert goal_distance(lo, hi, at(0.9, 0.0, 0.25)) == pytest.approx(0.1)  # 0.1 m from the x face
    assert goal_distance(lo, hi, at(0.0, 0.0, -0.01)) == 0.0  # under the box
    assert goal_distance(lo, hi, at(0.0, 2.5, 0.2)) == 0.0  # beside it
    assert goal_distance(lo, hi, at(0.0, 0.0, 0.7)) == 0.0  # above it


def test_reach_box_is_the_obstacles_bounds_inflated_by_the_object(sphere_in_cup) -> None:
    world = World(sphere_in_cup)
    problem = build_problem(world, world.start_configuration())
    lo, hi = world.obstacle_aabb()
    assert world.object_radius() >= 0.05  # the sphere's radius (its box's corner: more)
    assert problem.reach_lower == pytest.approx(lo - world.object_radius())
    assert problem.reach_upper == pytest.approx(hi + world.object_radius())
    assert not in_goal(problem, problem.start)
    world.close()


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_an_object_far_away_has_escaped_at_once(planner) -> None:
    scene = make_scene({"asset": "sphere", "position": [1e30, 0.0, 0.05]}, [PLATE])
    world = World(scene)
    problem = build_problem(world, world.start_configuration())
    result = run_planner(problem, planner, seed=1, time_limit=5.0)
    assert result.escape_energy == 0.0 and result.found and result.iterations == 0
    world.close()


def test_a_sphere_falling_beside_an_obstacle_reads_zero_in_every_frame(tmp_path) -> None:
    # Dropped 1 cm beside the plate's edge (x = 0.3 m), the sphere falls past it and on below it.
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.36, 0.0, 0.4]},
        [PLATE], simulate={"duration": 0.6, "frames": 7},
        analyze={"planners": ["bitstar", "incremental"], "runs": 1},
    )  # fmt: skip
    run = simulate_scene(scene, tmp_path / "run")
    frames, _, _ = read_frames(run)
    assert frames["z"].iloc[-1] < -0.5  # it fell past the plate
    escape = analyze_run(run, jobs=1, time_limit=2.0)
    assert len(escape) == 14 and (escape["escape_energy"] == 0.0).all() and escape["found"].all()
    # Under the plate's reach box it has escaped without any search at all.
    world = World(scene)
    below = frames["z"] < world.obstacle_aabb()[0][2] - world.object_radius()
    assert below.sum() >= 2
    assert (escape[escape["frame"].isin(frames["frame"][below])]["iterations"] == 0).all()
    world.close()
    assert verify_run(run)["ok"].all()
