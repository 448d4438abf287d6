"""The paper's trivial escape trajectories, tried before any sampling, and their lifted variants.

From the start, move horizontally at constant height in one of several directions until the
base is outside the footprint of the reach box (then nothing can touch the object: it is in the
goal region), or straight down until it is below the reach box (a band's paths:
`BandProblem.probe_paths`). Any collision-free one is an escape path at the start's energy; for
an object that can slide off sideways (a ring not yet on the hook, a body on a table) or fall
past the obstacles it shows escape energy ≈ 0 directly, where a sampler would rarely find the
thin slab of states at the start's height.

When none is free, the sideways paths are tried after first lifting the object straight up by
increasing heights h, and lowering it again outside the footprint (the energy rise of such a
path is the lift's m g h for a rigid object or a band moved rigidly; its end is not its peak, so
peak descent can work): the lowest free one is a quick first upper bound — e.g. for an object
that must be raised a few millimetres over a closing finger — which the planners then try to
improve.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .context import PlanningContext


def probe_paths(ctx: PlanningContext, lift: float = 0.0) -> list[np.ndarray]:
    """The candidate trivial escape paths after lifting by `lift` m, as waypoint arrays (the
    problem's own: `EscapeProblem.probe_paths`, `BandProblem.probe_paths`)."""
    return ctx.problem.probe_paths(lift)


#: Lift heights tried, as fractions of the room above the start (ascending).
LIFT_LEVELS = 24


def lift_heights(ctx: PlanningContext) -> np.ndarray:
    """0 and then `LIFT_LEVELS` heights (m) up to the top of the search bounds, ascending."""
    room = ctx.problem.room_above()
    if room <= 0.0:  # (an open band: its ends hold it where it is)
        return np.zeros(1)
    return np.concatenate([[0.0], room * (np.arange(1, LIFT_LEVELS + 1) / LIFT_LEVELS) ** 2])


def trivial_escape(
    ctx: PlanningContext,
    heights: np.ndarray | None = None,
    below: float = math.inf,
    stop: Callable[[], bool] | None = None,
) -> tuple[float, np.ndarray | None]:
    """The lowest escape bound (J) among collision-free trivial paths at the lowest lift that has
    one, with its waypoints; (+inf, None) when every one collides. `heights`: the lifts to try (m,
    ascending; default `lift_heights`); lifts whose rise M g h is `below` (J) or more — no better
    than a bound already known — are not tried. Once `stop()` holds (asked before each path) the
    best path found so far at the lift being tried is returned."""
    si = ctx.space.si
    weight = ctx.problem.world.energy.weight
    for lift in lift_heights(ctx) if heights is None else heights:
        if weight * lift >= below:
            break
        best: tuple[float, np.ndarray | None] = (math.inf, None)
        for waypoints in ctx.problem.probe_paths(lift):
            if stop is not None and stop():
                return best
            states = [ctx.space.state(w) for w in waypoints]
            if all(si.checkMotion(a, b) for a, b in zip(states, states[1:])):
                bound, _ = ctx.evaluate(waypoints)
                if bound < best[0]:
                    best = (bound, waypoints)
        if best[1] is not None:
            return best
    return math.inf, None
