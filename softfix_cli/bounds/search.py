"""A certified lower bound on a rigid object's escape energy, by branch and bound over cells.

The model: the object is its convex pieces, an obstacle its pieces (`geometry`), and a
configuration is free when no object piece penetrates an obstacle piece deeper than tol′ (the
collision tolerance plus a stated slack, `lower_bound`). The escape energy of the start ξ_s is the
least, over continuous paths of free configurations from ξ_s to the goal region (the centre of mass
outside the open reach box), of the path's highest energy, minus E(ξ_s). For a rigid object
E = M g z of its centre of mass.

**Exclusion by collision.** A cell (`cells.Cells`) holds no free configuration if, at its centre
pose, some ball B(c, r) inside an object piece and some obstacle piece Q have
sd_Q(c) < r − tol′ − δ − 10⁻⁹ m, where sd_Q(c) is read through an upper bound on the exact signed
distance (`ObstaclePiece.sd_upper`) and δ is how far the ball's centre can move within the cell
(`Cells.motion`). Proof: at any pose of the cell the ball's centre c′ is within δ of c, and sd_Q
is 1-Lipschitz, so sd_Q(c′) < r − tol′. The ball then penetrates Q by r − sd_Q(c′) > tol′ (the
least translation that separates a ball from a convex set, or a triangle, is r − sd), and the piece
holding it penetrates Q at least as deep (separating the piece separates the ball it contains).
The 10⁻⁹ m absorbs rounding in the arithmetic. Where sd_Q is convex, a stronger corner rule
holds as well (`excluded_cells`).

**Energy.** A cell's lowest energy is M g z_lo of its position box's bottom: every configuration in
it has at least that energy.

**The bound.** The cells cover the closed reach box × S³. A path of free configurations from the
start to the goal passes through a chain of non-excluded cells, each meeting the next, from a cell
holding the start to a cell meeting the reach box's boundary (where the path first leaves the open
box), and its highest energy is at least the highest lowest-energy of that chain. So B, the least
over such chains of their highest lowest-energy (a bottleneck shortest path), is at most the
highest energy of every escape path, and L = max(0, B − E(ξ_s)) ≤ the escape energy. When no chain
joins a start cell to a goal cell, no escape path exists at all in the model: the frame is
**caged, proven**. Refining the cells of the current bottleneck chain raises B over time.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from ..physics.configuration import quat_to_matrix
from .cells import Cells, face_boxes, rotation_sine

#: Rounding allowance (m) in an exclusion test.
ROUNDING = 1e-9

#: The most a split may stretch a position box: its longest side over the side split (guides only).
ASPECT = 8.0

#: The 8 corners of a 3-box as 0/1 choices of (lo, hi) per axis.
_BOX_CORNERS = np.array([[(k >> i) & 1 for i in range(3)] for k in range(8)], dtype=bool)


class ObstaclePiece(Protocol):
    """An obstacle piece as the proof sees it: an upper bound on the exact signed distance (m).

    `convex_distance` says that the exact distance sd is a convex function of the point — true
    of the signed distance to a convex set and of the unsigned distance to one triangle, false of
    a triangle soup's least distance over many triangles (a union's). Only then may the corner rule
    of `excluded_cells` use it."""

    name: str
    convex_distance: bool

    def sd_upper(self, points: np.ndarray, cap: float = math.inf) -> np.ndarray: ...


@dataclass(frozen=True)
class Balls:
    """Balls inside the object's convex pieces, in the object's configuration frame: the frame
    whose pose the configuration ξ gives (the base link's inertial frame: position its centre of
    mass, orientation its principal axes; `World.set_configuration` → `resetBasePositionAndOrientation`).

    `centres` (K, 3) m, `radii` (K,) m: each ball lies entirely inside piece `piece[k]` (index
    into `names`, the pieces' names, as `geometry.object_balls` gives them)."""

    centres: np.ndarray
    radii: np.ndarray
    piece: np.ndarray
    names: tuple[str, ...] = ()

    def __len__(self) -> int:
        return len(self.radii)


@dataclass
class LowerBound:
    """The result: `lower_J` the proven lower bound on the escape energy (J), `caged` whether no
    escape exists in the model at all, `cells` and `excluded` the cells made and proven empty,
    `seconds` the time taken, `resolution_m` the smallest position-box side reached, and `stopped`
    why the refinement ended ('caged', 'met the upper bound', 'cells', 'time', 'resolution').
    `trace` is the bound's progress: (seconds, lower bound J, cells) each time it rose."""

    lower_J: float
    caged: bool
    cells: int
    excluded: int
    seconds: float
    resolution_m: float
    stopped: str
    tolerance_m: float
    trace: tuple[tuple[float, float, int], ...] = ()


class StartExcluded(RuntimeError):
    """The start lies in a cell proven to hold no free configuration: the start is not free in the
    model (an error, never a cage)."""


class Exclusion(NamedTuple):
    """What `excluded_cells` finds of cells: `excluded` (proven to hold no free configuration)
    and, to guide refinement only (heuristics, read through upper bounds on distances): `margin`
    (m) min over balls and pieces of sd(c) − r − δ, how near the cell's poses may come to touching;
    `axis` the position axis across
    which the nearest ball-piece pair's distance changes most over the box's corners (−1: none);
    `arm` (m) how far from the centre of mass the ball nearest to excluding the cell lies (its
    cell's rotations move it by 2 · arm · sin(θ/2))."""

    excluded: np.ndarray
    margin: np.ndarray
    axis: np.ndarray
    arm: np.ndarray


def excluded_cells(
    cells: Cells, idx: np.ndarray, balls: Balls, pieces: Sequence[ObstaclePiece], tolerance: float
) -> Exclusion:
    """For cells `idx`: is each proven to hold no free configuration (`Exclusion`)?

    A ball k (centre b, radius r) and one piece Q exclude the cell when either rule holds, with
    ρ = 2 |b| sin(θ/2) the most the cell's rotations move the ball (`Cells.motion`), h the position
    box's half-diagonal, c the ball's centre at the cell's centre pose and v_j = p_j + R(q_c) b at
    the position box's eight corners p_j:
    - **centre**: sd_Q(c) + h + ρ < r − tol′ − 10⁻⁹ m (sd_Q is 1-Lipschitz, see the module);
    - **corners**, for Q with `convex_distance`: max_j sd_Q(v_j) + ρ < r − tol′ − 10⁻⁹ m. Proof:
      at a pose (p, q) of the cell the ball's centre is p + R(q) b, within ρ of p + R(q_c) b, a
      point of the box with corners v_j; a convex function's largest value over a box is at a
      corner, so sd_Q there ≤ max_j sd_Q(v_j), and sd_Q is 1-Lipschitz. The corner rule is never
      weaker (sd_Q(v_j) ≤ sd_Q(c) + h) and much stronger where sd_Q changes slowly across the box
      (a flat face along the box: a thin box near it is excluded however wide it is).
    Either way the ball, hence its piece, penetrates Q by more than tol′ at every pose of the cell.
    sd_Q is read through `sd_upper` (an upper bound on it, so the rules stay sound)."""
    if len(idx) == 0:
        return Exclusion(np.zeros(0, dtype=bool), np.zeros(0), np.zeros(0, dtype=int), np.zeros(0))
    p, q = cells.centres(idx)
    rotations = quat_to_matrix(q)
    arm = np.einsum("nij,kj->nki", rotations, balls.centres)  # (n, K, 3): R(q_c) b
    world = p[:, None, :] + arm
    spread = np.linalg.norm(balls.centres, axis=1)
    turn = 2.0 * spread[None, :] * rotation_sine(cells.rot_lo[idx], cells.rot_hi[idx])[:, None]  # ρ (n, K)
    half = cells.half_diagonals(idx)[:, None]
    need = balls.radii[None, :] - tolerance - ROUNDING - turn  # excluded when (a bound on sd) < need
    points = world.reshape(-1, 3)
    # Distances at or beyond `cap` decide nothing here (no rule, and no margin below −tol′): pieces
    # may skip points that far (`sd_upper`'s cap), which keeps far pieces cheap.
    cap = float(balls.radii.max() + half.max() + turn.max()) + tolerance
    centre_sd = np.full(len(points), math.inf)
    hit = np.zeros(len(idx), dtype=bool)
    slack = np.full(len(idx), math.inf)  # the nearest pair's max_j sd_Q(v_j) − (r − tol′ − ρ) (m)
    axis = np.full(len(idx), -1)
    for piece in pieces:
        d = piece.sd_upper(points, cap).reshape(need.shape)
        centre_sd = np.minimum(centre_sd, d.ravel())
        hit |= (d + half < need).any(axis=1)
        if not piece.convex_distance:
            continue
        # the corner rule can hold only where the centre is deep enough (sd_Q(c) ≤ max_j sd_Q(v_j):
        # c is the corners' mean); the corners then also say how to split
        maybe = (d < need) & ~hit[:, None]
        cell_k, ball_k = np.nonzero(maybe)
        if len(cell_k) == 0:
            continue
        c = idx[cell_k]
        corners = np.where(_BOX_CORNERS[None, :, :], cells.pos_hi[c][:, None, :], cells.pos_lo[c][:, None, :])
        v = corners + arm[cell_k, ball_k][:, None, :]  # (m, 8, 3)
        at = piece.sd_upper(v.reshape(-1, 3), cap).reshape(-1, 8)
        over = at.max(axis=1) - need[cell_k, ball_k]
        hit[cell_k[over < 0]] = True
        change = np.stack([np.abs(at[:, _BOX_CORNERS[:, i]] - at[:, ~_BOX_CORNERS[:, i]]).mean(axis=1)
                           for i in range(3)], axis=1)  # fmt: skip
        order = np.lexsort((over, cell_k))  # per cell, its nearest pair first
        first = order[np.r_[True, cell_k[order][1:] != cell_k[order][:-1]]]
        better = over[first] < slack[cell_k[first]]
        slack[cell_k[first][better]] = over[first][better]
        axis[cell_k[first][better]] = np.argmax(change[first][better], axis=1)
    clear = centre_sd.reshape(need.shape) - balls.radii[None, :]
    nearest = np.argmin(clear + half + turn, axis=1)
    return Exclusion(hit, (clear - half - turn).min(axis=1), axis, spread[nearest])


def lower_bound(
    start: np.ndarray,
    start_energy: float,
    weight: float,
    reach_lower: np.ndarray,
    reach_upper: np.ndarray,
    balls: Balls,
    pieces: Sequence[ObstaclePiece],
    tolerance: float,
    upper: float = math.inf,
    max_cells: int = 200_000,
    time_limit: float = 60.0,
    min_size: float | None = None,
    gap: float = 0.0,
    drop: float = 0.0,
) -> LowerBound:
    """Refine cells of the reach box × S³ until L is within `gap` (a fraction) of `upper` (J),
    the frame is proven caged, or a budget ends (`max_cells`, `time_limit` s, position boxes
    smaller than `min_size` m). `start` is the (resolved) start configuration, `start_energy`
    E(ξ_s) J, `weight` M g N, `tolerance` tol′ m (see the module's docstring).

    For an articulated object, `balls` are the base link's alone (a subset of the object escapes
    whenever the object does) and `drop` = M g D (J), with D the most the object's centre of mass
    can lie below the base's over the joint box (`kinematics.moment_bound`): then
    E ≥ M g (z₀ − D) (gravity; elastic energy ≥ 0), and a cell's lowest energy is M g z_lo − drop."""
    t0 = time.perf_counter()
    min_size = tolerance / 8 if min_size is None else min_size
    lo, hi = np.asarray(reach_lower, float), np.asarray(reach_upper, float)
    position, quaternion = np.asarray(start[:3], float), np.asarray(start[3:7], float)
    if np.any(position <= lo) or np.any(position >= hi):
        return LowerBound(0.0, False, 0, 0, 0.0, 0.0, "start in the goal", tolerance)
    cells = Cells()
    spread = np.linalg.norm(balls.centres, axis=1)
    reach = float(np.max(spread)) if len(spread) else 0.0
    if reach == 0.0:  # every ball at the centre of mass: orientation changes nothing, one cell of it
        rot_lo, rot_hi = -np.ones((1, 4)), np.ones((1, 4))
    else:
        rot_lo, rot_hi = face_boxes()
    n = len(rot_lo)
    first = cells.add(np.repeat(lo[None], n, 0), np.repeat(hi[None], n, 0), rot_lo, rot_hi)
    cells.link_all(first)
    goal: list[bool] = []

    cost = [0.0, 0]  # seconds spent evaluating cells, cells evaluated

    def evaluate(idx: np.ndarray) -> None:
        began = time.perf_counter()
        ex, margin, axis, arm = excluded_cells(cells, idx, balls, pieces, tolerance)
        cost[0] += time.perf_counter() - began
        cost[1] += len(idx)
        at_edge = np.any(cells.pos_lo[idx] <= lo, axis=1) | np.any(cells.pos_hi[idx] >= hi, axis=1)
        goal.extend([False] * (len(cells) - len(goal)))
        for i, e, m, g, a, b in zip(idx, ex, margin, at_edge, axis, arm):
            cells.axis[int(i)] = int(a)
            cells.arm[int(i)] = float(b)
            cells.excluded[int(i)] = bool(e)
            cells.margin[int(i)] = float(m)
            cells.lowest[int(i)] = weight * float(cells.pos_lo[int(i), 2]) - drop
            goal[int(i)] = bool(g)

    evaluate(first)
    starts = cells.containing(position, quaternion)
    top = weight * float(hi[2]) - drop
    target = min(upper, top - start_energy) * (1.0 - gap) + start_energy
    proven = start_energy  # the highest level proven to separate the start from the goal (J)
    # Levels approach the upper bound (or the box's top) by halves; with no upper bound the last asks
    # for a cage (separation at the top: no cell reaches the goal at all).
    level = 0.5 * (start_energy + target)
    failed = math.inf  # the lowest level found unprovable at the current resolution (J)
    stopped, caged = "", False
    trace: list[tuple[float, float, int]] = [(time.perf_counter() - t0, 0.0, len(cells))]
    while True:
        if time.perf_counter() - t0 > time_limit:
            stopped = "time"
            break
        if len(cells) >= max_cells:
            stopped = "cells"
            break
        if any(cells.excluded[s] for s in starts):
            raise StartExcluded("the start configuration lies in a cell proven to be in collision")
        left = time_limit - (time.perf_counter() - t0)  # splits that fit the time left (2 cells each)
        most = int(left / (2.0 * cost[0] / cost[1])) if cost[0] > 0 else 4096
        outcome = _refine_level(cells, starts, goal, level, weight, tolerance, min_size, evaluate,
                                most=max(most, 16))  # fmt: skip
        starts = cells.containing(position, quaternion)
        span = max(abs(target - start_energy), 1e-12)
        if outcome == "separated":
            if level > proven:
                trace.append((time.perf_counter() - t0, level - start_energy, len(cells)))
            proven = max(proven, level)
            if level >= top:  # every cell's lowest energy is below the box's top: none reached
                caged, stopped = True, "caged"
                break
            if target - proven <= 1e-3 * span:
                if math.isinf(upper) and level < top:
                    level = top  # no upper bound: the last level asks for a cage
                    continue
                stopped = "met the upper bound"
                break
            level = proven + 0.5 * (min(failed, target) - proven)
        elif outcome == "stuck":
            failed = min(failed, level)
            if failed - proven < 1e-3 * span:
                stopped = "resolution"
                break
            level = proven + 0.5 * (failed - proven)
    bound = proven - start_energy
    if caged:
        trace.append((time.perf_counter() - t0, math.inf, len(cells)))
    alive = np.flatnonzero(np.asarray(cells.alive))
    sides = (cells.pos_hi[alive] - cells.pos_lo[alive]).max(axis=1)
    return LowerBound(
        lower_J=math.inf if caged else max(bound, 0.0),
        caged=caged,
        cells=len(cells),
        excluded=int(sum(cells.excluded[i] for i in alive)),
        seconds=time.perf_counter() - t0,
        resolution_m=float(sides.min()) if len(sides) else 0.0,
        stopped=stopped,
        tolerance_m=tolerance,
        trace=tuple(trace),
    )


def _sine(cells: Cells, c: int) -> float:
    return float(rotation_sine(cells.rot_lo[c : c + 1], cells.rot_hi[c : c + 1])[0])


#: `_split_axis`'s answer for "across the position box's longest side".
LONGEST = -1


def _split_axis(
    cells: Cells, c: int, level: float, weight: float, tolerance: float, min_size: float
) -> int | None:
    """The position axis to split cell `c` across at this level (J), `LONGEST`, or None if splitting
    it cannot help: across its height if the level cuts it (its upper part may drop out), across
    the axis where the nearest ball-piece distance changes most if it may touch (`Exclusion.axis`),
    each unless that stretches the box beyond `ASPECT`."""
    side = cells.pos_hi[c] - cells.pos_lo[c]
    longest = float(side.max())
    if longest < min_size:
        return None
    if cells.lowest[c] + weight * float(side[2]) > level:
        axis = 2
    elif cells.margin[c] < -tolerance:  # some of its poses may penetrate beyond tol′
        axis = cells.axis[c]
    else:
        return None
    return axis if axis >= 0 and side[axis] * ASPECT >= longest else LONGEST


def _refine_level(
    cells: Cells,
    starts: list[int],
    goal: list[bool],
    level: float,
    weight: float,
    tolerance: float,
    min_size: float,
    evaluate: Callable[[np.ndarray], None],
    share: float = 0.25,
    most: int = 4096,
) -> str:
    """One round at one energy level (J): search the non-excluded cells whose lowest energy is at
    most `level` from the start cells. 'separated' if no goal cell is reached (no escape path
    stays below the level); otherwise split the cells that could change that (`_split_axis`) on
    the search tree's chains from a start cell to the goal cells reached, in the order reached,
    until about `share` of the cells (at most `most`) are chosen, and return 'refined', or 'stuck'
    if a chain has none left to split (the level is not provable at this resolution).

    A round costs a search over all the cells, so each splits a share of them, not one chain's."""
    excluded, lowest = cells.excluded, cells.lowest
    seen = {s: s for s in starts if not excluded[s] and lowest[s] <= level}
    queue = deque(seen)
    reached: list[int] = []
    while queue:
        c = queue.popleft()
        if goal[c]:
            reached.append(c)
            continue
        for n in cells.neighbours[c]:
            if n not in seen and not excluded[n] and lowest[n] <= level:
                seen[n] = c
                queue.append(n)
    if not reached:
        return "separated"
    rule: dict[int, int] = {}  # cell → the position axis to split it across (or LONGEST)
    helps: dict[int, bool] = {}  # does the chain from a start cell to this one hold a useful cell?
    quota = min(max(256, int(share * len(cells))), 4096, most)
    stuck = False
    for end in reached:
        trail = []
        c = end
        while c not in helps:
            trail.append(c)
            if seen[c] == c:
                break
            c = seen[c]
        found = helps.get(c, False)
        for c in reversed(trail):
            axis = _split_axis(cells, c, level, weight, tolerance, min_size)
            if axis is not None:
                rule[c] = axis
            found = found or axis is not None
            helps[c] = found
        stuck = stuck or not found
        if len(rule) >= quota:
            break
    if not rule:
        return "stuck"
    new: list[np.ndarray] = []
    for c, axis in sorted(rule.items()):
        h = 0.5 * float(np.linalg.norm(cells.pos_hi[c] - cells.pos_lo[c]))
        if 2.0 * cells.arm[c] * float(_sine(cells, c)) > h:  # the nearest ball's turn moves it more
            new.append(cells.split(c, True))
        else:
            new.append(cells.split(c, False, axis=None if axis == LONGEST else axis))
    evaluate(np.concatenate(new))
    return "stuck" if stuck else "refined"
