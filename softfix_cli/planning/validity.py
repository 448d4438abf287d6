"""State validity: collision-free within the tolerance, and optionally inside a sublevel set.

`ValidityChecker` is OMPL's state validity callback and softfix's own planner's check alike;
every check is counted in the run's shared `Checks`. The incremental baseline gives each round a
checker of its own with a ceiling E(ξ_s) + u: the sublevel set U(ξ_s, u) = {E < E(ξ_s) + u};
BIT* prices energy in its cost instead and checks collisions only. What "collision" means is the
problem's (`kinds.Problem.collides`: an object penetrating an obstacle or itself; a band's
segments penetrating an obstacle, or an inextensible band overstretched).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from ompl import base as ob

from .kinds import Problem, Space


@dataclass
class Checks:
    """How many configurations a run's validity checkers were asked about (`count`), and how
    many of those a sublevel set's ceiling refused by their energy alone, without a collision
    query (`above`)."""

    count: int = 0
    above: int = 0


class ValidityChecker:
    """Callable OMPL validity check (collision-free and, with a finite `ceiling` in J, below it)."""

    def __init__(self, problem: Problem, space: Space, checks: Checks, ceiling: float = math.inf) -> None:
        self.space = space
        self.energy = problem.world.energy
        self.collides = problem.collides
        self.checks = checks
        self.ceiling = ceiling

    def __call__(self, state: ob.State) -> bool:
        return self.valid(self.space.read(state))

    def valid(self, config: np.ndarray) -> bool:
        """True when configuration ξ is collision-free (and below the ceiling)."""
        self.checks.count += 1
        if self.ceiling < math.inf and self.energy.total_one(config) >= self.ceiling:
            self.checks.above += 1
            return False
        return not self.collides(config)


@lru_cache(maxsize=256)
def check_order(n: int) -> np.ndarray:
    """The interior states k (0 < k < n) of an edge of n segments in bisection order, so that a
    blocked edge is found blocked after few checks."""
    order, seen, queue = [], set(), [(1, n - 1)]
    while queue:
        lo, hi = queue.pop(0)
        if lo > hi:
            continue
        mid = (lo + hi) // 2
        if mid not in seen:
            seen.add(mid)
            order.append(mid)
        queue += [(lo, mid - 1), (mid + 1, hi)]
    indices: np.ndarray = np.asarray(order, dtype=int)
    return indices
