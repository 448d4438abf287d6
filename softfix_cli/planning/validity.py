"""State validity: collision-free within the tolerance, and optionally inside a sublevel set.

The incremental baseline restricts the search to the sublevel set U(ξ_s, u) = {E ≤ E(ξ_s) + u}
by setting `ceiling` = E(ξ_s) + u; BIT* leaves it at +inf and prices energy in its objective.
"""

from __future__ import annotations

import math

from ompl import base as ob

from ..energy import EnergyModel
from ..world import World
from .space import EscapeSpace


class ValidityChecker:
    """Callable OMPL validity check that counts its calls."""

    def __init__(self, world: World, space: EscapeSpace, energy: EnergyModel) -> None:
        self.world = world
        self.space = space
        self.energy = energy
        self.ceiling = math.inf
        self.calls = 0

    def __call__(self, state: ob.State) -> bool:
        self.calls += 1
        config = self.space.read(state)
        if self.ceiling < math.inf and self.energy.total_one(config) >= self.ceiling:
            return False
        return not self.world.in_collision(config)
