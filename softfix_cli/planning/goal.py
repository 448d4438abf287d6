"""The escape goal region as an OMPL sampleable goal: base at the bottom of the ball B, α = 0.

Any orientation is accepted; sampled goal states get uniformly random orientations drawn from
OMPL's seeded generator, so runs stay reproducible. Few goal samples keep BIT* fast (each
heuristic evaluation looks at every goal vertex).
"""

from __future__ import annotations

import math

import numpy as np
from ompl import base as ob
from ompl import util as ou

from .problem import EscapeProblem, goal_configuration
from .space import EscapeSpace

GOAL_SAMPLES = 5


def random_quaternion(rng: ou.RNG) -> np.ndarray:
    """A uniformly distributed unit quaternion (x, y, z, w) (Shoemake's method)."""
    u1, u2, u3 = rng.uniform01(), rng.uniform01(), rng.uniform01()
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    return np.array(
        [
            a * math.sin(2 * math.pi * u2),
            a * math.cos(2 * math.pi * u2),
            b * math.sin(2 * math.pi * u3),
            b * math.cos(2 * math.pi * u3),
        ]
    )


class EscapeGoal(ob.GoalSampleableRegion):
    """Goal region: |r − r_goal| + |α| ≤ goal radius (m + rad)."""

    def __init__(self, problem: EscapeProblem, space: EscapeSpace) -> None:
        super().__init__(space.si)
        self.setThreshold(problem.goal_radius)
        self.problem = problem
        self.space = space
        self.target = problem.goal_position
        self.rng = ou.RNG()

    def distanceGoal(self, state: ob.State) -> float:  # noqa: N802 (OMPL's name)
        config = self.space.read(state)
        d = float(np.linalg.norm(config[:3] - self.target))
        if self.space.dof:
            d += float(np.linalg.norm(config[7:]))
        return d

    def sampleGoal(self, state: ob.State) -> None:  # noqa: N802
        self.space.write(state, goal_configuration(self.problem, random_quaternion(self.rng)))

    def maxSampleCount(self) -> int:  # noqa: N802
        return GOAL_SAMPLES
