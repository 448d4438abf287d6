"""Warm starts and the stall stop: a neighbouring frame's escape path offered to a run is used
only where it is an escape path of this frame; each run's frames are chained so each gets its
previous frame's path; a run whose bound stalls ends early. No timing is asserted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.physics.configuration import interpolate, make_configuration
from softfix_cli.physics.world import World
from softfix_cli.planning.clock import NOMINAL_STATES_PER_S, Budget
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import certify
from softfix_cli.planning.run import STEADY_STALL_SHARE, run_planner
from softfix_cli.planning.warm_start import CARRY_MOVE, STEADY_TOLERANCE, Hint, carried_path, steady
from softfix_cli.runs.execution import Known, run_chained
from softfix_cli.runs.rundir import read_frames
from softfix_cli.runs.tasks import AnalyzeSettings, FrameInput, Task, frame_inputs
from softfix_cli.runs.taskstore import task_key
from softfix_cli.scene.checks import SettingError
from softfix_cli.scene.specs import AnalyzeSpec, planner_seconds
from softfix_cli.stages.analyze import _previous_frames, analyze_run, run_task, same_obstacles
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import make_scene

G = 9.81
MASS, RADIUS, WALL = 0.2, 0.05, 0.15


def cup_context(start_xy=(0.0, 0.0), wall: float = WALL) -> PlanningContext:
    """The sphere (r 0.05 m, 0.2 kg) resting in the 0.3 m cup with `wall` m walls, at `start_xy`."""
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": RADIUS, "mass": MASS},
         "position": [start_xy[0], start_xy[1], RADIUS]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": wall}}],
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


def test_a_path_an_obstacle_moved_into_is_pushed_clear_as_far_as_an_obstacle_moves() -> None:
    before = cup_context()
    hint = lift_and_out(before.problem.start, WALL + RADIUS + 0.01)  # 1 cm over the old rim
    # This frame's walls stand 2 cm higher: the route crosses them 1 cm deep and is pushed up.
    higher = cup_context(wall=WALL + 0.02)
    path = carried_path(higher, hint)
    assert path is not None
    assert not any(higher.problem.world.in_collision(q) for q in path)
    bound, _ = higher.evaluate(path)
    # Over the new rim, no higher than the old route plus the push: m g (H + 0.02 m) up to the
    # tolerance, and below m g (H + 0.03 m).
    assert MASS * G * (WALL + 0.02 - 0.002) <= bound <= MASS * G * (WALL + 0.03)
    # Walls grown by more than an obstacle moves in a frame: refused.
    assert carried_path(cup_context(wall=WALL + CARRY_MOVE + 0.05), hint) is None


def _checks(world, job):
    """What `job()` returns, and how many collision checks and clearance queries it made."""
    calls: list[int] = []
    check, clearance = world.in_collision, world.clearance
    world.in_collision = lambda q, tolerance=None: calls.append(1) or check(q, tolerance)
    world.clearance = lambda q, cap: calls.append(1) or clearance(q, cap)
    try:
        return job(), len(calls)
    finally:
        del world.in_collision, world.clearance


def test_a_certified_path_among_unmoved_obstacles_is_checked_only_on_its_new_edge() -> None:
    before, here = cup_context(), cup_context((0.01, 0.0))
    old = certify(before, lift_and_out(before.problem.start, WALL + RADIUS + 0.01))
    assert old is not None
    world = here.problem.world
    full, trusted = (_checks(world, lambda t=t: carried_path(here, Hint(old, certified=True, unmoved=t)))
                     for t in (False, True))  # fmt: skip
    assert full[0] is not None and trusted[0] is not None
    np.testing.assert_array_equal(full[0], trusted[0])  # the same path either way
    # Trusted: the path's states, and only the edge from this frame's start onto the old path at
    # the certificate resolution; in full, every edge.
    path = trusted[0]
    first_edge = _checks(world, lambda: certify(here, path[:2]))[1]
    assert trusted[1] == len(path) - 1 + first_edge
    assert full[1] > 2 * trusted[1]
    # A trusted path whose new first edge collides is still refused: offered only the old path's
    # part outside the cup, a start at the cup's other side would cross the wall to reach it.
    other_side = cup_context((-0.09, 0.0))
    outside = old[old[:, 0] > 0.3]
    assert carried_path(other_side, Hint(outside, certified=True, unmoved=True)) is None


def test_a_steady_warm_start_halves_the_stall_and_only_a_steady_one() -> None:
    assert steady(Hint(np.zeros((2, 7)), bound=1.0, unmoved=True), 1.0 + STEADY_TOLERANCE * 0.99)
    assert not steady(Hint(np.zeros((2, 7)), bound=1.0, unmoved=True), 1.0 - STEADY_TOLERANCE * 1.01)
    assert not steady(Hint(np.zeros((2, 7)), bound=1.0, unmoved=False), 1.0)  # obstacles moved
    assert not steady(Hint(np.zeros((2, 7)), unmoved=True), 1.0)  # its old bound unknown
    here = cup_context((0.01, 0.0))
    path = lift_and_out(here.problem.start, WALL + RADIUS + 0.01)
    carried = here.evaluate(carried_path(here, path))[0]  # ≈ m g (H + 0.01 m)
    stalls = {}
    for name, old_bound, unmoved in (("steady", carried * 1.01, True), ("jumped", carried * 2, True),
                                     ("moved", carried, False)):  # fmt: skip
        hint = Hint(path, bound=old_bound, unmoved=unmoved)
        result = run_planner(here.problem, "incremental", 3, 0.3, stall=0.2, hints=[hint])
        assert math.isclose(result.warm_start_energy, carried, rel_tol=1e-6)
        stalls[name] = result.stall
    assert stalls == {"steady": 0.2 * STEADY_STALL_SHARE, "jumped": 0.2, "moved": 0.2}


def test_the_stall_clock_ends_the_budget_after_the_last_improvement() -> None:
    budget = Budget(100.0, stall=2.0)  # (deadlines are values of `now()`: s since the start)
    assert budget.end() == 100.0  # no bound yet: the whole budget
    budget.improved()
    assert budget._improved_at is not None
    assert budget.end() == budget._improved_at + 2.0
    plain = Budget(100.0)  # stall 0: never early
    plain.improved()
    assert plain.end() == 100.0
    # Under a work budget the stall counts states, at the nominal rate.
    states = [0]
    work = Budget(100.0, stall=2.0, states=50_000)
    work.count(lambda: states[0])
    assert work.end() == 50_000
    states[0] = 1_000
    work.improved()
    assert work.end() == 1_000 + 2.0 * NOMINAL_STATES_PER_S


def test_frames_are_chained_per_run_and_split_into_segments_for_idle_workers() -> None:
    settings = AnalyzeSpec(planners=("bitstar", "incremental"), runs=5)
    previous = _previous_frames(list(range(10)), settings, jobs=2)  # 10 tasks per frame: one segment
    assert previous == {0: None, **{f: f - 1 for f in range(1, 10)}}
    few = AnalyzeSpec(planners=("bitstar",), runs=1)
    previous = _previous_frames(list(range(8)), few, jobs=2)  # 1 task per frame: 2 segments
    assert previous == {0: None, 1: 0, 2: 1, 3: 2, 4: None, 5: 4, 6: 5, 7: 6}


def _plus_one(x: int) -> int:
    return x + 1


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_chained_task_starts_only_after_the_one_it_needs_is_done(jobs) -> None:
    # Three chains of four links: task (c, k) needs (c, k - 1) and adds one to its output.
    tasks = [(c, k) for k in range(4) for c in range(3)]
    after = {(c, k): (c, k - 1) for c, k in tasks if k}
    results: dict[tuple[int, int], int] = {}
    started: list[tuple[int, int]] = []

    def call(task):
        started.append(task)
        c, k = task
        if (c, k) == (1, 2):
            return Known(100)  # known already: not run
        return _plus_one, (results[(c, k - 1)] if k else 10 * c,)

    for task, out in run_chained(tasks, call, after, time_limit=5.0, jobs=jobs, first=lambda t: t[1]):
        assert after.get(task) is None or after[task] in results  # its predecessor came first
        results[task] = out
    assert sorted(started) == sorted(tasks)  # each started once
    assert results == {(0, 0): 1, (0, 1): 2, (0, 2): 3, (0, 3): 4, (1, 0): 11, (1, 1): 12, (1, 2): 100,
                       (1, 3): 101, (2, 0): 21, (2, 1): 22, (2, 2): 23, (2, 3): 24}  # fmt: skip


def test_an_analysis_with_warm_starts_offers_each_run_its_previous_frame(tmp_path) -> None:
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": RADIUS, "mass": MASS}, "position": [0.0, 0.0, 0.25]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": WALL}}],
        simulate={"duration": 0.9, "frames": 4},
    )  # fmt: skip
    run = simulate_scene(scene, tmp_path / "run")
    offered: dict[int, bool] = {}
    trusted: dict[int, bool] = {}
    stalls: dict[int, float] = {}

    def recording(scene, frame, task, settings, hint=None):
        offered[task.frame] = hint is not None
        trusted[task.frame] = hint is not None and hint.certified and hint.unmoved
        stalls[task.frame] = settings.stall_of(task.planner)
        return run_task(scene, frame, task, settings, hint)

    escape = analyze_run(run, jobs=1, planners=("incremental",), runs=1, time_limit=0.5, warm_start=True,
                         stall=0.2, task_runner=recording)  # fmt: skip
    resting = escape[escape["frame"] > 0]
    assert resting["found"].all()
    # Frame 0 (in the air) escapes at 0 J by the probe; every later frame is offered the path the
    # run found for the frame before (found there, so a hint exists).
    assert offered == {0: False, 1: True, 2: True, 3: True}
    # The cup never moves and every resting frame's path was certified, so their hints keep their
    # certificates; frame 0's "path" is its start alone (already out of reach), never certified.
    assert resting["certified"].all() and not escape["certified"].iloc[0]
    assert trusted == {0: False, 1: False, 2: True, 3: True}
    # The first frame, offered nothing, searches without a stall; the others stop on theirs.
    assert stalls == {0: 0.0, 1: 0.2, 2: 0.2, 3: 0.2}
    # Resting frames: m g H up to the tolerance and descent (the carried path is certified).
    assert np.all(resting["escape_energy"] < MASS * G * WALL * 1.05)


def test_obstacles_stand_the_same_only_if_every_pose_is_equal() -> None:
    start = np.zeros(7)
    pose = [np.array([0.0, 0.0, 0.1, 0, 0, 0, 1.0])]
    moved = [pose[0] + np.array([0, 0, 1e-9, 0, 0, 0, 0])]
    assert same_obstacles(FrameInput(start, None), FrameInput(start, None))
    assert same_obstacles(FrameInput(start, pose), FrameInput(start, [pose[0].copy()]))
    assert not same_obstacles(FrameInput(start, pose), FrameInput(start, moved))
    assert not same_obstacles(FrameInput(start, None), FrameInput(start, pose))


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
