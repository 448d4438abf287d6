"""Swept edges: is every configuration on an edge — not only sampled ones — within the collision
tolerance?

Conservative advancement from t = 0 along the edge a → b. At the state at t the world says how
far every point of the object may move and stay within the tolerance τ (its room: for a rigid or
articulated object the signed distances to the obstacles d_o and between its checked link pairs
d_l, `World.separations`, min(d_o + τ, (d_l + τ) / 2); for a band its clearance plus τ,
`BandWorld.clearance`). Between the states at t and t' no point moves further than v |t' − t|
(`Space.speed`); an obstacle's signed distance to a convex piece of the object changes by at most
that much (for penetrating pieces too: the depth of a convex overlap grows at most as fast as the
pieces move) and a pair of links' by twice that. So every state up to t + β / v, β the room less
`SWEEP_SLACK`, is within the tolerance, and the next state measured is that one. The room is
asked for up to a cap (`REACH_GROWTH` times the room last found): distances capped there are a
lower bound still, and a query near contact costs a hundredth of one reaching the edge's end.
Where the path grazes an obstacle at nearly the tolerance's depth (β below `STALL_FRACTION` τ)
the sweep cannot advance; there states are checked `FINE_STEP` τ of motion apart until β
recovers (τ reckoned as `TOLERANCE_FLOOR` at least): sampled, not swept. PyBullet's distances
are taken as exact to `SWEEP_SLACK`: this is a check, not a proof.

`softfix verify` sweeps every edge of a stored path; a run sweeps the edges of the path it reports
that are pressed against the obstacles (`refine.certify_edges` with `swept`, `run.PathFound.
settle`), so that a reported path passes `softfix verify`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..physics.band_world import BandWorld
from .kinds import PlanningWorld, Space

#: How far (m) PyBullet's signed distances are trusted: each swept step keeps this in hand.
SWEEP_SLACK = 1e-6
#: Below this fraction of the tolerance a sweep step is too short to advance: the path grazes an
#: obstacle at nearly the tolerance's depth, and states are checked `FINE_STEP` τ of motion apart.
STALL_FRACTION = 1e-3
FINE_STEP = 0.1
#: The least tolerance (m) those two are reckoned from: with τ = 0 a state touching within
#: `SWEEP_SLACK` (no contact deeper than τ) would otherwise be measured again and again, and a
#: grazing one advanced by ever shorter steps. (The benchmark's scenes have τ of 0.2 mm or more.)
TOLERANCE_FLOOR = 1e-4
#: A sweep asks the world for room up to `REACH_GROWTH` times the room it last found, and
#: `REACH_FLOOR` τ at least: a query up to a smaller cap costs less (PyBullet reports fewer pairs
#: near contact), and its room, the distances capped there, is still a lower bound. A sweep leaving
#: contact takes a few more steps than with the whole rest of the edge asked every time.
REACH_FLOOR, REACH_GROWTH = 4.0, 4.0


@dataclass(frozen=True)
class Sweep:
    """The outcome of sweeping one edge: `t`, the fraction along it of the first state found deeper
    than the tolerance (None: none is), `contacts` there (deeper than τ; empty when the state is
    only within `SWEEP_SLACK` of τ deep), and `queries`, the number of states measured."""

    t: float | None
    queries: int
    contacts: list[Any] = field(default_factory=list)

    def reason(self, tolerance: float) -> str:
        """Why the edge is not within the tolerance τ (m; '' if it is), naming its deepest contact."""
        if self.t is None:
            return ""
        if not self.contacts:
            return f"at t = {self.t:.6f}: within {SWEEP_SLACK:g} m of penetrating by the tolerance"
        worst = max(self.contacts, key=lambda c: c.depth)
        depth = f"by {worst.depth:.4g} m (tolerance {tolerance:g} m)"
        return f"at t = {self.t:.6f}: penetrates obstacle '{worst.obstacle}' {depth}"


def sweep(world: PlanningWorld, space: Space, a: np.ndarray, b: np.ndarray) -> Sweep:
    """Sweep the edge a → b of `space` (its interpolation and its bound on the points' speed) in
    `world`, a rigid or articulated object's `World` or a band's `BandWorld` (see the module
    docstring). Every state measured counts as a query of the world (a run's work)."""
    tolerance = world.tolerance
    room: Callable[[np.ndarray, float], float]
    penetrating: Callable[[np.ndarray], list[Any]]
    if isinstance(world, BandWorld):
        band = world

        def room(state: np.ndarray, cap: float) -> float:
            return band.clearance(state, cap) + tolerance

        def penetrating(state: np.ndarray) -> list[Any]:
            return list(band.penetrations(state))

    else:
        body: Any = world  # (a `physics.world.World`)

        def room(state: np.ndarray, cap: float) -> float:
            obstacles, links = body.separations(state, cap)
            return float(min(obstacles + tolerance, 0.5 * (links + tolerance)))

        def penetrating(state: np.ndarray) -> list[Any]:
            return list(body.penetrations(state, include_self=True))

    return advance(a, b, space.speed(a, b), space.interpolate, room, penetrating, tolerance)


def advance(
    a: np.ndarray,
    b: np.ndarray,
    speed: float,
    along: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    room: Callable[[np.ndarray, float], float],
    penetrating: Callable[[np.ndarray], list[Any]],
    tolerance: float,
) -> Sweep:
    """Conservative advancement along the edge a → b (the module docstring): `speed` bounds how
    far (m) any point of the object moves per unit of t, `along` interpolates the edge,
    `room(state, cap)` is how far (m, up to about `cap`) every point may move from `state` and stay
    within the tolerance τ, `penetrating(state)` the contacts deeper than τ there."""
    if speed <= 0.0:
        if room(a, 2 * SWEEP_SLACK) > 0.0:
            return Sweep(None, 1)
        return Sweep(0.0, 1, penetrating(a))
    grain, least = max(tolerance, TOLERANCE_FLOOR), REACH_FLOOR * tolerance
    t, queries, reach = 0.0, 0, least
    while True:
        state = a if t == 0.0 else along(a, b, np.array([t]))[0]
        remaining = (1.0 - t) * speed
        asked = min(remaining, reach)
        budget = room(state, asked + 2 * SWEEP_SLACK) - SWEEP_SLACK
        queries += 1
        if budget >= remaining:
            return Sweep(None, queries)
        reach = max(REACH_GROWTH * budget, least)
        if budget < STALL_FRACTION * grain:
            contacts = penetrating(state)
            if contacts:
                return Sweep(t, queries, contacts)
            if t >= 1.0:  # (the end state, within SWEEP_SLACK of τ deep, is checked as a state)
                return Sweep(None, queries)
            budget = FINE_STEP * grain
        t = min(t + budget / speed, 1.0)
