"""The escape goal region as an OMPL sampleable goal: the base outside the reach box.

Any configuration whose base is outside the obstacles' reach box is escaped (see
`problem`); the distance to the goal is how deep the base is inside that box. Goal samples sit
just under the box with uniformly random orientations drawn from OMPL's seeded generator (so
runs stay reproducible) and α = 0. Few goal samples keep BIT* fast (each heuristic evaluation
looks at every goal vertex).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from ompl import base as ob
from ompl import util as ou

from .problem import EscapeProblem, goal_configuration, goal_distance

GOAL_SAMPLES = 5
#: OMPL needs a positive goal threshold; outside the reach box the distance is exactly 0.
GOAL_THRESHOLD = 1e-9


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


class PoseSpace(Protocol):
    """What the goal asks of its state space (`space.EscapeSpace`): a state's base position (m),
    and writing a configuration into a state."""

    def read_position(self, state: ob.State) -> tuple[float, float, float]: ...

    def write(self, state: ob.State, config: np.ndarray) -> None: ...


class SeededGoal(ob.GoalSampleableRegion):  # type: ignore[misc]  # (OMPL is untyped: Any)
    """The common part of a problem's OMPL sampleable goal on `si`: its `problem`, its `space`
    (subclasses declare their types: nanobind's classes take no Generic base), the threshold
    `GOAL_THRESHOLD` and OMPL's seeded generator `rng` for the goal samples (so runs stay
    reproducible). Subclasses give distanceGoal, sampleGoal and maxSampleCount."""

    def __init__(self, problem: Any, space: Any, si: ob.SpaceInformation) -> None:
        super().__init__(si)
        self.setThreshold(GOAL_THRESHOLD)
        self.problem = problem
        self.space = space
        self.rng = ou.RNG()


class EscapeGoal(SeededGoal):
    """Goal region: the base outside the reach box (distance 0); inside, the distance (m) to the
    box's nearest face."""

    problem: EscapeProblem
    space: PoseSpace

    def __init__(self, problem: EscapeProblem, space: PoseSpace, si: ob.SpaceInformation) -> None:
        super().__init__(problem, space, si)
        lo, hi = problem.reach_lower, problem.reach_upper
        read = space.read_position
        self._distance: Callable[[ob.State], float] = lambda state: goal_distance(lo, hi, read(state))

    def distanceGoal(self, state: ob.State) -> float:  # noqa: N802 (OMPL's name)
        return self._distance(state)

    def sampleGoal(self, state: ob.State) -> None:  # noqa: N802
        self.space.write(state, goal_configuration(self.problem, random_quaternion(self.rng)))

    def maxSampleCount(self) -> int:  # noqa: N802
        return GOAL_SAMPLES
