"""Closed cells of a rigid object's configuration space, for a certified lower bound.

A rigid object's configuration is its centre of mass p ∈ R³ and its orientation, a unit quaternion
q ∈ S³ (x, y, z, w). A **cell** is a closed position box [lo, hi] ⊂ R³ times a closed **rotation
cell**: a box on the surface of the 4-cube [−1, 1]⁴, one coordinate fixed at ±1 (one of the cube's
eight 3-faces) and the other three in intervals. Radial projection x ↦ x / |x| maps the cube's
surface one-to-one onto S³, so the rotation cells of the eight faces, each cut into boxes, cover
S³; q and −q are not glued (each rotation lies in two cells, and every path of rotations lifts to
a path on S³ from either lift of its start), so there are no seams where neighbours could be
missed.

Neighbours: two closed cells meet when their position boxes meet and their rotation boxes meet, and
two rotation boxes meet exactly when they intersect as boxes of R⁴ (the fixed coordinate an
interval of length 0): a point of the cube's surface in both closed boxes is what "meet" means. A
continuous path leaves one closed cell only into a cell that meets it, so a chain of meeting cells
is all a bottleneck search needs (corner contact included: more neighbours can only lower the
bound).

How far a point moves within a cell (`motion`): between the cell's centre pose (p_c, q_c) and any
of its poses (p, q), a point at b in the object's frame moves by at most
|p − p_c| + |R(q) b − R(q_c) b| ≤ h + 2 |b| sin(θ/2), with h the position box's half-diagonal and
θ = 2 arccos(q_c · q) the angle of the rotation between them. Over a rotation box (a box on one
face, with centre m and q_c = m / |m|) the largest θ is reached at a corner: f(x) = q_c · x / |x|
has convex superlevel sets {x : q_c · x ≥ t |x|} (second-order cones) for t ≥ 0, so f is
quasi-concave where it is positive and its minimum over a box — a polytope — lies at a vertex. It
is positive on every box of a dyadic subdivision of a face: there m_a = x_a = ±1 on the face's
axis, and on every other axis m_j x_j ≥ 0 (a dyadic interval other than [−1, 1] does not straddle
0; on [−1, 1] m_j = 0), so q_c · x ≥ 1 / |m| > 0.
"""

from __future__ import annotations

import math

import numpy as np

#: The 16 corners of a 4-box as 0/1 choices of (lo, hi) per axis.
_CORNERS = np.array([[(k >> i) & 1 for i in range(4)] for k in range(16)], dtype=bool)


def face_boxes() -> tuple[np.ndarray, np.ndarray]:
    """The eight 3-faces of the 4-cube as rotation boxes: (8, 4) lower and upper corners."""
    lo = -np.ones((8, 4))
    hi = np.ones((8, 4))
    for f in range(8):
        axis, sign = divmod(f, 2)
        lo[f, axis] = hi[f, axis] = 1.0 if sign == 0 else -1.0
    return lo, hi


