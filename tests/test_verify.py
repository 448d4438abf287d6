"""Escape-path certificates: stored paths re-check at a finer resolution; corrupted ones fail."""

from __future__ import annotations

import math

import numpy as np
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.physics.configuration import interpolate
from softfix_cli.physics.world import World
from softfix_cli.planning.clock import Budget
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import CERTIFICATE_REFINE, certify
from softfix_cli.planning.result import RunResult
from softfix_cli.planning.run import PathFound
from softfix_cli.planning.sweep import FINE_STEP, SWEEP_SLACK, TOLERANCE_FLOOR, advance, sweep
from softfix_cli.runs.rundir import read_table, write_table
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from softfix_cli.stages.verify import path_certificate, verify_run
from tests.conftest import ROOT, make_scene


@pytest.fixture(scope="module")
def analysed_run(tmp_path_factory):
    scene = load_scene(ROOT / "configs" / "sphere_cup.yaml")
    run = simulate_scene(scene, tmp_path_factory.mktemp("v") / "run")
    analyze_run(run, jobs=1, planners=("incremental",), runs=1, time_limit=1.0)
    return run


def test_stored_paths_verify(analysed_run) -> None:
    verdicts = verify_run(analysed_run)
    assert len(verdicts) == 1
    assert verdicts["ok"].all(), verdicts["reason"].tolist()
    # The re-evaluated peak equals the reported bound, which is the sphere-in-cup escape energy.
    assert verdicts["peak_rise"].iloc[0] == pytest.approx(verdicts["reported"].iloc[0], abs=1e-9)
    assert verdicts["states_checked"].iloc[0] > 100


