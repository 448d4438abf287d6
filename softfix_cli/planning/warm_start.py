"""Warm starts: a neighbouring frame's escape path as a candidate for this frame.

Along a manipulation, frame i + 1's configuration is close to frame i's and its obstacles are
where they were or a little further on, so the route by which the object escaped frame i often
escapes frame i + 1 too. `carried_path` makes that route one of this frame's paths: from this
frame's start straight to the nearest state of the old path, then along it. The candidate is
used only if it is an escape path here — every state and edge collision-free at the certificate
resolution against this frame's obstacles, and its end in this frame's goal region — so a warm
start can lower a run's bound but never make it unsound. It enters a run like the trivial
escapes do: as the bound the planner starts from.
"""

from __future__ import annotations

import numpy as np

from ..configuration import distance
from .context import PlanningContext
from .problem import in_goal
from .refine import certify


def carried_path(
    ctx: PlanningContext, hint: np.ndarray, memo: dict[bytes, list[np.ndarray] | None] | None = None
) -> np.ndarray | None:
    """Waypoints (K, 7 + nj) of `hint` (another frame's escape path) re-anchored at this
    frame's start, or None when that is not an escape path here. `memo` is the run's edge
    certificate memo (the path's edges are certified into it, so keeping it costs nothing)."""
    problem, world = ctx.problem, ctx.problem.world
    start = problem.start
    if hint.ndim != 2 or len(hint) < 2 or hint.shape[1] != start.shape[0] or not np.isfinite(hint).all():
        return None
    if not in_goal(problem, hint[-1]):
        return None
    nearest = max(int(np.argmin(distance(start[None], hint))), 1)
    path = np.vstack([start[None], hint[nearest:]])
    if any(world.in_collision(state) for state in path[1:]):
        return None
    if certify(ctx, path, memo) is None:
        return None
    return path
