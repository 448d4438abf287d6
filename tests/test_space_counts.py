"""`EscapeSpace.reach_segment_count`: segments from the largest point displacement along an edge."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.physics.configuration import make_configuration, quat_from_axis_angle, segment_count
from softfix_cli.physics.kinematics import link_com_positions
from softfix_cli.physics.world import World
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from softfix_cli.scene.config import load_scene
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def fish():
    world = World(load_scene(ROOT / "configs" / "fish_bowl.yaml"))
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    yield world, ctx.space
    world.close()


def test_reach_counts_of_single_motions_by_hand(fish) -> None:
    world, space = fish
    step, reach = space.steps[0], world.reach()
    a = make_configuration([0.0, 0.0, 0.1], [0, 0, 0, 1], np.zeros(11))
    shifted = a.copy()
    shifted[0] += 0.1  # m
    assert space.reach_segment_count(a, shifted) == math.ceil(0.1 / step)
    bent = a.copy()
    bent[7 + 4] = 0.3  # rad at joint 4: its reach times the angle
    assert space.reach_segment_count(a, bent) == math.ceil(reach.joints[4] * 0.3 / step)
    turned = a.copy()
    turned[3:7] = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.4)  # OMPL's distance: 0.2 rad
    assert space.reach_segment_count(a, turned) == math.ceil(2 * reach.base * 0.2 / step)
    assert space.reach_segment_count(a, a) == 1


def test_no_link_centre_moves_more_than_the_position_step_between_checked_states(fish) -> None:
    world, space = fish
    rng = np.random.default_rng(3)
    problem = space.problem
    for _ in range(60):
        a = make_configuration(rng.uniform(problem.lower, problem.upper), rng.normal(size=4),
                               rng.uniform(-0.5, 0.5, 11))  # fmt: skip
        b = space.perturb(a, 0.3, rng)
        n = space.reach_segment_count(a, b)
        # never coarser than OMPL's position part (the same metres per segment)
        assert n >= math.ceil(np.linalg.norm(b[:3] - a[:3]) / space.steps[0])
        states = space.interpolate(a, b, np.arange(n + 1) / n)
        centres = link_com_positions(world.chain, states)
        moved = np.linalg.norm(np.diff(centres, axis=0), axis=2).max()
        assert moved <= space.steps[0] * (1 + 1e-9)
        # OMPL's own count is left as it is
        assert space.segment_count(a, b) == segment_count(a, b, *space.steps)
