"""Warm starts and the stall stop: a neighbouring frame's escape path offered to a run is used
only where it is an escape path of this frame; frames run in waves so each gets its previous
frame's paths; a run whose bound stalls ends early. No timing is asserted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.analyze import (
    AnalyzeSettings,
    Task,
    _previous_frames,
    _waves,
    analyze_run,
    frame_inputs,
    run_task,
)
from softfix_cli.checks import SettingError
from softfix_cli.config import AnalyzeSpec, planner_seconds
from softfix_cli.configuration import interpolate, make_configuration
from softfix_cli.planning import build_problem
from softfix_cli.planning.clock import Budget
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.warm_start import carried_path
from softfix_cli.rundir import read_frames
from softfix_cli.simulate import simulate_scene
from softfix_cli.taskstore import task_key
from softfix_cli.world import World
from tests.conftest import make_scene

G = 9.81
MASS, RADIUS, WALL = 0.2, 0.05, 0.15


def cup_context(start_xy=(0.0, 0.0)) -> PlanningContext:
    """The sphere (r 0.05 m, 0.2 kg) resting in the 0.3 m cup with 0.15 m walls, at `start_xy`."""
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": RADIUS, "mass": MASS},
         "position": [start_xy[0], start_xy[1], RADIUS]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": WALL}}],
    )  # fmt: skip
    world = World(scene, tolerance=0.001)
    return PlanningContext.build(build_problem(world, world.start_configuration()))


def lift_and_out(start: np.ndarray, height: float, to_x: float = 2.0) -> np.ndarray:
    """Waypoints: up to `height` (m, the sphere's centre), sideways to x = `to_x`, then down."""
    def at(x: float, z: float) -> np.ndarray:
        return make_configuration((x, start[1], z), start[3:7], [])

    up, over, out = at(start[0], height), at(to_x, height), at(to_x, 0.0)
    dense = [start]
    for a, b in ((start, up), (up, over), (over, out)):
        dense += list(interpolate(a, b, np.linspace(0, 1, 30)[1:]))
    return np.array(dense)


def test_a_path_of_a_neighbouring_frame_carries_over_with_its_bound() -> None:
    here = cup_context((0.01, 0.0))  # this frame: the sphere 1 cm further along x
    before = cup_context((0.0, 0.0))
    hint = lift_and_out(before.problem.start, WALL + RADIUS + 0.01)
    path = carried_path(here, hint)
    assert path is not None
    np.testing.assert_allclose(path[0], here.problem.start)  # anchored at this frame's start
    bound, _ = here.evaluate(path)
    # Lifted to 1 cm above the rim: m g (H + 0.01 m), the start resting at z = r.
    assert math.isclose(bound, MASS * G * (WALL + 0.01), rel_tol=0.01)


def test_a_path_that_is_no_escape_here_is_refused() -> None:
    ctx = cup_context()
    start = ctx.problem.start
    # Lifted only to 5 cm: the sideways move passes through the wall.
    assert carried_path(ctx, lift_and_out(start, 0.05)) is None
    # Lifted over the rim but not leaving the reach box: not in the goal region.
    assert carried_path(ctx, lift_and_out(start, WALL + RADIUS + 0.01, to_x=0.0)[:60]) is None
    # Not a path of this object (another width), or with a NaN.
    assert carried_path(ctx, np.zeros((5, 9))) is None
    bad = lift_and_out(start, WALL + RADIUS + 0.01)
    bad[10, 2] = np.nan
    assert carried_path(ctx, bad) is None


def test_the_stall_clock_ends_the_budget_after_the_last_improvement() -> None:
    budget = Budget(100.0, stall=2.0)
    assert budget.end() == budget.t0 + 100.0  # no bound yet: the whole budget
    budget.improved()
    assert budget._improved_at is not None
    assert budget.end() == budget._improved_at + 2.0
    plain = Budget(100.0)  # stall 0: never early
    plain.improved()
    assert plain.end() == plain.t0 + 100.0


def test_frames_run_in_waves_each_after_the_frame_it_is_offered() -> None:
    settings = AnalyzeSpec(planners=("bitstar", "incremental"), runs=5)
    previous = _previous_frames(list(range(10)), settings, jobs=2)  # 10 tasks per frame: one segment
    assert previous == {0: None, **{f: f - 1 for f in range(1, 10)}}
    assert _waves(list(range(10)), previous) == [[f] for f in range(10)]
    few = AnalyzeSpec(planners=("bitstar",), runs=1)
    previous = _previous_frames(list(range(8)), few, jobs=2)  # 1 task per frame: 2 segments
    assert [f for f, p in previous.items() if p is None] == [0, 4]
    assert _waves(list(range(8)), previous) == [[0, 4], [1, 5], [2, 6], [3, 7]]


def test_an_analysis_with_warm_starts_offers_each_run_its_previous_frame(tmp_path) -> None:
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": RADIUS, "mass": MASS}, "position": [0.0, 0.0, 0.25]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": WALL}}],
        simulate={"duration": 0.9, "frames": 4},
    )  # fmt: skip
    run = simulate_scene(scene, tmp_path / "run")
    offered: dict[int, bool] = {}
    stalls: dict[int, float] = {}

    def recording(scene, frame, task, settings, hint=None):
        offered[task.frame] = hint is not None
        stalls[task.frame] = settings.stall_of(task.planner)
        return run_task(scene, frame, task, settings, hint)

    escape = analyze_run(run, jobs=1, planners=("incremental",), runs=1, time_limit=0.5, warm_start=True,
                         stall=0.2, task_runner=recording)  # fmt: skip
    resting = escape[escape["frame"] > 0]
    assert resting["found"].all()
    # Frame 0 (in the air) escapes at 0 J by the probe; every later frame is offered the path the
    # run found for the frame before (found there, so a hint exists).
    assert offered == {0: False, 1: True, 2: True, 3: True}
    # The first frame, offered nothing, searches without a stall; the others stop on theirs.
    assert stalls == {0: 0.0, 1: 0.2, 2: 0.2, 3: 0.2}
    # Resting frames: m g H up to the tolerance and descent (the carried path is certified).
    assert np.all(resting["escape_energy"] < MASS * G * WALL * 1.05)