def test_corrupted_path_fails_verification(analysed_run, tmp_path) -> None:
    paths, meta = read_table(analysed_run.paths, "")
    waypoints = paths.index[paths["kind"] == "waypoint"]
    middle = waypoints[len(waypoints) // 2]
    # Move one waypoint into the cup's +x wall (inner face at x = 0.15 m, 0.02 m thick).
    paths.loc[middle, ["x", "y", "z"]] = [0.16, 0.0, 0.08]
    write_table(paths, analysed_run.paths, meta)
    verdicts = verify_run(analysed_run)
    assert not verdicts["ok"].iloc[0]
    assert "penetrates obstacle 'cup'" in verdicts["reason"].iloc[0]
    result = CliRunner().invoke(app, ["verify", "--run", str(analysed_run.path)])
    assert result.exit_code == 1
    assert "failed verification" in result.output and "penetrates obstacle 'cup'" in result.output


def test_a_path_whose_checked_states_straddle_a_plate_is_neither_certified_nor_verified() -> None:
    # A 3 mm sphere falls straight through a 1 mm plate 1 m wide (top face at z = 0) to below the
    # obstacles' reach: an escape with no lift at all, and a false one. The edge is placed so that
    # certification's states (10 per OMPL segment of 0.1 × the space's extent, 14 mm apart) land
    # on either side of the plate, each more than the radius clear of it: a certificate of those
    # states alone passes the path (a kept path's; softfix 0.3.12's reported one). The reported
    # path's certificate (`swept`) sweeps an edge near the obstacles as verification does, so
    # neither passes it.
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.003, "mass": 0.1}, "position": [0.0, 0.0, 0.03]},
        [{"asset": "plate", "params": {"width": 1.0, "thickness": 0.001}}],
    )
    world = World(scene, tolerance=0.0005)
    problem = build_problem(world, world.start_configuration(), resolution=0.1)
    ctx = PlanningContext.build(problem)
    start = problem.start
    for drop in np.arange(0.0, 0.05, 1e-4):
        end = start.copy()
        end[2] = problem.reach_lower[2] - 0.01 - drop
        n = CERTIFICATE_REFINE * ctx.space.segment_count(start, end)
        heights = start[2] + (end[2] - start[2]) * np.arange(n + 1) / n
        # clear of the plate's slab [−0.001, 0] m by more than the radius, above and below
        if np.all((heights > 0.003 + 1e-4) | (heights < -0.001 - 0.003 - 1e-4)):
            break
    else:
        pytest.fail("no edge straddles the plate")
    path = np.array([start, end])
    states = interpolate(start, end, np.arange(n + 1) / n)
    assert not any(world.in_collision(s) for s in states)  # the states certification checks
    assert certify(ctx, path) is not None and certify(ctx, path, swept=True) is None
    reason, checked, rise = path_certificate(problem, path)
    assert reason.startswith("edge 0 at t = ") and "penetrates obstacle 'plate'" in reason, reason
    # where it is found: the sphere's centre within the radius of the plate
    t = float(reason.split("t = ")[1].split(":")[0])
    z = start[2] + t * (end[2] - start[2])
    assert -0.004 - 1e-9 <= z <= 0.003 + 1e-9 and math.isnan(rise) and checked > 1
    # A run that kept a path around the plate first (up 2 cm, out past its edge, down: bound
    # m g 0.02 m) and then the false one (bound 0 J) reports the path around it, at its bound; a
    # run that kept only the false one reports no escape.
    around = np.array([start, start, start, end])
    around[1:3, 2] = start[2] + 0.02
    around[2:, 0] = 0.55
    result = RunResult(planner="bitstar", seed=1, start_energy=problem.start_energy)
    found = PathFound(ctx, result, Budget(10.0), None)
    found(around, from_planner=False)
    found(path, from_planner=False)
    assert result.escape_energy == 0.0 and np.array_equal(result.path, path)  # (kept)
    found.settle()
    assert result.escape_energy == pytest.approx(0.1 * 9.81 * 0.02, rel=1e-3)
    assert result.path is not None and path_certificate(problem, result.path)[0] == ""
    assert result.trace[-1][1] == result.escape_energy and result.uncertified == 1
    bounds = [b for _, b in result.trace]  # (the false path's 0 J dropped: the trace only falls)
    assert bounds == sorted(bounds, reverse=True) and min(bounds) == result.escape_energy
    alone = RunResult(planner="bitstar", seed=1, start_energy=problem.start_energy)
    found = PathFound(ctx, alone, Budget(10.0), None)
    found(path, from_planner=False)
    found.settle()
    assert not alone.found and alone.path is None and not alone.certified and alone.trace == []
    world.close()


def test_verification_proves_a_clear_edge_with_few_states() -> None:
    # The same sphere falling beside the plate (5 cm off its edge) touches nothing: the sweep
    # proves the edge from the separations of a handful of states, and the peak rise is 0 J (the
    # start is the highest state).
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.003, "mass": 0.1}, "position": [0.55, 0.0, 0.03]},
        [{"asset": "plate", "params": {"width": 1.0, "thickness": 0.001}}],
    )
    world = World(scene, tolerance=0.0005)
    problem = build_problem(world, world.start_configuration(), resolution=0.1)
    end = problem.start.copy()
    end[2] = problem.reach_lower[2] - 0.01
    reason, checked, rise = path_certificate(problem, np.array([problem.start, end]))
    assert reason == "" and rise == 0.0 and 1 <= checked <= 3
    world.close()


