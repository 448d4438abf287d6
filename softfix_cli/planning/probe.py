"""The paper's trivial escape trajectories, tried before any sampling, and their lifted variants.

From the start, move horizontally at constant height in one of several directions until the
base is outside the footprint of the reach box (then nothing can touch the object: it is in the
goal region), or straight down until it is below the reach box. Any collision-free one is an
escape path at the start's energy; for an object that can slide off sideways (a ring not yet on
the hook, a body on a table) or fall past the obstacles it shows escape energy ≈ 0 directly,
where a sampler would rarely find the thin slab of states at the start's height.

When none is free, the sideways paths are tried after first lifting the object straight up by
increasing heights h, and lowering it again outside the footprint (the energy rise of such a
path is the lift's m g h for a rigid object; its end is not its peak, so peak descent can work):
the lowest free one is a quick first upper bound — e.g. for an object that must be raised a few
millimetres over a closing finger — which the planners then try to improve.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .context import PlanningContext

DIRECTIONS = 8
#: Lift heights tried, as fractions of the room above the start (ascending).
LIFT_LEVELS = 24
#: How far (m) past the reach box's face a probe path ends, so its end is surely in the goal.
BEYOND = 1e-4


def probe_paths(ctx: PlanningContext, lift: float = 0.0) -> list[np.ndarray]:
    """The candidate trivial escape paths after lifting by `lift` m, as waypoint arrays."""
    p = ctx.problem
    start = p.start
    raised = start.copy()
    raised[2] += lift
    lo, hi = p.reach_lower[:2], p.reach_upper[:2]
    paths = []
    for k in range(DIRECTIONS):
        d = np.array([math.cos(2 * math.pi * k / DIRECTIONS), math.sin(2 * math.pi * k / DIRECTIONS)])
        # Smallest t >= 0 that takes the base out of the box's footprint along d.
        with np.errstate(divide="ignore", invalid="ignore"):
            exits = np.where(d > 0, (hi - start[:2]) / d, np.where(d < 0, (lo - start[:2]) / d, np.inf))
        side = start.copy()
        side[:2] = start[:2] + (max(float(np.min(exits)), 0.0) + BEYOND) * d
        if lift > 0:  # up, across at the lifted height, and down again outside the footprint
            over = side.copy()
            over[2] = raised[2]
            paths.append(np.array([start, raised, over, side]))
        else:
            paths.append(np.array([start, side]))
    if lift == 0:
        below = start.copy()
        below[2] = p.reach_lower[2] - BEYOND
        paths.append(np.array([start, below]))
    return [w for w in paths if np.all(w[:, :3] >= p.lower) and np.all(w[:, :3] <= p.upper)]


def lift_heights(ctx: PlanningContext) -> np.ndarray:
    """0 and then `LIFT_LEVELS` heights (m) up to the top of the search bounds, ascending."""
    room = float(ctx.problem.upper[2] - ctx.problem.start[2])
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
        for waypoints in probe_paths(ctx, lift):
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
