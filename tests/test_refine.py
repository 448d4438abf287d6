"""Peak descent and certification on the sphere in a cup, whose escape energy is m g H."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from softfix_cli.physics.configuration import interpolate
from softfix_cli.physics.world import World
from softfix_cli.planning.clock import Budget
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.probe import probe_paths
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import CERTIFICATE_REFINE, PeakDescent, certify
from softfix_cli.planning.result import RunResult
from softfix_cli.planning.run import DESCENT_FLOOR, STALL_POLISH, PathFound, stalled

TRUTH = 0.2 * 9.81 * 0.15  # m g H
FLOOR = TRUTH - 0.2 * 9.81 * 0.001  # the sphere may sink 1 mm (the tolerance) into the rim


def lifted_escape(scene, lift: float) -> tuple[World, PlanningContext, np.ndarray]:
    """The sphere's world, planning context and a free trivial escape lifted by `lift` m."""
    world = World(scene, tolerance=0.001)
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    return world, ctx, free_lift(ctx, lift)


def free_lift(ctx: PlanningContext, lift: float) -> np.ndarray:
    """A free trivial escape of `ctx`'s sphere lifted by `lift` m (its bound: m g · lift)."""
    return next(
        p
        for p in probe_paths(ctx, lift=lift)
        if all(ctx.space.si.checkMotion(ctx.space.state(a), ctx.space.state(b)) for a, b in zip(p, p[1:]))
    )


def test_descent_lowers_the_lifted_probe_path_to_the_rim(sphere_in_cup) -> None:
    # A trivial escape lifted 0.16 m (the centre passes 1 cm above the wall): m g · 0.16 m.
    world, ctx, path = lifted_escape(sphere_in_cup, 0.16)
    bound, _ = ctx.evaluate(path)
    assert bound == pytest.approx(0.2 * 9.81 * 0.16) and bound > 1.05 * TRUTH
    descended = PeakDescent(ctx, seed=3).descend(path, time.perf_counter() + 5.0)
    lowered, critical = ctx.evaluate(descended)
    assert FLOOR <= lowered <= 1.01 * TRUTH < bound
    # The critical configuration is the sphere on top of a wall: its centre r = 0.05 m above the
    # rim (wall top at z = 0.15 m), and over the wall (inner faces at |x|, |y| = 0.15 m).
    assert abs(critical[2] - 0.20) < 0.003
    assert np.max(np.abs(critical[:2])) > 0.15 - 0.05
    assert (descended[0] == path[0]).all() and (descended[-1] == path[-1]).all()
    # Certified: every state `softfix verify` checks is within the tolerance.
    certified = certify(ctx, descended)
    assert certified is not None
    for a, b in zip(certified, certified[1:]):
        n = CERTIFICATE_REFINE * ctx.space.segment_count(a, b)
        for state in interpolate(a, b, np.arange(n + 1) / n):
            assert not world.penetrations(state, include_self=True)
    world.close()


def test_a_descent_with_a_stall_stops_when_its_peak_stops_dropping(sphere_in_cup) -> None:
    world, ctx, path = lifted_escape(sphere_in_cup, 0.16)
    bound, _ = ctx.evaluate(path)
    # Asked to drop the peak by 100 % (impossible) within a stall of 0 s (already over at the
    # first check): it stops before trying anything and returns the path as it was.
    idle = PeakDescent(ctx, seed=3)
    same = idle.descend(path, time.perf_counter() + 5.0, stall=1e-12, gain=1.0)
    assert idle.checks == 0 and ctx.evaluate(same)[0] == pytest.approx(bound)
    # A stall it can meet: the same descent as without one, down to the rim.
    busy = PeakDescent(ctx, seed=3)
    lowered, _ = ctx.evaluate(busy.descend(path, time.perf_counter() + 5.0, stall=1.0, gain=1e-3))
    assert busy.checks > 0 and FLOOR <= lowered <= 1.01 * TRUTH
    world.close()