def test_a_stall_per_planner_reaches_each_planners_runs_and_only_their_task_keys(tmp_path) -> None:
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": RADIUS, "mass": MASS}, "position": [0.0, 0.0, RADIUS]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": WALL}}],
        simulate={"duration": 0.0, "frames": 1},
    )  # fmt: skip
    run = simulate_scene(scene, tmp_path / "run")
    seen: dict[str, float] = {}

    def recording(scene, frame, task, settings, hint=None):
        seen[task.planner] = settings.stall_of(task.planner)
        return run_task(scene, frame, task, settings, hint)

    analyze_run(run, jobs=1, planners=("bitstar", "incremental"), runs=1, time_limit=0.3, stall=0.25,
                planner_stall="incremental=0.5", task_runner=recording)  # fmt: skip
    assert seen == {"bitstar": 0.25, "incremental": 0.5}

    # The task keys (what decides whether a stored result is reused): only the planner whose
    # stall changed gets new ones.
    base = AnalyzeSettings(planners=("bitstar", "incremental"), stall=0.25)
    other = base.with_overrides(planner_stall={"incremental": 2.0})
    table, scene_read, _ = read_frames(run)
    frame = frame_inputs(table, scene_read)[0]
    for planner, changed in (("bitstar", False), ("incremental", True)):
        task = Task(0, planner, 0, 1)
        keys = task_key(task, base, frame, scene_read), task_key(task, other, frame, scene_read)
        assert (keys[0] != keys[1]) is changed

    assert planner_seconds("incremental=1, bitstar=0.4", "s") == (("bitstar", 0.4), ("incremental", 1.0))
    for bad, said in (("incremental", "planner=seconds"), ("rrt=1", "unknown planner 'rrt'"),
                      ("incremental=-1", "s.incremental = -1"), ("incremental=x", "'x' is not a number"),
                      (3, "expected a mapping")):  # fmt: skip
        with pytest.raises(SettingError, match=said):
            planner_seconds(bad, "s")