def rotation_centres(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The unit quaternions (N, 4) at the centres of rotation boxes (N, 4) (radially projected)."""
    m = 0.5 * (lo + hi)
    norm = np.linalg.norm(m, axis=-1, keepdims=True)
    # the whole of S³ as one cell ([−1, 1]⁴, used when orientation does not matter): identity
    m = np.where(norm > 0, m, np.array([0.0, 0.0, 0.0, 1.0]))
    centres: np.ndarray = m / np.linalg.norm(m, axis=-1, keepdims=True)
    return centres


def rotation_sine(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """sin(θ / 2) (N,) for the largest angle θ of a rotation between a rotation box's centre and any
    rotation in it: the largest over the box's corners (see the module's docstring), computed as
    |v − (c·v) c| for unit v (stable where the angle is small) and rounded up by 1e-12."""
    c = rotation_centres(lo, hi)
    if np.any(np.all(lo == -1.0, axis=-1) & np.all(hi == 1.0, axis=-1)):
        whole = np.all(lo == -1.0, axis=-1) & np.all(hi == 1.0, axis=-1)
        sine_all = np.ones(len(lo))
        if not np.all(whole):
            sine_all[~whole] = rotation_sine(lo[~whole], hi[~whole])
        return sine_all
    corners = np.where(_CORNERS[None, :, :], hi[:, None, :], lo[:, None, :])
    v = corners / np.linalg.norm(corners, axis=-1, keepdims=True)
    dots = np.einsum("nk,nck->nc", c, v)
    perpendicular = v - dots[..., None] * c[:, None, :]
    sine: np.ndarray = np.minimum(np.max(np.linalg.norm(perpendicular, axis=-1), axis=1) + 1e-12, 1.0)
    return sine


def on_cube(q: np.ndarray) -> np.ndarray:
    """A unit quaternion's point on the 4-cube's surface (radial projection: q / max |q_i|)."""
    q = np.asarray(q, dtype=float)
    cube: np.ndarray = q / np.max(np.abs(q))
    return cube


def boxes_meet(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray) -> np.ndarray:
    """Do closed boxes meet (share a point)? Broadcast over leading axes; boxes on the last axis."""
    met: np.ndarray = np.all((lo_a <= hi_b) & (lo_b <= hi_a), axis=-1)
    return met


class Cells:
    """A growing set of cells (position box × rotation box), each alive until split.

    Arrays grow by `add` (capacity doubling; rows beyond `len` are unused); a split cell stays,
    marked dead. `lowest` is each cell's lowest energy (J), `excluded` whether it is proven to hold
    no free configuration, `neighbours[i]` the alive cells that meet cell i; `margin`, `axis` and
    `arm` guide refinement only (`search.Exclusion`).
    """

    def __init__(self) -> None:
        self._n = 0
        self.pos_lo = np.empty((64, 3))
        self.pos_hi = np.empty((64, 3))
        self.rot_lo = np.empty((64, 4))
        self.rot_hi = np.empty((64, 4))
        self.alive: list[bool] = []
        self.excluded: list[bool] = []
        self.lowest: list[float] = []
        self.margin: list[float] = []
        self.axis: list[int] = []
        self.arm: list[float] = []
        self.neighbours: list[set[int]] = []

    def __len__(self) -> int:
        return self._n

    def add(
        self, pos_lo: np.ndarray, pos_hi: np.ndarray, rot_lo: np.ndarray, rot_hi: np.ndarray
    ) -> np.ndarray:
        """Append cells (arrays (n, 3) and (n, 4)); their indices. Not yet excluded nor linked."""
        n, start = len(pos_lo), self._n
        if start + n > len(self.pos_lo):
            size = max(2 * len(self.pos_lo), start + n)
            for name in ("pos_lo", "pos_hi", "rot_lo", "rot_hi"):
                old = getattr(self, name)
                grown = np.empty((size, old.shape[1]))
                grown[:start] = old[:start]
                setattr(self, name, grown)
        self.pos_lo[start : start + n] = pos_lo
        self.pos_hi[start : start + n] = pos_hi
        self.rot_lo[start : start + n] = rot_lo
        self.rot_hi[start : start + n] = rot_hi
        self._n += n
        self.alive += [True] * n
        self.excluded += [False] * n
        self.lowest += [0.0] * n
        self.margin += [math.inf] * n
        self.axis += [-1] * n
        self.arm += [0.0] * n
        self.neighbours += [set() for _ in range(n)]
        return np.arange(start, start + n)

    def meet(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """(len(a), len(b)) booleans: does cell a[i] meet cell b[j]?"""
        pos = boxes_meet(
            self.pos_lo[a][:, None], self.pos_hi[a][:, None], self.pos_lo[b][None], self.pos_hi[b][None]
        )
        rot = boxes_meet(
            self.rot_lo[a][:, None], self.rot_hi[a][:, None], self.rot_lo[b][None], self.rot_hi[b][None]
        )
        met: np.ndarray = pos & rot
        return met

    def link_all(self, cells: np.ndarray) -> None:
        """Link every pair of the given cells that meet (for the first cells: all pairs)."""
        met = self.meet(cells, cells)
        for i, row in zip(cells, met):
            self.neighbours[int(i)].update(int(j) for j in cells[row] if j != i)

    def half_diagonals(self, cells: np.ndarray) -> np.ndarray:
        """Half the diagonal (m) of each cell's position box."""
        h: np.ndarray = 0.5 * np.linalg.norm(self.pos_hi[cells] - self.pos_lo[cells], axis=-1)
        return h

    def motion(self, cells: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(len(cells), len(radii)): the most a point at distance radii[k] (m) from the centre of
        mass moves between a cell's centre pose and any of its poses: h + 2 r sin(θ / 2)."""
        sine = rotation_sine(self.rot_lo[cells], self.rot_hi[cells])
        bound: np.ndarray = self.half_diagonals(cells)[:, None] + 2.0 * radii[None, :] * sine[:, None]
        return bound

    def centres(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The centre poses: positions (n, 3) m and unit quaternions (n, 4)."""
        p = 0.5 * (self.pos_lo[cells] + self.pos_hi[cells])
        return p, rotation_centres(self.rot_lo[cells], self.rot_hi[cells])

    def containing(self, position: np.ndarray, quaternion: np.ndarray) -> list[int]:
        """The alive cells whose closed box holds the configuration (either lift of its rotation)."""
        alive = np.flatnonzero(np.asarray(self.alive))
        pos = np.all((self.pos_lo[alive] <= position) & (position <= self.pos_hi[alive]), axis=1)
        hits = np.zeros(len(alive), dtype=bool)
        for x in (on_cube(quaternion), -on_cube(quaternion)):
            hits |= np.all((self.rot_lo[alive] - 1e-12 <= x) & (x <= self.rot_hi[alive] + 1e-12), axis=1)
        return [int(i) for i in alive[pos & hits]]

    def split(self, cell: int, rotation: bool, axis: int | None = None) -> np.ndarray:
        """Split an alive cell in two across its position box's longest side (or `axis`), or
        (`rotation`) its rotation box's longest free side; the children are linked to each other
        and to the cell's neighbours that they meet, the cell dies. Returns the children."""
        pos_lo, pos_hi = self.pos_lo[cell].copy(), self.pos_hi[cell].copy()
        rot_lo, rot_hi = self.rot_lo[cell].copy(), self.rot_hi[cell].copy()
        lo, hi = (rot_lo, rot_hi) if rotation else (pos_lo, pos_hi)
        axis = int(np.argmax(hi - lo)) if axis is None or rotation else axis
        mid = 0.5 * (lo[axis] + hi[axis])
        first_hi, second_lo = hi.copy(), lo.copy()
        first_hi[axis] = second_lo[axis] = mid
        if rotation:
            children = self.add(np.stack([pos_lo, pos_lo]), np.stack([pos_hi, pos_hi]),
                                np.stack([rot_lo, second_lo]), np.stack([first_hi, rot_hi]))  # fmt: skip
        else:
            children = self.add(np.stack([pos_lo, second_lo]), np.stack([first_hi, pos_hi]),
                                np.stack([rot_lo, rot_lo]), np.stack([rot_hi, rot_hi]))  # fmt: skip
        old = np.array(sorted(self.neighbours[cell]), dtype=int)
        self.alive[cell] = False
        for n in old:
            self.neighbours[int(n)].discard(cell)
        self.neighbours[cell] = set()
        a, b = int(children[0]), int(children[1])
        self.neighbours[a].add(b)
        self.neighbours[b].add(a)
        if len(old):
            met = self.meet(children, old)
            for child, row in zip(children, met):
                for n in old[row]:
                    self.neighbours[int(child)].add(int(n))
                    self.neighbours[int(n)].add(int(child))
        return children
