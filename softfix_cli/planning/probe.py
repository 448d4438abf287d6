"""The paper's trivial escape trajectories, tried before any sampling.

From the start, move horizontally at constant height in one of several directions until the
base is outside the footprint of the inflated ball B, then straight down below every obstacle
(joints relaxing to 0 on the way), then across to the goal point. Any collision-free one is an
escape path; for an object that can slide off sideways (a ring not yet on the hook, a body on a
table) it shows escape energy ≈ 0 directly, where a sampler would rarely find the thin slab of
states at the start's height.
"""

from __future__ import annotations

import math

import numpy as np

from ..configuration import JOINTS, POSITION
from .context import PlanningContext

DIRECTIONS = 8


def probe_paths(ctx: PlanningContext) -> list[np.ndarray]:
    """The candidate trivial escape paths as (4, 7 + nj) waypoint arrays."""
    p = ctx.problem
    start = p.start
    center = p.ball_center[:2]
    clear = p.ball_radius * 1.02
    paths = []
    for k in range(DIRECTIONS):
        d = np.array([math.cos(2 * math.pi * k / DIRECTIONS), math.sin(2 * math.pi * k / DIRECTIONS)])
        rel = start[:2] - center
        # Smallest t ≥ 0 with |rel + t d| = clear (0 if the start is already outside).
        b, c = float(rel @ d), float(rel @ rel) - clear * clear
        t = 0.0 if c >= 0 else -b + math.sqrt(b * b - c)
        side = start.copy()
        side[:2] = start[:2] + t * d
        below = side.copy()
        below[2] = p.goal_position[2]
        below[JOINTS] = 0.0
        goal = below.copy()
        goal[POSITION] = p.goal_position
        waypoints = np.array([start, side, below, goal])
        if np.all(waypoints[:, :3] >= p.lower) and np.all(waypoints[:, :3] <= p.upper):
            paths.append(waypoints)
    return paths


def trivial_escape(ctx: PlanningContext) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """The lowest escape bound (J) among collision-free trivial paths, with its path and critical
    configuration; (+inf, None, None) when every one collides."""
    best: tuple[float, np.ndarray | None, np.ndarray | None] = (math.inf, None, None)
    si = ctx.space.si
    for waypoints in probe_paths(ctx):
        states = [ctx.space.state(w) for w in waypoints]
        if all(si.checkMotion(a, b) for a, b in zip(states, states[1:])):
            bound, path, critical = ctx.evaluate(states)
            if bound < best[0]:
                best = (bound, path, critical)
    return best
