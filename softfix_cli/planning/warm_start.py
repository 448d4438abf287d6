"""Warm starts: a neighbouring frame's escape path as a candidate for this frame.

Along a manipulation, frame i + 1's configuration is close to frame i's and its obstacles are
where they were or a little further on, so the route by which the object escaped frame i often
escapes frame i + 1 too. `carried_path` makes that route one of this frame's paths: from this
frame's start straight to the nearest state of the old path, then along it. Where an obstacle
has moved into that route (a closing finger), the states it now overlaps are pushed out of it
along the contact normals, as far as an obstacle moves in a frame (`CARRY_MOVE`), so the route
follows the finger. The candidate is used only if it is an escape path here — every state and
edge collision-free at the certificate resolution against this frame's obstacles, and its end in
this frame's goal region — so a warm start can lower a run's bound but never make it unsound.
Where the obstacles stand as they stood in the path's own frame and its edges were certified
there, that certificate holds here too: only its waypoints and the new first edge are checked.
A carried path enters a run like the trivial escapes do: as the bound the planner starts from;
a `steady` one (the landscape barely changed) also shortens the run's stall (`run`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .context import PlanningContext
from .refine import Unfinished, certify

#: How far (m) a carried path's state may be pushed out of an obstacle that moved into it since
#: the path's frame: the starfish gripper's closing thumb sweeps up to 5 cm per frame at its tip
#: (0.17 rad at 0.27 m).
CARRY_MOVE = 0.06


#: A carried path is a steady warm start when its bound here is within this fraction of its
#: bound in its own frame (and the obstacles have not moved): see `steady`.
STEADY_TOLERANCE = 0.05


@dataclass(frozen=True)
class Hint:
    """Another frame's escape path (waypoints (K, 7 + nj)) offered as a warm start: `bound`, the
    escape energy (J) it gave in its own frame (+inf: not known); `certified`, whether it passed
    `refine.certify` there; `unmoved`, whether every obstacle stands here exactly as it stood there
    (same collision tolerance) — with `certified`, its certificate then holds here too."""

    path: np.ndarray
    bound: float = math.inf
    certified: bool = False
    unmoved: bool = False


def as_hint(hint: Hint | np.ndarray) -> Hint:
    """`hint` as a `Hint` (plain waypoints: nothing known of their own frame)."""
    return hint if isinstance(hint, Hint) else Hint(np.asarray(hint, dtype=float))


def steady(hint: Hint, bound: float) -> bool:
    """Whether the landscape has barely changed since `hint`'s frame: the obstacles stand as they
    stood and the carried path's bound here (J) is within `STEADY_TOLERANCE` of its bound there.
    Measured on the paper's ring-hooks and fish: the frames where this fails are those where the
    object is being caught (its escape energy jumps from frame to frame), and only there did a
    run improve on its carried bound after a long pause."""
    known = math.isfinite(hint.bound) and hint.bound > 0
    return hint.unmoved and known and abs(bound / hint.bound - 1.0) <= STEADY_TOLERANCE


def carried_path(
    ctx: PlanningContext,
    hint: Hint | np.ndarray,
    memo: dict[bytes, list[np.ndarray] | None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> np.ndarray | None:
    """Waypoints (K, 7 + nj) of `hint` (another frame's escape path) re-anchored at this
    frame's start, or None when that is not an escape path here. `memo` is the run's edge
    certificate memo (the path's edges are certified into it, so keeping it costs nothing).
    `stop()` is asked before each collision query: once it holds, `refine.Unfinished` is raised
    (the run's limit came first)."""
    hint = as_hint(hint)
    old = hint.path
    problem = ctx.problem
    start = problem.start
    if old.ndim != 2 or len(old) < 2 or old.shape[1] != start.shape[0] or not np.isfinite(old).all():
        return None
    if not problem.in_goal(old[-1]):
        return None
    nearest = max(int(np.argmin(ctx.space.distance(start[None], old))), 1)
    path = np.vstack([start[None], old[nearest:]])
    memo = {} if memo is None else memo
    if hint.certified and hint.unmoved:  # the old edges keep their certificate: check the states
        memo.update({a.tobytes() + b.tobytes(): [b] for a, b in zip(path[1:], path[2:])})
    if any(_stopped(stop) or problem.collides(state) for state in path[1:]):
        repaired = pushed_clear(ctx, path, stop)
        if repaired is None:
            return None
        path = repaired
    if certify(ctx, path, memo, stop) is None:
        return None
    return path


def _stopped(stop: Callable[[], bool] | None) -> bool:
    """False, or raises `refine.Unfinished` once `stop()` holds."""
    if stop is not None and stop():
        raise Unfinished
    return False


def pushed_clear(
    ctx: PlanningContext, path: np.ndarray, stop: Callable[[], bool] | None = None
) -> np.ndarray | None:
    """`path` split into its checking segments, each state in collision pushed out of the
    obstacles by at most `CARRY_MOVE` m (`kinds.Problem.push_out`); None where that does not free one.
    `stop()`: as for `carried_path`."""
    problem = ctx.problem
    dense = ctx.space.interpolate_path(path, ctx.space.segment_counts(path))
    for i in range(1, len(dense)):
        if not _stopped(stop) and problem.collides(dense[i]):
            fixed, contacts = problem.push_out(dense[i], CARRY_MOVE)
            if contacts or problem.collides(fixed):  # (the check also sees what push-out does not)
                return None
            dense[i] = fixed
    return dense
