"""The paper's trivial escape trajectories, tried before any sampling, and their lifted variants.

From the start, move horizontally at constant height in one of several directions until the
base is outside the footprint of the inflated ball B, then straight down below every obstacle
(joints relaxing to 0 on the way), then across to the goal point. Any collision-free one is an
escape path; for an object that can slide off sideways (a ring not yet on the hook, a body on a
table) it shows escape energy ≈ 0 directly, where a sampler would rarely find the thin slab of
states at the start's height.

When none is free, the same paths are tried after first lifting the object straight up by
increasing heights h (the energy rise of such a path is the lift's m g h for a rigid object):
the lowest free one is a quick first upper bound — e.g. for an object that must be raised a few
millimetres over a closing finger — which the planners then try to improve.
"""

from __future__ import annotations

import math

import numpy as np

from ..configuration import JOINTS, POSITION
from .context import PlanningContext

DIRECTIONS = 8
#: Lift heights tried, as fractions of the room above the start (ascending).
LIFT_LEVELS = 24


def probe_paths(ctx: PlanningContext, lift: float = 0.0) -> list[np.ndarray]:
    """The candidate trivial escape paths after lifting by `lift` m, as waypoint arrays."""
    p = ctx.problem
    start = p.start
    raised = start.copy()
    raised[2] += lift
    center = p.ball_center[:2]
    clear = p.ball_radius * 1.02
    paths = []
    for k in range(DIRECTIONS):
        d = np.array([math.cos(2 * math.pi * k / DIRECTIONS), math.sin(2 * math.pi * k / DIRECTIONS)])
        rel = start[:2] - center
        # Smallest t ≥ 0 with |rel + t d| = clear (0 if the start is already outside).
        b, c = float(rel @ d), float(rel @ rel) - clear * clear
        t = 0.0 if c >= 0 else -b + math.sqrt(b * b - c)
        side = raised.copy()
        side[:2] = start[:2] + t * d
        below = side.copy()
        below[2] = p.goal_position[2]
        below[JOINTS] = 0.0
        goal = below.copy()
        goal[POSITION] = p.goal_position
        waypoints = np.array([start, raised, side, below, goal] if lift > 0 else [start, side, below, goal])
        if np.all(waypoints[:, :3] >= p.lower) and np.all(waypoints[:, :3] <= p.upper):
            paths.append(waypoints)
    return paths


def lift_heights(ctx: PlanningContext) -> np.ndarray:
    """0 and then `LIFT_LEVELS` heights (m) up to the top of the search bounds, ascending."""
    room = float(ctx.problem.upper[2] - ctx.problem.start[2])
    return np.concatenate([[0.0], room * (np.arange(1, LIFT_LEVELS + 1) / LIFT_LEVELS) ** 2])


def trivial_escape(ctx: PlanningContext) -> tuple[float, np.ndarray | None]:
    """The lowest escape bound (J) among collision-free trivial paths at the lowest lift that has
    one, with its waypoints; (+inf, None) when every one collides."""
    si = ctx.space.si
    for lift in lift_heights(ctx):
        best: tuple[float, np.ndarray | None] = (math.inf, None)
        for waypoints in probe_paths(ctx, lift):
            states = [ctx.space.state(w) for w in waypoints]
            if all(si.checkMotion(a, b) for a, b in zip(states, states[1:])):
                bound, _ = ctx.evaluate(waypoints)
                if bound < best[0]:
                    best = (bound, waypoints)
        if best[1] is not None:
            return best
    return math.inf, None