def _line(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The straight edge a → b at the fractions t (the interpolation `advance` is given)."""
    out: np.ndarray = a + t[:, None] * (b - a)
    return out


def test_a_sweep_ending_within_the_slack_of_the_tolerance_ends() -> None:
    """An edge whose end state lies within SWEEP_SLACK of the tolerance's depth (no contact deeper
    than τ there: a state as free as the check has it) ends the sweep there, as states checked
    one by one do — it once went on querying that end state for ever. Room falls linearly from
    τ/2 at t = 0 to SWEEP_SLACK / 2 at t = 1 (m; the object moves 1 cm per unit of t): the sweep
    advances to where the room is SWEEP_SLACK (t ≈ 0.99), then steps FINE_STEP τ to the end."""
    tau = 1e-4
    calls = []

    def room(state: np.ndarray, cap: float) -> float:
        calls.append(float(state[0]))
        assert len(calls) < 20_000, "the sweep does not end"
        return 0.5 * tau + (0.5 * SWEEP_SLACK - 0.5 * tau) * float(state[0])

    swept = advance(np.zeros(1), np.ones(1), 0.01, _line, room, lambda state: [], tau)
    assert swept.t is None and calls[-1] == 1.0 and swept.queries == len(calls)
    # The same end state penetrating deeper than τ is refused, naming it.
    contact = type("Contact", (), {"depth": 2 * tau, "obstacle": "wall"})()
    calls.clear()
    penetrating = lambda s: [contact] if s[0] == 1.0 else []  # noqa: E731
    swept = advance(np.zeros(1), np.ones(1), 0.01, _line, room, penetrating, tau)
    assert swept.t == 1.0
    assert swept.reason(tau).startswith("at t = 1.000000: penetrates obstacle 'wall' by 0.0002 m")


def test_a_sweep_with_no_tolerance_along_a_touching_edge_ends() -> None:
    """With τ = 0 an edge that touches an obstacle all along — within SWEEP_SLACK, no contact
    deeper than τ — has no room to advance by, and FINE_STEP τ of motion is none: the sweep once
    measured the start state for ever. It steps FINE_STEP × TOLERANCE_FLOOR instead (the object
    moves 1 cm per unit of t: 1,000 states) and proves the edge. A grazing edge (room 0.01 µm
    all along) once advanced by 0.01 µm steps; it now steps the same way."""
    calls = []

    def room(state: np.ndarray, cap: float) -> float:
        calls.append(float(state[0]))
        assert len(calls) < 5_000, "the sweep does not end"
        return min(0.5 * SWEEP_SLACK, cap)

    swept = advance(np.zeros(1), np.ones(1), 0.01, _line, room, lambda state: [], 0.0)
    assert swept.t is None and calls[-1] == 1.0
    assert swept.queries == len(calls) == round(0.01 / (FINE_STEP * TOLERANCE_FLOOR)) + 1
    calls.clear()
    grazing = lambda state, cap: min(SWEEP_SLACK + 1e-8, cap)  # noqa: E731
    swept = advance(np.zeros(1), np.ones(1), 0.01, _line, grazing, lambda state: [], 0.0)
    assert swept.t is None and swept.queries == round(0.01 / (FINE_STEP * TOLERANCE_FLOOR)) + 1


def test_a_sweep_asking_for_little_room_stops_where_the_edge_first_goes_too_deep() -> None:
    """A point moves 1 m per unit of t along x towards a wall at x = 0.8 m (τ = 1 mm): its signed
    distance is 0.8 − x, deeper than τ from t* = 0.801 on. The world answers as PyBullet does, the
    distance up to the cap asked (the cap itself if nothing is nearer): a lower bound, so the sweep
    may ask for less room than the edge's length and still measures no state past t* but the one
    it reports, found within FINE_STEP τ of motion after t* (where the room has run out, states
    are sampled that far apart). Far from the wall it asks for more each step (REACH_GROWTH), so it
    reaches the wall in a handful of queries, not the 800 of steps of 1 mm."""
    tau, wall = 1e-3, 0.8
    caps: list[tuple[float, float]] = []

    def room(state: np.ndarray, cap: float) -> float:
        caps.append((float(state[0]), cap))
        return min(wall - float(state[0]), cap) + tau

    contact = type("Contact", (), {"depth": 2 * tau, "obstacle": "wall"})()
    penetrating = lambda s: [contact] if wall - s[0] < -tau else []  # noqa: E731
    swept = advance(np.zeros(1), np.ones(1), 1.0, _line, room, penetrating, tau)
    t_star = wall + tau
    assert swept.t is not None and t_star < swept.t <= t_star + FINE_STEP * tau + 1e-12
    near = [cap for x, cap in caps if wall - x < 10 * tau]  # (the rest of the edge: 0.2 m or more)
    assert near and min(near) < 50 * tau  # (after the step that lands there, it asks for little)
    assert all(x <= t_star for x, _ in caps[:-1]) and caps[-1][0] == swept.t
    assert swept.queries == len(caps) < 20
    # The wall out of reach: the same sweep proves the edge clear, its last query up to the end.
    far = advance(np.zeros(1), np.ones(1), 1.0, _line, lambda s, cap: min(5.0 - s[0], cap) + tau,
                  lambda s: [], tau)  # fmt: skip
    assert far.t is None and far.queries < 10


def test_certification_repairs_an_edge_that_dips_deeper_than_its_checked_states() -> None:
    """A 1 cm sphere slides straight over a fixed 5 cm sphere (τ = 1 mm), its centre at height
    z0 = r + R − 1.2 mm above the obstacle's: at the top of the arc (x = 0) it is 1.2 mm deep, the
    depth falling off as r + R − √(z0² + x²), within τ for |x| > x_τ = √((r + R − τ)² − z0²) ≈
    4.85 mm. The edge is shifted so that x = 0 lies halfway between two of certification's states
    and all its states are within τ: a certificate of those states alone passes it (the ring on
    the hook's tip in softfix 0.3.12's `make paper`, by 0.2 µm). The reported path's certificate
    (`swept`) sweeps the edge as `softfix verify` does, finds it too deep where |x| < x_τ, and
    pushes that state out: the certified path passes the sweep, every edge of it. A run that kept
    the edge reports the repaired path (`PathFound.settle`)."""
    r, big, tau, dip = 0.01, 0.05, 0.001, 0.00105
    z0 = r + big - dip
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": r, "mass": 0.1}, "position": [-0.1, 0.0, z0]},
        [{"asset": "sphere", "params": {"radius": big, "mass": 0.1}}],
    )
    world = World(scene, tolerance=tau)
    problem = build_problem(world, world.start_configuration(), resolution=0.3)
    ctx = PlanningContext.build(problem)

    def depth(x: np.ndarray) -> np.ndarray:
        out: np.ndarray = r + big - np.sqrt(z0**2 + x**2)
        return out

    a = problem.start.copy()
    for shift in np.arange(0.0, 0.02, 1e-4):
        a[0] = -0.1 - shift
        b = a.copy()
        b[0] = 0.1
        n = CERTIFICATE_REFINE * ctx.space.segment_count(a, b)
        xs = a[0] + (b[0] - a[0]) * np.arange(n + 1) / n
        if np.all(depth(xs) < tau - 2e-5):
            break
    else:
        pytest.fail("no edge has its checked states either side of the arc's top")
    states = interpolate(a, b, np.arange(n + 1) / n)
    assert not any(world.in_collision(s) for s in states)  # the states a discrete certificate checks
    x_tau = math.sqrt((r + big - tau) ** 2 - z0**2)
    swept = sweep(world, ctx.space, a, b)
    assert swept.t is not None
    assert -x_tau - 1e-5 <= a[0] + swept.t * (b[0] - a[0]) <= 1e-9  # (found coming up to the top)
    assert certify(ctx, np.array([a, b])) is not None  # (kept by a run)
    certified = certify(ctx, np.array([a, b]), swept=True)
    assert certified is not None and len(certified) > 2  # (a state pushed out, inserted)
    for p, q in zip(certified, certified[1:]):
        assert sweep(world, ctx.space, p, q).t is None
    result = RunResult(planner="bitstar", seed=1, start_energy=problem.start_energy)
    found = PathFound(ctx, result, Budget(10.0), None)
    found(np.array([a, b]), from_planner=False)
    assert result.path is not None and len(result.path) == 2  # kept as it was
    found.settle()
    assert result.path is not None and np.array_equal(result.path, certified) and result.certified
    assert result.escape_energy == pytest.approx(ctx.evaluate(certified)[0], abs=1e-12)
    world.close()
