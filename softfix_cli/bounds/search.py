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
The 10⁻⁹ m absorbs rounding in the arithmetic.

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
from typing import Protocol

import numpy as np

from ..physics.configuration import quat_to_matrix
from .cells import Cells, face_boxes, rotation_sine

#: Rounding allowance (m) in an exclusion test.
ROUNDING = 1e-9


class ObstaclePiece(Protocol):
    """An obstacle piece as the proof sees it: an upper bound on the exact signed distance (m)."""

    name: str

    def sd_upper(self, points: np.ndarray) -> np.ndarray: ...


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


def excluded_cells(
    cells: Cells, idx: np.ndarray, balls: Balls, pieces: Sequence[ObstaclePiece], tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """For cells `idx`: is each proven to hold no free configuration (the exclusion rule above)?
    Also each cell's margin (m): min over balls and pieces of sd_upper(c) − r − δ, a heuristic of
    how near the cell comes to touching (it guides refinement only; the proof uses the rule:
    excluded when some ball has sd_upper(c) − r + δ < −tol′ − 10⁻⁹ m)."""
    if len(idx) == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    p, q = cells.centres(idx)
    rotations = quat_to_matrix(q)
    world = p[:, None, :] + np.einsum("nij,kj->nki", rotations, balls.centres)
    spread = np.linalg.norm(balls.centres, axis=1)
    motion = cells.motion(idx, spread)
    points = world.reshape(-1, 3)
    margin = np.full(len(points), math.inf)
    for piece in pieces:
        margin = np.minimum(margin, piece.sd_upper(points))
    clear = margin.reshape(motion.shape) - balls.radii[None, :]
    hit: np.ndarray = (clear + motion < -tolerance - ROUNDING).any(axis=1)
    return hit, (clear - motion).min(axis=1)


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

    def evaluate(idx: np.ndarray) -> None:
        ex, margin = excluded_cells(cells, idx, balls, pieces, tolerance)
        at_edge = np.any(cells.pos_lo[idx] <= lo, axis=1) | np.any(cells.pos_hi[idx] >= hi, axis=1)
        goal.extend([False] * (len(cells) - len(goal)))
        for i, e, m, g in zip(idx, ex, margin, at_edge):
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
        outcome = _refine_level(cells, starts, goal, level, weight, reach, tolerance, min_size, evaluate)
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


def _refine_level(
    cells: Cells,
    starts: list[int],
    goal: list[bool],
    level: float,
    weight: float,
    reach: float,
    tolerance: float,
    min_size: float,
    evaluate: Callable[[np.ndarray], None],
    paths: int = 64,
) -> str:
    """One round at one energy level (J): search the non-excluded cells whose lowest energy is at
    most `level` from the start cells. 'separated' if no goal cell is reached (no escape path
    stays below the level); otherwise split the cells that could change that on the search-tree
    paths to up to `paths` goal cells — those that may touch an obstacle (to be excluded or
    cleared) and those the level cuts (their upper part lies above it) — and return 'refined', or
    'stuck' if a path has none left to split (the level is not provable at this resolution)."""
    parent: dict[int, int] = {}
    seen = set(s for s in starts if not cells.excluded[s] and cells.lowest[s] <= level)
    queue = deque(seen)
    reached: list[int] = []
    excluded, lowest, neighbours = cells.excluded, cells.lowest, cells.neighbours
    while queue:
        c = queue.popleft()
        if goal[c]:
            reached.append(c)
            if len(reached) >= paths:
                break
            continue
        for n in neighbours[c]:
            if n not in seen and not excluded[n] and lowest[n] <= level:
                seen.add(n)
                parent[n] = c
                queue.append(n)
    if not reached:
        return "separated"
    chosen: set[int] = set()
    stuck = False
    for end in reached:
        path = [end]
        while path[-1] in parent:
            path.append(parent[path[-1]])
        useful = []
        for c in path:
            cut = lowest[c] + weight * float(cells.pos_hi[c, 2] - cells.pos_lo[c, 2]) > level
            touching = cells.margin[c] < -tolerance  # some of its poses may penetrate beyond tol′
            if (touching or cut) and float(np.max(cells.pos_hi[c] - cells.pos_lo[c])) >= min_size:
                useful.append(c)
        if not useful:
            stuck = True
        chosen.update(useful)
    if stuck and not chosen:
        return "stuck"
    new: list[np.ndarray] = []
    for c in sorted(chosen):
        h = 0.5 * float(np.linalg.norm(cells.pos_hi[c] - cells.pos_lo[c]))
        turn = 2.0 * reach * float(_sine(cells, c)) if reach else 0.0
        new.append(cells.split(c, turn > h))
    evaluate(np.concatenate(new))
    return "stuck" if stuck else "refined"
