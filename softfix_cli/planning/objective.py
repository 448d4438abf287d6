"""The max-energy path cost: a path costs max over its states of E − E(ξ_s) (combine = max).

Edge cost is the maximum over the edge's interpolated states, at the same segment count the
motion validator uses — not only its endpoints, which could hide an energy bump. For a rigid
object E = m g z is affine along every edge (z interpolates linearly), so the endpoint maximum
is that maximum exactly and is used as such; an articulated object's or a band's (springs) is not,
and its edges are evaluated at their checked states, interpolated and counted by the problem's
space (`kinds.Space`). The heuristic E(ξ₂) − E(ξ_s) is admissible: any path through ξ₂ costs at
least that.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from ompl import base as ob

from ..physics.energy import EnergyModel
from .kinds import Energy, Space
from .space import EscapeSpace


class MaxEnergyObjective(ob.OptimizationObjective):  # type: ignore[misc]  # (OMPL is untyped: Any)
    """OMPL objective whose cost is the peak energy rise above the start, in J."""

    def __init__(self, space: Space, energy: Energy, start_energy: float) -> None:
        super().__init__(space.si)
        self.space = space
        self.energy = energy
        self.start_energy = start_energy
        self._memo: dict[bytes, float] = {}
        self.setCostThreshold(ob.Cost(-math.inf))  # never stop early as "good enough"
        self.rise: Callable[[ob.State], float]
        self.edge_rise: Callable[[ob.State, ob.State], float]
        if energy.is_rigid and isinstance(space, EscapeSpace) and isinstance(energy, EnergyModel):
            weight = energy.gravity * energy.chain.total_mass
            offset = start_energy
            height = space.read_height
            self.rise = lambda s: weight * height(s) - offset
            self.edge_rise = lambda a, b: max(weight * height(a), weight * height(b)) - offset
        else:
            self.rise = self._rise
            self.edge_rise = self._edge_rise

    def _rise(self, state: ob.State) -> float:
        # BIT* asks about the same few thousand states many times (27× each on the fish), so an
        # articulated object's energy is memoised on the state's values. (Not on the Python
        # wrapper: OMPL's samplers refill one state buffer for every draw.)
        config = self.space.read(state)
        key = config.tobytes()
        rise = self._memo.get(key)
        if rise is None:
            rise = self.energy.total_one(config) - self.start_energy
            self._memo[key] = rise
        return rise

    def _edge_rise(self, a: ob.State, b: ob.State) -> float:
        ca, cb = self.space.read(a), self.space.read(b)
        n = self.space.segment_count(ca, cb)
        states = self.space.interpolate(ca, cb, np.arange(n + 1) / n)
        return float(np.max(self.energy.total(states))) - self.start_energy

    def stateCost(self, state: ob.State) -> ob.Cost:  # noqa: N802 (OMPL's names)
        return ob.Cost(self.rise(state))

    def motionCost(self, a: ob.State, b: ob.State) -> ob.Cost:  # noqa: N802
        return ob.Cost(self.edge_rise(a, b))

    def combineCosts(self, c1: ob.Cost, c2: ob.Cost) -> ob.Cost:  # noqa: N802
        return c1 if c1.value() >= c2.value() else c2

    def identityCost(self) -> ob.Cost:  # noqa: N802
        return ob.Cost(0.0)

    def motionCostHeuristic(self, a: ob.State, b: ob.State) -> ob.Cost:  # noqa: N802
        return ob.Cost(self.rise(b))
