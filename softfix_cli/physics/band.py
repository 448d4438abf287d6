"""An elastic band as pure math: its configurations, its energy E(x) and that energy's gradient.

A band is N free control points p_0 … p_{N-1} joined in a polyline. A configuration is the flat
array x = [p_0x, p_0y, p_0z, p_1x, …] of 3N coordinates in m (batches: shape (B, 3N)). A closed
band's segments are p_0 → p_1 → … → p_{N-1} → p_0 (N segments); an open band's run from its
first fixed end e_0 through the points to its second e_1 (N + 1 segments). Each segment of
length L is a spring that pulls only when stretched, and the points carry the mass, so

    E(x) = g Σᵢ mᵢ zᵢ + Σⱼ ½ k max(0, Lⱼ − ℓ₀ⱼ)²    (J)

with mᵢ = M / N. An inextensible band (a chain of interlocking links, a rope) has no elastic
term; a segment longer than ℓ₀ is invalid instead (`overstretched`). The fixed ends carry no
energy of their own (they never move). E is convex in x: gravity is linear, and
max(0, |d| − ℓ)² is a convex non-decreasing function of the convex |d|. Collision (segments as
capsules of the band's radius against the obstacles) is `band_world`'s business.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..scene.specs import BandSpec

#: A segment is overstretched (an inextensible band's states are invalid) beyond ℓ₀ by this share.
STRETCH_SLACK = 1e-9


@dataclass(frozen=True)
class BandModel:
    """A band's structure and energy constants.

    `point_count` N free points; `closed` or open with `ends` (2, 3) m fixed; `stiffness` k in
    N/m; `rest_length` ℓ₀ (S,) m per segment; `radius` m; `point_mass` kg per free point;
    `gravity` g in m/s² along −z; `inextensible`: segments may not exceed ℓ₀.
    """

    point_count: int
    closed: bool
    ends: np.ndarray
    stiffness: float
    rest_length: np.ndarray
    radius: float
    point_mass: float
    gravity: float
    inextensible: bool = False

    @staticmethod
    def of(spec: BandSpec, gravity: float) -> BandModel:
        """The model of a scene's band (`BandSpec`) under gravity g (m/s²)."""
        segments = spec.segment_count
        rest = np.broadcast_to(np.asarray(spec.rest_length, dtype=float), (segments,)).copy()
        return BandModel(
            point_count=spec.point_count,
            closed=spec.closed,
            ends=np.asarray(spec.ends, dtype=float).reshape(-1, 3),
            stiffness=float(spec.stiffness),
            rest_length=rest,
            radius=float(spec.radius),
            point_mass=float(spec.mass) / spec.point_count,
            gravity=float(gravity),
            inextensible=bool(spec.inextensible),
        )

    # ---- structure -------------------------------------------------------------------------
    @property
    def dimension(self) -> int:
        """3N, the coordinates of a configuration."""
        return 3 * self.point_count

    @property
    def segment_count(self) -> int:
        """S: N segments for a closed band, N + 1 for an open one."""
        return self.point_count if self.closed else self.point_count + 1

    @property
    def total_mass(self) -> float:
        """M, kg."""
        return self.point_mass * self.point_count

    @property
    def weight(self) -> float:
        """M g in N."""
        return self.total_mass * self.gravity

    @property
    def is_rigid(self) -> bool:
        """Never: a band's energy is not affine along an edge (its springs)."""
        return False

    def points(self, configs: np.ndarray) -> np.ndarray:
        """The free control points (B, N, 3) m of configurations (B, 3N) (or (N, 3) of one)."""
        configs = np.asarray(configs, dtype=float)
        return configs.reshape(*configs.shape[:-1], self.point_count, 3)

    def vertices(self, configs: np.ndarray) -> np.ndarray:
        """The polyline's vertices (B, S + 1, 3) m, each segment j from vertex j to j + 1: a
        closed band's first point repeated at the end, an open band's ends first and last."""
        p = self.points(np.atleast_2d(configs))
        if self.closed:
            return np.concatenate([p, p[:, :1]], axis=1)
        ends = np.broadcast_to(self.ends, (p.shape[0], 2, 3))
        return np.concatenate([ends[:, :1], p, ends[:, 1:]], axis=1)

    def segments(self, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each segment's start and end (B, S, 3) m."""
        v = self.vertices(configs)
        return v[:, :-1], v[:, 1:]

    def segment_lengths(self, configs: np.ndarray) -> np.ndarray:
        """L_j (B, S) m."""
        a, b = self.segments(configs)
        lengths: np.ndarray = np.linalg.norm(b - a, axis=-1)
        return lengths

    def overstretched(self, configs: np.ndarray) -> np.ndarray:
        """(B,) True where an inextensible band has a segment longer than ℓ₀ (always False for an
        elastic band)."""
        configs = np.atleast_2d(configs)
        if not self.inextensible:
            return np.zeros(configs.shape[0], dtype=bool)
        limit = self.rest_length * (1 + STRETCH_SLACK)
        over: np.ndarray = np.any(self.segment_lengths(configs) > limit, axis=1)
        return over

    # ---- energy ----------------------------------------------------------------------------
    def gravitational(self, configs: np.ndarray) -> np.ndarray:
        """g Σ mᵢ zᵢ (B,) J."""
        z = np.atleast_2d(configs)[:, 2::3]
        energy: np.ndarray = self.gravity * self.point_mass * np.sum(z, axis=1)
        return energy

    def elastic(self, configs: np.ndarray) -> np.ndarray:
        """Σ ½ k max(0, L − ℓ₀)² (B,) J (0 for an inextensible band)."""
        configs = np.atleast_2d(configs)
        if self.inextensible or self.stiffness == 0.0:
            return np.zeros(configs.shape[0])
        stretch = np.maximum(self.segment_lengths(configs) - self.rest_length, 0.0)
        energy: np.ndarray = 0.5 * self.stiffness * np.sum(stretch * stretch, axis=1)
        return energy

    def total(self, configs: np.ndarray) -> np.ndarray:
        """Gravitational plus elastic energy (B,) J."""
        energy: np.ndarray = self.gravitational(configs) + self.elastic(configs)
        return energy

    def total_one(self, config: np.ndarray) -> float:
        """E(x) of one configuration, J."""
        return float(self.total(np.asarray(config, dtype=float)[None])[0])

    def parts(self, configs: np.ndarray) -> dict[str, np.ndarray]:
        """The three energies of the frames table, each (B,) J."""
        grav, elastic = self.gravitational(configs), self.elastic(configs)
        return {"energy_gravitational": grav, "energy_elastic": elastic, "energy_total": grav + elastic}

    def gradient(self, configs: np.ndarray) -> np.ndarray:
        """∇E (B, 3N) in J/m: g mᵢ along z at every point, and each stretched segment's
        k (L − ℓ₀) pulling its two ends together along it (a fixed end takes no gradient)."""
        configs = np.atleast_2d(np.asarray(configs, dtype=float))
        grad = np.zeros((configs.shape[0], self.point_count, 3))
        grad[:, :, 2] = self.gravity * self.point_mass
        if not self.inextensible and self.stiffness > 0.0:
            a, b = self.segments(configs)
            d = b - a
            length = np.linalg.norm(d, axis=-1)
            stretch = np.maximum(length - self.rest_length, 0.0)
            pull = np.where(length > 0, self.stiffness * stretch / np.where(length > 0, length, 1.0), 0.0)
            force = pull[..., None] * d  # ∂E/∂b of segment a → b (and −that for a)
            n, offset = self.point_count, 0 if self.closed else 1
            # segment j runs from vertex j to j + 1; vertex v is free point v − offset (mod N if closed)
            starts = np.arange(self.segment_count) - offset
            ends = starts + 1
            if self.closed:
                starts, ends = starts % n, ends % n
            for j in range(self.segment_count):
                if 0 <= ends[j] < n:
                    grad[:, ends[j]] += force[:, j]
                if 0 <= starts[j] < n:
                    grad[:, starts[j]] -= force[:, j]
        out: np.ndarray = grad.reshape(configs.shape[0], self.dimension)
        return out

    # ---- motion ----------------------------------------------------------------------------
    def largest_move(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """How far (m) the point that moves most moves between configurations a and b (…, 3N):
        along the straight edge a → b every point of every segment moves at most this far (a
        segment's points are convex combinations of its vertices)."""
        delta = self.points(np.asarray(b, dtype=float) - np.asarray(a, dtype=float))
        moves: np.ndarray = np.max(np.linalg.norm(delta, axis=-1), axis=-1)
        return moves


def capsule_cover(start: np.ndarray, end: np.ndarray, pieces: np.ndarray) -> tuple[int, np.ndarray]:
    """Which capsule length to cover the segment start → end with, and where: the index k of the
    longest of `pieces` (axis lengths in m, ascending) not longer than the segment (the shortest
    if all are), and the centres (K, 3) m of K = ceil(L / pieces[k]) such capsules laid along
    the segment, the first flush with the start, the last with the end, the rest evenly between.

    The union of capsules of radius r whose axes are sub-segments covering a segment is exactly
    the segment's own capsule of radius r, so checking these pieces checks the segment exactly —
    except a segment shorter than the shortest piece, checked as that piece centred on it: it
    overhangs each end by at most half the shortest piece (conservative: it can only find more
    collision; `band_world` keeps that under the collision tolerance)."""
    k, centres = cover_centres(*(np.asarray(v, dtype=float).tolist() for v in (start, end, pieces)))
    return k, np.array(centres, dtype=float).reshape(-1, 3)


def cover_centres(
    start: Sequence[float], end: Sequence[float], pieces: Sequence[float]
) -> tuple[int, list[list[float]]]:
    """`capsule_cover` in plain floats (the collision checks' hot path: a few segments at a time,
    where numpy's per-call cost would dominate): the piece index k and the centres [x, y, z] m."""
    ax, ay, az = start
    dx, dy, dz = end[0] - ax, end[1] - ay, end[2] - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    k = max(bisect.bisect_right(pieces, length * (1 + 1e-12)) - 1, 0)
    piece = pieces[k]
    count = max(math.ceil(length / piece - 1e-9), 1)
    if count == 1:
        return k, [[ax + 0.5 * dx, ay + 0.5 * dy, az + 0.5 * dz]]
    step, first = (length - piece) / ((count - 1) * length), 0.5 * piece / length
    return k, [[ax + t * dx, ay + t * dy, az + t * dz] for t in (first + i * step for i in range(count))]