def test_certification_pushes_sunken_states_out(sphere_in_cup) -> None:
    world = World(sphere_in_cup, tolerance=0.001)
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    # A straight edge over the +x wall (top at z = 0.15 m, 0.15 m <= x <= 0.17 m) with the sphere
    # (r = 0.05 m) 1.5 mm too low: both ends are free, the states above the wall are not.
    z = 0.15 + 0.05 - 0.0015
    a, b = np.array([0.10, 0, z, 0, 0, 0, 1.0]), np.array([0.22, 0, z, 0, 0, 0, 1.0])
    assert not world.in_collision(a) and not world.in_collision(b)
    assert world.in_collision(np.array([0.16, 0, z, 0, 0, 0, 1.0]))
    certified = certify(ctx, np.array([a, b]))
    assert certified is not None and len(certified) > 2  # waypoints inserted above the wall
    assert (certified[0] == a).all() and (certified[-1] == b).all()
    for s, t in zip(certified, certified[1:]):
        n = CERTIFICATE_REFINE * ctx.space.segment_count(s, t)
        for state in interpolate(s, t, np.arange(n + 1) / n):
            assert not world.penetrations(state, include_self=True)
    # Pushed up to half the tolerance deep: 1 mm higher than the sunken pass.
    assert abs(certified[:, 2].max() - (0.20 - 0.0005)) < 2e-4
    world.close()


def test_a_path_that_fails_its_certificate_is_never_kept(sphere_in_cup) -> None:
    world, ctx, lifted = lifted_escape(sphere_in_cup, 0.16)
    result = RunResult(planner="bitstar", seed=1, start_energy=ctx.problem.start_energy)
    found = PathFound(ctx, result, Budget(10.0), descent=None)
    # Straight through the +x wall (0.15 m <= x <= 0.17 m) at rest height: it rises 0 J, but no
    # push-out can free a sphere whose centre is inside the wall, so it has no certificate.
    start = lifted[0]
    through = np.array([start, start + [0.5, 0, 0, 0, 0, 0, 0]])
    assert ctx.evaluate(through)[0] == pytest.approx(0.0, abs=1e-12)
    assert certify(ctx, through) is None
    kept = found(through)
    assert math.isinf(kept.bound) and result.path is None and result.uncertified == 1
    assert result.planner_energy == pytest.approx(0.0, abs=1e-12)  # (counted as the planner's own)
    # A free path is kept, with its own bound m g · 0.16 m.
    assert found(lifted).bound == pytest.approx(0.2 * 9.81 * 0.16) and result.certified
    world.close()


def test_a_search_has_stalled_after_half_its_length_idle_and_a_floor() -> None:
    # By hand: improved last at 1,000 states of a 10,000-state budget — idle for 0.5 x 1,000 =
    # 500 states (and at least 0.05 x 10,000 = 500): stalled at 1,500, not at 1,499.
    assert (STALL_POLISH, DESCENT_FLOOR) == (0.5, 0.05)
    assert stalled(1500.0, 1000.0, 10_000.0) and not stalled(1499.0, 1000.0, 10_000.0)
    # Early in the run the floor decides: improved at 100 states, stalled at 600, not 599.
    assert stalled(600.0, 100.0, 10_000.0) and not stalled(599.0, 100.0, 10_000.0)


def test_a_stalled_search_has_its_path_polished_once_and_a_new_posture_after(sphere_in_cup) -> None:
    world, ctx, high = lifted_escape(sphere_in_cup, 0.17)
    low = free_lift(ctx, 0.16)
    shift = [0]  # (the budget's clock: the states checked, moved on by hand)
    budget = Budget(600.0, states=2_000_000)
    budget.count(lambda: ctx.work() + shift[0])
    result = RunResult(planner="bitstar", seed=1, start_energy=ctx.problem.start_energy)
    descent = PeakDescent(ctx, seed=3)
    found = PathFound(ctx, result, budget, descent=None, stall_descent=descent)
    assert found(high).bound == pytest.approx(0.2 * 9.81 * 0.17)
    kept_at = budget.now()
    # Not stalled yet (idle 99,999 states, the floor 0.05 x 2,000,000): the path is left as it was.
    shift[0] += 99_999 - int(budget.now() - kept_at)
    assert found.between().bound == pytest.approx(0.2 * 9.81 * 0.17) and descent.checks == 0
    # Stalled: polished down to the rim (m g H, the sphere sinking at most the tolerance).
    shift[0] += 1
    polished = found.between()
    assert FLOOR <= polished.bound <= 1.01 * TRUTH and descent.checks > 0
    # Once only: later turns leave the polished path alone.
    checks = descent.checks
    shift[0] += 1_000_000
    assert found.between().bound == polished.bound and descent.checks == checks
    # The planner's next best path (m g · 0.16 m: better than its own, worse than the polished
    # one) is not kept, but it is the one the final polish starts from — another posture may
    # polish lower.
    assert found(low).bound == polished.bound and result.path is not None
    final = found.final_path()
    assert final is low
    world.close()
