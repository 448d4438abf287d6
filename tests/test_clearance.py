"""Clearance: how near the object is to touching, and the states it vouches for without a check."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.physics.configuration import interpolate, make_configuration, quat_from_axis_angle
from softfix_cli.physics.kinematics import link_com_frames
from softfix_cli.physics.world import World
from softfix_cli.planning import refine
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import CERTIFICATE_REFINE, certify, cleared
from tests.conftest import make_scene


def test_clearance_is_the_gap_to_the_cup_floor(sphere_in_cup) -> None:
    # The sphere (r = 0.05 m) over the cup's floor (its top at z = 0): the gap is z − r, capped.
    world = World(sphere_in_cup)
    at = lambda z: np.array([0.0, 0.0, z, 0, 0, 0, 1.0])  # noqa: E731
    assert world.clearance(at(0.06), 0.1) == pytest.approx(0.01, abs=1e-9)
    assert world.clearance(at(0.05), 0.1) == pytest.approx(0.0, abs=1e-9)
    assert world.clearance(at(0.048), 0.1) == pytest.approx(-0.002, abs=1e-9)  # sunk 2 mm
    assert world.clearance(at(0.3), 0.1) == 0.1  # nothing within the cap
    # A sphere's ball about its centre: the corner of its bounding box, √3 r.
    assert world.link_radii() == pytest.approx([math.sqrt(3) * 0.05])
    world.close()


def test_reach_bounds_every_link_move() -> None:
    # A rigid ball of radius 0.1 m (its box's corner: √3 · 0.1 m) turned by θ and moved by 0.03 m
    # along an edge of 10 states: k states apart, its points move at most
    # k / 10 · 0.03 + 2 √3 · 0.1 · sin(k / 10 · θ / 2).
    world = World(make_scene({"asset": "sphere", "params": {"radius": 0.1, "mass": 0.2}}, []))
    reach = world.reach()
    assert reach.base == pytest.approx(math.sqrt(3) * 0.1) and reach.joints.size == 0
    a = make_configuration([0, 0, 0], [0, 0, 0, 1], [])
    b = make_configuration([0.03, 0, 0], quat_from_axis_angle(np.array([0, 0, 1.0]), 0.8), [])
    k = np.arange(11)
    expected = k / 10 * 0.03 + 2 * math.sqrt(3) * 0.1 * np.sin(k / 10 * 0.4)
    assert np.allclose(reach.step_bounds(a, b, 10, k), expected, atol=1e-12)
    world.close()
    # The fish: no link's centre of mass moves further than the bound (forward kinematics, the
    # second method).
    world = World(make_scene({"asset": "fish"}, []))
    reach, rng = world.reach(), np.random.default_rng(4)
    lo, hi = world.chain.lower, world.chain.upper
    for _ in range(50):
        a, b = (make_configuration(rng.uniform(-0.1, 0.1, 3), rng.normal(size=4), rng.uniform(lo, hi))
                for _ in range(2))  # fmt: skip
        (pa, _), (pb_, _) = link_com_frames(world.chain, a), link_com_frames(world.chain, b)
        moved = np.max(np.linalg.norm(pb_ - pa, axis=-1))
        assert moved <= reach.step_bounds(a, b, 1, np.array([1]))[0]
    world.close()


def _edges_near_contact(world: World, ctx: PlanningContext, rng: np.random.Generator, count: int):
    """Random edges from the start to states jittered about it (so many graze the obstacles)."""
    start, p = ctx.problem.start, ctx.problem
    for _ in range(count):
        b = start.copy()
        b[:3] += rng.normal(0.0, 0.03, 3)
        q = start[3:7] + rng.normal(0.0, 0.2, 4)
        b[3:7] = q / np.linalg.norm(q)
        b[7:] = np.clip(start[7:] + rng.normal(0.0, 0.5, len(start) - 7), p.joint_lower, p.joint_upper)
        yield start, b


@pytest.mark.parametrize(
    "obj",
    [
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.052]},
        # A curling chain, so that its links can meet: clearance counts them, halved.
        {
            "asset": "chain",
            "params": {"links": 8, "link_length": 0.03, "mass": 0.2},
            "stiffness": 0.3,
            "joint_limit": 2.6,
            "position": [-0.1, 0.0, 0.02],
        },  # fmt: skip
    ],
)
def test_cleared_states_are_collision_free(obj) -> None:
    # The second method: every state of the edges checked one by one.
    world = World(make_scene(obj, [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}]))
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    if obj["asset"] == "chain":
        assert world.self_pairs
    vouched = total = colliding = 0
    for a, b in _edges_near_contact(world, ctx, np.random.default_rng(5), 60):
        m = ctx.space.segment_count(a, b)
        n = CERTIFICATE_REFINE * m
        states = interpolate(a, b, np.arange(1, n) / n)
        free = cleared(ctx.space, world, a, b, m, states)
        hit = np.array([world.in_collision(s) for s in states])
        assert not np.any(free & hit)
        vouched, total, colliding = vouched + free.sum(), total + len(states), colliding + hit.sum()
    assert 0.2 * total < vouched < total and colliding > 0  # (the test is not vacuous)
    world.close()


def test_certification_is_the_same_with_or_without_clearance(sphere_in_cup, monkeypatch) -> None:
    world = World(sphere_in_cup)
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    rng = np.random.default_rng(2)
    paths = [np.array([a, b]) for a, b in _edges_near_contact(world, ctx, rng, 30)]
    with_clearance = [certify(ctx, p) for p in paths]
    monkeypatch.setattr(refine, "cleared", lambda space, w, a, b, m, s: np.zeros(len(s), dtype=bool))
    checked = [certify(ctx, p) for p in paths]
    assert sum(c is None for c in checked) > 0 and sum(c is not None for c in checked) > 0
    for c, d in zip(with_clearance, checked):
        assert (c is None and d is None) or np.array_equal(c, d)
    world.close()
