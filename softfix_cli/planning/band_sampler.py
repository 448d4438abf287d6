"""Informed sampling for a band: states of the sublevel set {x : E(x) < E(x_s) + u}.

A band's sublevel set is not a height slab: its springs make it a thin, curved set of shapes
(for a band of N points in a box a tenth as wide as the band is long, uniform samples have all N
segments near their rest length about once in 10¹² draws). softfix's BIT* draws from it a
mixture of three kinds of state, each kept only if its exact energy is below the ceiling, every
point is inside the bounds and (inextensible bands) no segment is longer than ℓ₀:

(a) **uniform** (`uniform`): uniform in the bounds restricted to the mean-height half-space
    g Σ mᵢ zᵢ < E(x_s) + u — elastic energy is never negative, so that half-space holds the
    whole sublevel set, and drawing in it (the heights by rejection, the rest uniformly) and then
    rejecting by the exact energy is uniform on the sublevel set inside the bounds. A fixed share
    of every batch's draws (`UNIFORM_SHARE`) is of this kind;
(b) **moved shapes** (`shapes`): the start's shape moved rigidly (turned about the vertical or a
    random axis, its centroid moved by a random step or anywhere in the bounds), scaled about its
    centroid (a band slips over a cap or a lip by stretching: a scaled copy) and perturbed by
    Gaussian noise — where the escapes are: the start's shape, lifted, slid, stretched;
(c) **near the best path** (`near`, BIT*'s focus): the best path's high-energy states perturbed —
    every point by a Gaussian step, one point alone, or the whole shape scaled, turned and shifted
    a little.

While no escape is known (and when the bound stalls), BIT* also grows its searched region as RRT
grows a tree (`toward`): reached states step towards targets and are pushed out of what they hit,
so that the band slides along the obstacles; an open band's targets are half routes from end to
end through random via points (`routes`: a strand pulled round an edge).

**Why it is still asymptotically complete.** Part (a) alone has a density on the sublevel set
bounded below by a positive constant (a share of every batch, uniform on the set); the other
parts only add density. So every open region of the set that a better path must cross receives
samples at a positive rate, almost surely infinitely many, and BIT*'s random geometric graph
(k ∝ log n nearest neighbours, `bitstar`) connects them as for uniform samples — with a constant
that the mixture's share sets, which is why (b) and (c) are what finds escapes in practice.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .band_problem import BandProblem, band_push_out
from .sampler import MAX_DRAWS_PER_SAMPLE, PEAK_TEMPERATURE, STEP_REACH

#: Share of each batch's draws that are uniform in the mean-height half-space (part (a)).
UNIFORM_SHARE = 0.25
#: Moved shapes are scaled by a factor log-uniform in [1 / SHAPE_SCALE, SHAPE_SCALE].
SHAPE_SCALE = 3.0
#: Shares of moved shapes turned only about the vertical (the rest about a random axis, by an
#: angle log-uniform from 1 mrad to π), and moved near the start (the rest: anywhere).
LEVEL_SHARE = 0.5
NEAR_START_SHARE = 0.5
#: The smallest Gaussian step (m) of noise and of near-path moves.
SMALLEST_STEP = 1e-4


def rotations(rng: np.random.Generator, n: int, level: np.ndarray) -> np.ndarray:
    """n rotation matrices (n, 3, 3): about z by a uniform angle where `level`, else about a
    uniformly random axis by an angle log-uniform from 1 mrad to π (rad)."""
    axes = rng.normal(size=(n, 3))
    axes[level] = [0.0, 0.0, 1.0]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.where(level, rng.uniform(0.0, 2 * math.pi, n),
                      np.exp(rng.uniform(math.log(1e-3), math.log(math.pi), n)))  # fmt: skip
    return rodrigues(axes, angles)


def rodrigues(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) about unit `axes` (n, 3) by `angles` (n,) rad."""
    k = np.zeros((len(axes), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
    k = k - k.transpose(0, 2, 1)
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    out: np.ndarray = np.eye(3)[None] + s * k + (1.0 - c) * (k @ k)
    return out


class BandSampler:
    """Draws states of a band's informed set (`kinds.Sampler`; see the module docstring)."""

    def __init__(self, problem: BandProblem, rng: np.random.Generator) -> None:
        self.problem = problem
        self.rng = rng
        self.model = problem.model
        self.n = self.model.point_count
        self.shape = self.model.points(problem.start).copy()  # (N, 3) m
        self.centre = self.shape.mean(axis=0)
        self.reach = max(problem.world.object_radius(), 1e-3)
        self.draws = 0

    # ---- the informed set ----------------------------------------------------------------------
    def informed(self, configs: np.ndarray, bound: float) -> np.ndarray:
        """The configs (B, 3N) inside the bounds, below the ceiling E(x_s) + `bound` (J) and not
        overstretched."""
        if not len(configs):
            return configs
        p = self.problem
        keep = p.inside(configs) & (self.model.total(configs) - p.start_energy < bound)
        if self.model.inextensible:
            keep &= ~self.model.overstretched(configs)
        kept: np.ndarray = configs[keep]
        return kept

    def height_cap(self, bound: float) -> float:
        """The largest Σ zᵢ (m) of a state with E < E(x_s) + `bound` (J): (E(x_s) + u) / (g m)
        with m the mass of a point (+inf for a massless band or an infinite bound)."""
        weight = self.model.gravity * self.model.point_mass
        if weight <= 0.0 or not math.isfinite(bound):
            return math.inf
        return (self.problem.start_energy + bound) / weight

    # ---- the three parts -----------------------------------------------------------------------
    def uniform(self, m: int, bound: float) -> np.ndarray:
        """Part (a): of m draws uniform in the bounds, those in the mean-height half-space (by
        rejection on the heights) and then in the informed set."""
        p, n = self.problem, self.n
        self.draws += m
        points = self.rng.uniform(p.lower, p.upper, (m, n, 3))
        points = points[np.sum(points[:, :, 2], axis=1) < self.height_cap(bound)]
        return self.informed(points.reshape(len(points), 3 * n), bound)

    def shapes(self, m: int, bound: float) -> np.ndarray:
        """Part (b): m moved, turned, scaled and perturbed copies of the start's shape, those in
        the informed set."""
        p, rng, n = self.problem, self.rng, self.n
        self.draws += m
        turn = rotations(rng, m, rng.random(m) < LEVEL_SHARE)
        scale = np.exp(rng.uniform(-math.log(SHAPE_SCALE), math.log(SHAPE_SCALE), m))
        local = np.einsum("mij,nj->mni", turn, self.shape - self.centre) * scale[:, None, None]
        anywhere = rng.uniform(p.lower, p.upper, (m, 3))
        step = np.exp(rng.uniform(math.log(5e-4), math.log(self.reach), m))[:, None]
        nearby = self.centre + rng.normal(size=(m, 3)) * step / math.sqrt(3)
        nearby[:, 2] = rng.uniform(p.lower[2], p.upper[2], m)  # (lifted or lowered anywhere)
        centre = np.where((rng.random(m) < NEAR_START_SHARE)[:, None], nearby, anywhere)
        noise = np.exp(rng.uniform(math.log(SMALLEST_STEP), math.log(STEP_REACH * self.reach), m))
        points = centre[:, None, :] + local + rng.normal(size=(m, n, 3)) * noise[:, None, None] / math.sqrt(3)
        return self.informed(points.reshape(m, 3 * n), bound)

    def sample(self, n: int, bound: float) -> np.ndarray:
        """Up to n states (n', 3N) of the informed set below `bound` (J): `UNIFORM_SHARE` of the
        draws uniform (part (a)), the rest moved shapes (part (b)), repeated up to
        `MAX_DRAWS_PER_SAMPLE` times while fewer are kept; fewer (maybe none) if the set is
        (nearly) empty."""
        out, wanted = [], n
        for _ in range(MAX_DRAWS_PER_SAMPLE):
            m = max(2 * wanted, 64)
            uniform = max(1, int(UNIFORM_SHARE * m))
            kept = np.concatenate([self.uniform(uniform, bound), self.shapes(m - uniform, bound)])
            out.append(kept[:wanted])
            wanted -= len(out[-1])
            if wanted <= 0:
                break
        return np.concatenate(out) if out else np.empty((0, 3 * self.n))

    def near(self, states: np.ndarray, n: int, bound: float, reach: float) -> np.ndarray:
        """Part (c): up to n informed states near the high-energy ones of `states` (K, 3N), the
        best path's: each a state drawn with weight exp(−(u − rise) / (0.1 u)), moved by a step
        log-uniform from 0.1 mm to half the band's `reach` (m) — every point by a Gaussian step,
        one point alone, or (a third each) the whole shape scaled by exp(±step / reach), turned by
        ±step / reach rad about a random axis and shifted by the step."""
        rng, k = self.rng, self.n
        rise = self.model.total(states) - self.problem.start_energy
        weights = np.exp(-(bound - rise) / max(PEAK_TEMPERATURE * bound, 1e-12))
        m = 2 * n
        self.draws += m
        base = self.model.points(states[rng.choice(len(states), size=m, p=weights / weights.sum())]).copy()
        reach = max(reach, 1e-3)
        step = np.exp(rng.uniform(math.log(SMALLEST_STEP), math.log(STEP_REACH * reach), m))
        kind = rng.integers(0, 3, m)
        every, one, whole = kind == 0, kind == 1, kind == 2
        base[every] += rng.normal(size=(int(every.sum()), k, 3)) * step[every, None, None] / math.sqrt(3)
        point = rng.integers(0, k, m)
        rows = np.flatnonzero(one)
        base[rows, point[rows]] += rng.normal(size=(len(rows), 3)) * step[rows, None] / math.sqrt(3)
        rows = np.flatnonzero(whole)
        if len(rows):
            centre = base[rows].mean(axis=1, keepdims=True)
            axes = rng.normal(size=(len(rows), 3))
            axes /= np.linalg.norm(axes, axis=1, keepdims=True)
            turn = rodrigues(axes, rng.normal(size=len(rows)) * step[rows] / reach)
            scale = np.exp(rng.normal(size=len(rows)) * step[rows] / reach)[:, None, None]
            shift = rng.normal(size=(len(rows), 1, 3)) * step[rows, None, None] / math.sqrt(3)
            base[rows] = centre + shift + scale * np.einsum("mij,mnj->mni", turn, base[rows] - centre)
        return self.informed(base.reshape(m, 3 * k), bound)[:n]

    def toward(self, reached: np.ndarray, n: int, bound: float, step: float) -> np.ndarray:
        """Up to n informed states that grow the searched region as RRT grows its tree: for each
        of n targets, the state from the nearest of `reached` towards it whose points move at
        most `step` / √N m (`step` in R³ᴺ's metric: the share of the bounds' diagonal a rigid
        object's position steps by), pushed out of the obstacles (`band_push_out`, at most that
        far again) so that the band slides along what it touches instead of stopping at it. The
        targets are informed states (`sample`); for an open band half are `routes` instead."""
        targets = self.sample(n, bound)
        if not len(targets) or not len(reached):
            return targets
        if not self.model.closed:
            half = len(targets) // 2
            targets[:half] = self.routes(half)
        _, nearest = cKDTree(reached).query(targets, 1)
        origins = reached[np.asarray(nearest).reshape(-1)]
        reach = step / math.sqrt(self.n)
        gap = self.model.largest_move(origins, targets)
        share = np.where(gap > 0, np.minimum(1.0, reach / np.where(gap > 0, gap, 1.0)), 1.0)[:, None]
        moved = origins + share * (targets - origins)
        world = self.problem.world
        pushed = np.array([band_push_out(world, x, reach)[0] for x in moved])
        return self.informed(pushed, bound)

    def routes(self, m: int) -> np.ndarray:
        """m open-band shapes (m, 3N) along routes from the first fixed end through one or two via
        points uniform in the bounds to the second, the free points spread evenly along each route
        by length: where a band hooked over something can be pulled — one strand round an edge."""
        p, rng, n = self.problem, self.rng, self.n
        ends = self.model.ends
        out = np.empty((m, 3 * n))
        along = np.arange(1, n + 1) / (n + 1)
        for i in range(m):
            route = np.concatenate(
                [ends[:1], rng.uniform(p.lower, p.upper, (int(rng.integers(1, 3)), 3)), ends[1:]]
            )
            length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(route, axis=0), axis=1))])
            at = length[-1] * along
            out[i] = np.stack([np.interp(at, length, route[:, k]) for k in range(3)], axis=1).reshape(-1)
        return out
