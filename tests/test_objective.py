"""The max-energy objective: path cost = max over states of E − E(ξ_s), edges included."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import geometric as og

from softfix_cli.physics.configuration import make_configuration, quat_from_axis_angle
from softfix_cli.physics.world import World
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from tests.conftest import make_scene

G = 9.81


def test_path_cost_is_the_peak_rise_above_the_start() -> None:
    # A 0.2 kg sphere in free space at z = 0; a path through z = 0.5, 0.2, −1 m costs m g · 0.5 m.
    world = World(make_scene({"asset": "sphere", "params": {"mass": 0.2}}, []))
    problem = build_problem(world, make_configuration([0, 0, 0], [0, 0, 0, 1]))
    ctx = PlanningContext.build(problem)
    path = og.PathGeometric(ctx.space.si)
    for z in (0.0, 0.5, 0.2, -1.0):
        path.append(ctx.space.state(make_configuration([0.1 * z, 0, z], [0, 0, 0, 1])))
    assert path.cost(ctx.objective).value() == pytest.approx(0.2 * G * 0.5, rel=1e-12)
    # A path that only goes down costs nothing (identity cost 0, combine = max).
    down = og.PathGeometric(ctx.space.si)
    for z in (0.0, -0.3, -1.0):
        down.append(ctx.space.state(make_configuration([0, 0, z], [0, 0, 0, 1])))
    assert down.cost(ctx.objective).value() == 0.0
    world.close()


def test_edge_cost_sees_an_energy_peak_between_its_endpoints() -> None:
    # Two links of 0.1 m, 0.05 kg each, no springs. The base points straight up (rotated −90° about
    # y): the joint is 0.05 m above the base centre and the child's centre 0.05 m further along a
    # direction tilted by α from vertical. Sweeping α from −0.5 to +0.5 rad raises that centre to
    # its highest at α = 0, in the middle of the edge: the endpoints alone would miss the peak.
    world = World(make_scene({"asset": "chain", "params": {"links": 2, "mass": 0.1}}, []))
    up = quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), -math.pi / 2)
    a = make_configuration([0, 0, 0], up, [-0.5])
    b = make_configuration([0, 0, 0], up, [0.5])
    problem = build_problem(world, a)
    ctx = PlanningContext.build(problem)
    cost = ctx.objective.motionCost(ctx.space.state(a), ctx.space.state(b)).value()
    peak_rise = 0.05 * G * 0.05 * (1 - math.cos(0.5))  # m₂ g · 0.05 m · (1 − cos 0.5)
    n = ctx.space.space.validSegmentCount(ctx.space.state(a), ctx.space.state(b))
    # The edge is sampled at n + 1 states; the sampled peak is within one step of α = 0.
    step = 1.0 / n
    lowest_sampled = 0.05 * G * 0.05 * (math.cos(step / 2) - math.cos(0.5))
    assert lowest_sampled - 1e-12 <= cost <= peak_rise + 1e-12
    assert cost > 0.9 * peak_rise
    world.close()
