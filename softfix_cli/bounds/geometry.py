"""The exact geometry of a scene as softfix's collision check sees it, for proofs (issue 34).

What the checker collides. `World.in_collision` / `World.penetrations` ask PyBullet's
`getClosestPoints(object, obstacle, 0)` and read each contact's distance through
`World._distance`: PyBullet's signed distance between one convex piece of the object and one
piece of an obstacle (a compound's children are collided pair by pair, a concave triangle mesh
triangle by triangle), plus the collision margins `World.margins` of both links; "in collision"
when some pair is below −tolerance. What each piece is, as PyBullet collides it once `World` has
loaded it (`exact_edges=True`), and as modelled here:

- sphere, capsule (`GEOM_SPHERE`, `GEOM_CAPSULE`): exactly themselves (their margin is their
  radius, so no margin rounds anything); a capsule's axis is its local z.
- box (`GEOM_BOX`): the exact box — `World._sharpen` sets the margin of every link not made only
  of convex meshes to 0, which leaves PyBullet's box its sharp edges and corners.
- convex mesh (`GEOM_MESH` with a file, not concave): one convex hull per object of the file
  (PyBullet hulls each OBJ object; an STL is one hull). The vertices are PyBullet's own
  (`getMeshData`), which are not the file's: PyBullet's hull computer snaps them to a grid of
  about 1/10,000 of the piece's extent (up to 0.15 mm on a 1 m piece, measured). PyBullet pads
  a hull with a margin m (1 mm) and reports distances m too small; `World` adds the link's
  margin back for links made only of convex meshes, so there the piece is the bare hull. A mesh
  that shares its link with other shapes keeps its 1 mm on its hulls although `World._sharpen`
  zeroes the link's margin (they sit in a compound inside the link's compound, one level deeper
  than the reset reaches; measured): the checker sees those hulls 1 mm larger, and so does the
  model (`ConvexPiece.dilation`, found by probing each hull, `_hull_dilation`).
- URDF cylinder (reported as `GEOM_MESH` named `unknown_file`): PyBullet does not load an
  implicit cylinder unless asked (`URDF_USE_IMPLICIT_CYLINDER`, which softfix does not pass); it
  makes the convex hull of 32 points on each end circle, which is what is modelled (a 32-gon
  prism, bare: the link's margin reset reaches it).
- concave mesh (`concave="yes"`, fixed obstacles only): PyBullet's triangles, one piece each
  (two-sided, no inside); read from the file PyBullet names, triangulated as PyBullet's OBJ
  reader does (fans), vertices rounded to float32 as PyBullet stores them (without that the
  model is 3.5e-9 m off; with it 1e-18 m), then scaled. Its distance is the unsigned distance to
  the triangle. One `TriangleSoup` holds a mesh's triangles and returns the least distance over
  them: correct for the rule "some ball and some triangle overlap by more than tol′ + δ".
- plane (`GEOM_PLANE`): the half-space below it, exact.

Anything else (heightfields, implicit cylinders, a margin the checker does not take back on a
box) is refused with a `GeometryModelError` naming the body, link and shape — never guessed.

Frames: `getCollisionShapeData` gives each shape's frame relative to its link's inertial
(centre-of-mass) frame, and `getMeshData` vertices in that frame (both measured); a link's
inertial frame is where `getBasePositionAndOrientation` / `getLinkState(…)[0:2]` put it. The
object's configuration ξ gives its base inertial frame (`World.set_configuration` calls
`resetBasePositionAndOrientation`), so `Balls` are in that frame. `getMeshData` lists every
hull of a link in shape order but indexes only the link compound's children, so each mesh is
loaded alone in a second client to split its hulls (`_Scratch`), and the split is checked
against the link's own list vertex for vertex.

Every `sd_upper` returns an upper bound on min(sd, cap) (m), where sd is the exact signed distance
to the piece as modelled (negative inside a solid) and `cap` a value the caller needs no more
than: exact up to floating-point rounding (≤ 1e-12 m on scenes of metres), and `cap` where the
piece is at least `cap` away. How far PyBullet's own distances stray from this model is
`model_error` — measured, and not always small: see there.
"""

from __future__ import annotations

import itertools
import math
import tempfile
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import ConfigError
from ..physics.bullet import captured, pb
from .search import Balls

if TYPE_CHECKING:
    from ..physics.world import World

#: Balls are shrunk by this much (m) so that rounding in a piece's plane equations (about 1e-16
#: of its size) cannot put a tangent ball outside it.
BALL_SHRINK = 1e-12
#: Vertices PyBullet reports for a hull and those of the same mesh loaded alone must agree to
#: this share of the piece's size (they are the same numbers moved by one rigid transform).
VERTEX_MATCH = 1e-9


class GeometryModelError(ConfigError):
    """A shape softfix's exact geometry does not model (or whose PyBullet data does not add up)."""


# ---- exact distances ------------------------------------------------------------------------


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.einsum("...i,...i->...", u, v)
    return out


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) from each point (N, 3) to the segment from a to b (each (N, 3) or (3,)); a
    segment of length 0 is its point."""
    ab = b - a
    length2 = _dot(ab, ab)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(length2 > 0, _dot(points - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0)
    t = np.clip(t, 0.0, 1.0)
    out: np.ndarray = np.linalg.norm(points - (a + t[..., None] * ab), axis=-1)
    return out


#: A triangle whose Gram determinant |ab × ac|² is below this share of |ab|² |ac|² (an angle
#: under about 1e-3 rad) counts as degenerate: its edges alone stand for it, an upper bound on
#: the distance to it (its interior is at most a thousandth of its size from them).
SLIVER = 1e-6
#: Feet closer than this (in barycentric coordinates) to a triangle's boundary are measured to
#: its edges instead, so that rounding (below 1e-10 for triangles that are not slivers) never
#: counts a foot inside that lies outside, which would underestimate the distance.
FOOT_MARGIN = 1e-9


def point_triangle_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Exact distance (m) from each point (N, 3) to the triangle (a[i], b[i], c[i]) (each (N, 3)),
    never below it by more than rounding (about 1e-16 of the coordinates).

    The nearest point of a triangle is the foot of the perpendicular onto its plane when that
    foot lies in it, else a point of one of its edges; so the distance is the least of the three
    edge distances and, where the foot lies inside (barycentric coordinates from the Gram
    matrix, `FOOT_MARGIN` inside the boundary), the plane distance. A degenerate or sliver
    triangle (`SLIVER`) is its edges."""
    ab, ac, bc = b - a, c - a, c - b
    pa, pb = points - a, points - b
    aa, cc, bb = _dot(ab, ab), _dot(ac, ac), _dot(ab, ac)
    pab, pac = _dot(pa, ab), _dot(pa, ac)

    def to_segment(start: np.ndarray, edge: np.ndarray, along: np.ndarray, length2: np.ndarray) -> np.ndarray:
        t = np.clip(np.where(length2 > 0, along / np.where(length2 > 0, length2, 1.0), 0.0), 0.0, 1.0)
        rest = start - t[:, None] * edge
        out: np.ndarray = _dot(rest, rest)
        return out

    edges = np.minimum(
        np.minimum(to_segment(pa, ab, pab, aa), to_segment(pa, ac, pac, cc)),
        to_segment(pb, bc, _dot(pb, bc), _dot(bc, bc)),
    )
    det = aa * cc - bb * bb
    flat = det > SLIVER * aa * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(flat, det, 1.0)
        u = (cc * pab - bb * pac) / safe
        v = (aa * pac - bb * pab) / safe
        inside = flat & (u >= FOOT_MARGIN) & (v >= FOOT_MARGIN) & (u + v <= 1 - FOOT_MARGIN)
        n = np.cross(ab, ac)
        face = _dot(pa, n) ** 2 / np.where(inside, _dot(n, n), 1.0)
    out: np.ndarray = np.sqrt(np.where(inside, np.minimum(face, edges), edges))
    return out


def foot_inside(points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Whether the foot of the perpendicular from each point onto the plane of triangle (a, b, c)
    lies in the triangle, `FOOT_MARGIN` inside its boundary (False for a sliver, `SLIVER`)."""
    ab, ac = b - a, c - a
    pa = points - a
    aa, cc, bb = _dot(ab, ab), _dot(ac, ac), _dot(ab, ac)
    pab, pac = _dot(pa, ab), _dot(pa, ac)
    det = aa * cc - bb * bb
    flat = det > SLIVER * aa * cc
    safe = np.where(flat, det, 1.0)
    u, v = (cc * pab - bb * pac) / safe, (aa * pac - bb * pab) / safe
    out: np.ndarray = flat & (u >= FOOT_MARGIN) & (v >= FOOT_MARGIN) & (u + v <= 1 - FOOT_MARGIN)
    return out


def segment_segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Exact distance (m) between segments p0–p1 and q0–q1 (each (N, 3)): the least over the
    clamped closest parameters of each and the four endpoint-to-segment distances (which covers
    parallel and degenerate segments)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, b = _dot(d1, d1), _dot(d2, d2), _dot(d1, d2)
    c, f = _dot(d1, r), _dot(d2, r)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.clip(np.where(denom > 1e-12 * a * e, (b * f - c * e) / denom, 0.0), 0.0, 1.0)
        t = np.clip(np.where(e > 0, (b * s + f) / np.where(e > 0, e, 1.0), 0.0), 0.0, 1.0)
        s = np.clip(np.where(a > 0, (b * t - c) / np.where(a > 0, a, 1.0), 0.0), 0.0, 1.0)
    inner = np.linalg.norm(p0 + s[:, None] * d1 - q0 - t[:, None] * d2, axis=1)
    ends = np.minimum(
        np.minimum(segment_distance(p0, q0, q1), segment_distance(p1, q0, q1)),
        np.minimum(segment_distance(q0, p0, p1), segment_distance(q1, p0, p1)),
    )
    out: np.ndarray = np.minimum(inner, ends)
    return out


def segment_triangle_distance(
    p0: np.ndarray, p1: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> np.ndarray:
    """Exact distance (m) between segment p0–p1 and triangle (a, b, c) (each (N, 3)): 0 where the
    segment crosses the triangle, else the least of its ends' distances to the triangle and its
    distances to the triangle's edges."""
    ends = np.minimum(point_triangle_distance(p0, a, b, c), point_triangle_distance(p1, a, b, c))
    edges = np.minimum(
        np.minimum(segment_segment_distance(p0, p1, a, b), segment_segment_distance(p0, p1, b, c)),
        segment_segment_distance(p0, p1, c, a),
    )
    n = np.cross(b - a, c - a)
    h0, h1 = _dot(p0 - a, n), _dot(p1 - a, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(h0 != h1, h0 / (h0 - h1), 0.0)
    hit = p0 + t[:, None] * (p1 - p0)
    crosses = (h0 * h1 <= 0) & (h0 != h1) & foot_inside(hit, a, b, c)
    out: np.ndarray = np.where(crosses, 0.0, np.minimum(ends, edges))
    return out


def box_distance(points: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Distance (m) from each point (N, 3) to the axis-aligned box [lower, upper] (0 inside)."""
    gap = np.maximum(np.maximum(lower - points, points - upper), 0.0)
    out: np.ndarray = np.linalg.norm(gap, axis=1)
    return out


def _rotation(quaternion: Sequence[float]) -> np.ndarray:
    """The rotation matrix (3, 3) of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in quaternion)
    s = x * x + y * y + z * z + w * w
    x, y, z, w = (v / math.sqrt(s) for v in (x, y, z, w))
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class Frame:
    """A rigid transform: x ↦ rotation @ x + position (m)."""

    position: np.ndarray
    rotation: np.ndarray

    @staticmethod
    def of(position: Sequence[float], quaternion: Sequence[float]) -> Frame:
        return Frame(np.asarray(position, dtype=float), _rotation(quaternion))

    def __mul__(self, other: Frame) -> Frame:
        return Frame(self.rotation @ other.position + self.position, self.rotation @ other.rotation)

    def apply(self, points: np.ndarray) -> np.ndarray:
        out: np.ndarray = np.asarray(points, dtype=float) @ self.rotation.T + self.position
        return out


# ---- pieces ---------------------------------------------------------------------------------


class ObstaclePiece(ABC):
    """One piece a collision pair is made of, in world coordinates (an object's pieces, in its
    configuration frame, are of the same kinds).

    `name` says which body, link and shape it is (for messages); `kind` is "sphere", "box",
    "capsule", "convex", "plane" or "triangles"; `lower`/`upper` bound it (m; ±inf for a plane);
    `solid` is False for shapes without an inside (triangles, a flat hull)."""

    name: str
    kind: str
    solid: bool = True
    #: The exact distance is a convex function of the point (a convex set's signed distance, one
    #: triangle's unsigned distance); not for a soup of triangles (`search.ObstaclePiece`).
    convex_distance: bool = True
    lower: np.ndarray
    upper: np.ndarray
    #: The PyBullet body and link (base −1) it belongs to, and its shape's index in the link.
    body: int = -1
    link: int = -1
    shape: int = -1

    @abstractmethod
    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        """`sd_upper` for points whose distance to the bounding box is below `cap`."""

    def sd_upper(self, points: np.ndarray, cap: float = math.inf) -> np.ndarray:
        """(N, 3) points (m) → (N,) an upper bound (m) on min(sd, cap), with sd the exact signed
        distance from each point to this piece (negative inside a solid; for triangles the
        unsigned distance). Exact up to rounding where sd < cap; `cap` (m, > 0, may be inf) lets
        a piece skip points it cannot be that near to."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.full(len(points), float(cap))
        near = box_distance(points, self.lower, self.upper) < cap
        if near.any():
            out[near] = np.minimum(self._sd(points[near], cap), cap)
        return out

    def balls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Up to `count` balls inside the piece: centres (K, 3) and radii (K,) in m (none for a
        piece without an inside)."""
        return np.zeros((0, 3)), np.zeros(0)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"


class SpherePiece(ObstaclePiece):
    """A ball of `radius` m about `centre`."""

    kind = "sphere"

    def __init__(self, name: str, centre: np.ndarray, radius: float) -> None:
        self.name, self.centre, self.radius = name, np.asarray(centre, dtype=float), float(radius)
        self.lower, self.upper = self.centre - self.radius, self.centre + self.radius

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        out: np.ndarray = np.linalg.norm(points - self.centre, axis=1) - self.radius
        return out

    def balls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        return self.centre[None].copy(), np.array([self.radius - BALL_SHRINK])


class CapsulePiece(ObstaclePiece):
    """The points within `radius` m of the segment from `a` to `b`."""

    kind = "capsule"

    def __init__(self, name: str, a: np.ndarray, b: np.ndarray, radius: float) -> None:
        self.name, self.radius = name, float(radius)
        self.a, self.b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        self.lower = np.minimum(self.a, self.b) - self.radius
        self.upper = np.maximum(self.a, self.b) + self.radius

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        out: np.ndarray = segment_distance(points, self.a, self.b) - self.radius
        return out

    def balls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` balls of the capsule's radius centred evenly along its axis, both ends
        included (one: the middle)."""
        t = np.array([0.5]) if count <= 1 else np.linspace(0.0, 1.0, count)
        centres = self.a + t[:, None] * (self.b - self.a)
        return centres, np.full(len(t), self.radius - BALL_SHRINK)


class BoxPiece(ObstaclePiece):
    """A box of `half` extents (m) along the columns of `rotation` about `centre`; with `rounding`
    ρ > 0 (m), Bullet's box with collision margin ρ: the box of half extents `half` − ρ grown by a
    ball of radius ρ — the same faces, edges and corners rounded with radius ρ (its signed distance
    is the inner box's minus ρ; measured: 10.414 mm against 10.414 mm by this formula off a
    corner of a child link's box, which keeps PyBullet's 1 mm margin)."""

    kind = "box"

    def __init__(self, name: str, centre: np.ndarray, rotation: np.ndarray, half: np.ndarray,
                 rounding: float = 0.0) -> None:  # fmt: skip
        self.name = name
        self.centre, self.rotation = np.asarray(centre, dtype=float), np.asarray(rotation, dtype=float)
        self.half = np.asarray(half, dtype=float)
        self.rounding = float(min(rounding, float(self.half.min())))
        reach = np.abs(self.rotation) @ self.half
        self.lower, self.upper = self.centre - reach, self.centre + reach

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        q = np.abs((points - self.centre) @ self.rotation) - (self.half - self.rounding)
        out: np.ndarray = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
        out -= self.rounding
        return out

    def corners(self) -> np.ndarray:
        """The 8 corners (8, 3) in m."""
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
        out: np.ndarray = self.centre + (signs * self.half) @ self.rotation.T
        return out

    def balls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        order = np.argsort(-self.half)
        planes = np.concatenate([self.rotation.T, -self.rotation.T])
        offsets = -(planes @ self.centre) - np.concatenate([self.half, self.half])
        return polytope_balls(planes, offsets, self.corners(), count, axes=self.rotation[:, order].T)


class PlanePiece(ObstaclePiece):
    """The half-space below the plane through `point` with unit `normal` (pointing out)."""

    kind = "plane"

    def __init__(self, name: str, point: np.ndarray, normal: np.ndarray) -> None:
        self.name = name
        self.point = np.asarray(point, dtype=float)
        self.normal = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        self.lower, self.upper = np.full(3, -np.inf), np.full(3, np.inf)

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        return _dot(points - self.point, self.normal)


def _hull(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Of points (N, 3): the convex hull's facet planes (unit outward normals (F, 3), offsets (F,):
    n · x + d ≤ 0 inside) and its boundary triangles (F, 3, 3), one per plane; None when the
    points span no volume."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):
        return None
    size = float(np.ptp(points, axis=0).max())
    if hull.volume <= 1e-12 * size**3:
        return None
    return hull.equations[:, :3].copy(), hull.equations[:, 3].copy(), points[hull.simplices]


def _flat_triangles(points: np.ndarray) -> np.ndarray:
    """Triangles (T, 3, 3) covering the hull of points that span no volume — a polygon, a segment
    or a point — made of the points themselves (a segment or a point as a degenerate triangle)."""
    from scipy.spatial import ConvexHull, QhullError

    unique = np.unique(points, axis=0)
    spread = unique - unique.mean(axis=0)
    _, sizes, axes = np.linalg.svd(spread, full_matrices=False)
    if len(unique) == 1 or sizes[0] == 0:
        return unique[[0, 0, 0]][None]
    if len(sizes) < 2 or sizes[1] <= 1e-12 * sizes[0]:  # collinear: its two extreme points
        along = spread @ axes[0]
        a, b = unique[along.argmin()], unique[along.argmax()]
        return np.array([[a, b, b]])
    if len(unique) == 3:
        return unique[None]
    try:  # (joggled, so that qhull accepts a flat set; the triangles keep the exact points)
        return np.asarray(unique[ConvexHull(unique, qhull_options="QJ").simplices])
    except (QhullError, ValueError):  # (a fan over the polygon's corners in the plane, in order)
        plane = spread @ axes[:2].T
        corners = unique[ConvexHull(plane).vertices]
        return np.array([[corners[0], corners[i], corners[i + 1]] for i in range(1, len(corners) - 1)])


class ConvexPiece(ObstaclePiece):
    """The convex hull of `vertices` (V, 3) m — PyBullet's hull of a mesh object or a URDF
    cylinder. Inside, sd is the largest face-plane value (exact inside a convex polytope);
    outside, the exact distance: the least point–triangle distance over the boundary triangles
    that face the point (never the face-plane maximum, which underestimates it near edges and
    corners). A hull that spans no volume is a flat piece: unsigned distance, no inside.
    `dilation` (m, default 0): the piece is the hull grown by that much (Minkowski sum with a
    ball), as PyBullet collides a hull whose margin the checker does not take back; its signed
    distance is the hull's less the dilation, exactly."""

    kind = "convex"
    dilation = 0.0

    def __init__(self, name: str, vertices: np.ndarray) -> None:
        self.name = name
        self.vertices = np.asarray(vertices, dtype=float).reshape(-1, 3)
        self.lower, self.upper = self.vertices.min(axis=0), self.vertices.max(axis=0)
        hull = _hull(self.vertices)
        if hull is None:
            self.solid = False
            self.triangles = _flat_triangles(self.vertices)
            self.normals, self.offsets = np.zeros((0, 3)), np.zeros(0)
        else:
            self.normals, self.offsets, self.triangles = hull
        self._triangles = Triangles(self.triangles)

    def dilate(self, amount: float) -> None:
        """Make the piece the hull grown by `amount` m (see the class docstring)."""
        self.dilation = float(amount)
        self.lower, self.upper = self.vertices.min(axis=0) - amount, self.vertices.max(axis=0) + amount

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        if self.dilation:
            bare: np.ndarray = self._bare(points, cap + self.dilation) - self.dilation
            return bare
        return self._bare(points, cap)

    def _bare(self, points: np.ndarray, cap: float) -> np.ndarray:
        """`_sd` of the hull itself."""
        if not self.solid:
            least = np.full(len(points), float(cap))
            i, t = np.nonzero(np.ones((len(points), len(self.triangles)), dtype=bool))
            self._triangles.lower_least(points, i, t, least)
            return least
        heights = points @ self.normals.T + self.offsets  # (N, F): > 0 on the outer side of facet f
        top = heights.argmax(axis=1)
        out: np.ndarray = heights[np.arange(len(points)), top]  # exact inside; a lower bound outside
        outside = np.flatnonzero((out > 0) & (out < cap))
        if len(outside):
            # A point whose foot on its highest facet lies in that facet is exactly that high above
            # the polytope (the foot is its nearest point: the offset is along the facet's normal).
            t = self.triangles[top[outside]]
            hard = outside[~foot_inside(points[outside], t[:, 0], t[:, 1], t[:, 2])]
            if len(hard):  # elsewhere the nearest point lies on a facet facing the point: all of them
                bound = np.full(len(hard), float(cap))
                i, t = np.nonzero(heights[hard] > 0)
                self._triangles.lower_least(points[hard], i, t, bound)
                out[hard] = bound
        return out

    def balls(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        if not self.solid:
            return super().balls(count)
        centres, radii = polytope_balls(self.normals, self.offsets, self.vertices, count)
        return centres, radii + self.dilation


class Triangles:
    """Triangles (T, 3, 3) with what pruning needs: unit normals (zero for a degenerate one) and
    bounding boxes."""

    def __init__(self, triangles: np.ndarray) -> None:
        self.corners = np.asarray(triangles, dtype=float).reshape(-1, 3, 3)
        n = np.cross(self.corners[:, 1] - self.corners[:, 0], self.corners[:, 2] - self.corners[:, 0])
        length = np.linalg.norm(n, axis=1)
        self.normals = np.where(length[:, None] > 0, n / np.where(length > 0, length, 1.0)[:, None], 0.0)
        self.lower, self.upper = self.corners.min(axis=1), self.corners.max(axis=1)

    def __len__(self) -> int:
        return len(self.corners)

    def lower_bounds(self, points: np.ndarray, t: np.ndarray) -> np.ndarray:
        """A lower bound (m) on the distance from each point (M, 3) to triangle t[k]: the larger of
        its plane distance and its bounding box distance."""
        plane = np.abs(_dot(points - self.corners[t, 0], self.normals[t]))
        gap = np.maximum(np.maximum(self.lower[t] - points, points - self.upper[t]), 0.0)
        out: np.ndarray = np.maximum(plane, np.linalg.norm(gap, axis=1))
        return out

    def distances(self, points: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Exact distance (m) from each point (M, 3) to triangle t[k]."""
        c = self.corners[t]
        return point_triangle_distance(points, c[:, 0], c[:, 1], c[:, 2])

    def lower_least(self, points: np.ndarray, i: np.ndarray, t: np.ndarray, bound: np.ndarray) -> None:
        """Lower `bound` (N,) in place to the least exact distance from points[i[k]] to triangle
        t[k] over the pairs k (i sorted ascending), where that is below it: each point's pairs with
        the least lower bound first, then only the pairs whose lower bound is below what they gave."""
        if not len(i):
            return
        low = self.lower_bounds(points[i], t)
        keep = low < bound[i]
        i, t, low = i[keep], t[keep], low[keep]
        if not len(i):
            return
        starts = np.flatnonzero(np.concatenate([[True], i[1:] != i[:-1]]))
        least = np.repeat(np.minimum.reduceat(low, starts), np.diff(np.append(starts, len(i))))
        first = low == least  # (ties all go first)
        np.minimum.at(bound, i[first], self.distances(points[i[first]], t[first]))
        rest = ~first & (low < bound[i])
        np.minimum.at(bound, i[rest], self.distances(points[i[rest]], t[rest]))


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The 10 low bits of each integer, two zero bits put between each (for a Morton code)."""
    v = v & 0x3FF
    v = (v | (v << 16)) & 0x030000FF
    v = (v | (v << 8)) & 0x0300F00F
    v = (v | (v << 4)) & 0x030C30C3
    out: np.ndarray = (v | (v << 2)) & 0x09249249
    return out


class TriangleGroups:
    """Triangles (T, 3, 3) in groups of `size` neighbours (in the order of a Morton curve through
    their centroids), each group with its bounding box and one point on it, for exact least
    distances: a group whose box is farther than a known upper bound (the distance to some
    group's point) cannot hold the nearest triangle and is skipped."""

    def __init__(self, triangles: np.ndarray, size: int = 16) -> None:
        self.triangles = np.asarray(triangles, dtype=float).reshape(-1, 3, 3)
        self._triangles = Triangles(self.triangles)
        centroids = self.triangles.mean(axis=1)
        lo, span = centroids.min(axis=0), np.ptp(centroids, axis=0)
        cells = np.clip((centroids - lo) / np.maximum(span.max(), 1e-300) * 1023, 0, 1023).astype(np.int64)
        code = _spread_bits(cells[:, 0]) | (_spread_bits(cells[:, 1]) << 1) | (_spread_bits(cells[:, 2]) << 2)
        order = np.argsort(code, kind="stable")
        groups = -(-len(order) // size)
        members = np.full(groups * size, -1)
        members[: len(order)] = order
        self.members: np.ndarray = members.reshape(groups, size)
        corners = self.triangles[np.maximum(self.members, 0)]  # (G, size, 3, 3); padding repeats triangle 0
        corners = np.where((self.members >= 0)[:, :, None, None], corners, corners[:, :1])
        self.lower = corners.min(axis=(1, 2))
        self.upper = corners.max(axis=(1, 2))
        self.points = self.triangles[self.members[:, 0], 0]  # (G, 3): a corner of each group's first

    def least_distance(self, points: np.ndarray, cap: float = math.inf) -> np.ndarray:
        """Per point (N, 3), min(its least distance to the triangles, cap) (m), exactly."""
        out = np.empty(len(points))
        groups = len(self.members)
        block = max(1, 500_000 // groups)
        for start in range(0, len(points), block):
            p = points[start : start + block]
            bound = np.minimum(np.linalg.norm(p[:, None] - self.points[None], axis=2).min(axis=1), cap)
            gap = np.maximum(np.maximum(self.lower[None] - p[:, None], p[:, None] - self.upper[None]), 0.0)
            i, g = np.nonzero(np.linalg.norm(gap, axis=2) < bound[:, None])
            t = self.members[g].ravel()
            i = np.repeat(i, self.members.shape[1])[t >= 0]
            self._triangles.lower_least(p, i, t[t >= 0], bound)
            out[start : start + block] = bound
        return out


class TriangleSoup(ObstaclePiece):
    """Triangles (T, 3, 3) of a concave mesh, each a piece of its own: `sd_upper` is the least
    unsigned distance over them (so "some ball overlaps some triangle by more than x" reads
    r − sd_upper > x), found through `TriangleGroups`."""

    kind = "triangles"
    solid = False
    convex_distance = False

    def __init__(self, name: str, triangles: np.ndarray) -> None:
        self.name = name
        self.groups = TriangleGroups(triangles)
        self.triangles = self.groups.triangles
        flat = self.triangles.reshape(-1, 3)
        self.lower, self.upper = flat.min(axis=0), flat.max(axis=0)

    def _sd(self, points: np.ndarray, cap: float) -> np.ndarray:
        return self.groups.least_distance(points, cap)


# ---- balls inside convex polytopes ---------------------------------------------------------


def _chebyshev_centre(normals: np.ndarray, offsets: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """The centre of the largest ball inside {x : normals x + offsets ≤ 0} (a linear program)."""
    from scipy.optimize import linprog

    a = np.hstack([normals, np.ones((len(normals), 1))])
    result = linprog(
        c=[0.0, 0.0, 0.0, -1.0],
        A_ub=a,
        b_ub=-offsets,
        bounds=[(None, None)] * 3 + [(0, None)],
        method="highs",
    )
    return np.asarray(result.x[:3], dtype=float) if result.success else fallback


def _best_on_lines(
    normals: np.ndarray,
    offsets: np.ndarray,
    starts: np.ndarray,
    direction: np.ndarray,
    span: tuple[float, float],
) -> np.ndarray:
    """Per line start + t · direction (t in `span`), the point where the inscribed radius (least
    facet-plane distance, a concave function of t) is largest: ternary search, all lines at once."""
    slope = normals @ direction  # (F,)
    base = -(starts @ normals.T + offsets)  # (L, F): radius at t = 0, per facet

    def radius(t: np.ndarray) -> np.ndarray:
        out: np.ndarray = (base - t[:, None] * slope).min(axis=1)
        return out

    lo, hi = np.full(len(starts), span[0]), np.full(len(starts), span[1])
    for _ in range(80):
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        better = radius(m1) < radius(m2)
        lo, hi = np.where(better, m1, lo), np.where(better, hi, m2)
    out: np.ndarray = starts + ((lo + hi) / 2)[:, None] * direction
    return out


def polytope_balls(
    normals: np.ndarray,
    offsets: np.ndarray,
    vertices: np.ndarray,
    count: int,
    axes: np.ndarray | None = None,
    samples: int = 400,
) -> tuple[np.ndarray, np.ndarray]:
    """Up to `count` balls inside the convex polytope {x : normals x + offsets ≤ 0} with
    `vertices` (V, 3): centres (K, 3) and radii (K,) in m, each radius the centre's least
    face-plane distance (the exact inscribed radius there) less `BALL_SHRINK`.

    Candidate centres: the Chebyshev centre (the largest inscribed ball); along lines parallel
    to the polytope's thinnest axis through a grid over the other two, the centre of the largest
    ball on each line (for a box, its medial plane: balls of half its smallest extent); for feet
    on each facet (its centre, and points towards its corners), the largest ball touching the
    facet there; and points from the Chebyshev centre towards each vertex (ever smaller balls
    in the corners). From these, balls are picked one by one, each among those that bring the
    surface point farthest from the balls so far nearly as close as any can, the one that most
    lowers the sum of squared gaps from surface sample points to the nearest ball. `axes` (3, 3):
    rows longest to thinnest (None: principal axes of the vertices)."""
    size = float(np.ptp(vertices, axis=0).max())
    centre = _chebyshev_centre(normals, offsets, vertices.mean(axis=0))
    if axes is None:
        _, _, axes = np.linalg.svd(vertices - vertices.mean(axis=0), full_matrices=False)
    along = (vertices - centre) @ axes.T  # (V, 3) in the axes' frame
    lo, hi = along.min(axis=0), along.max(axis=0)
    ext = np.maximum(hi - lo, 1e-12 * size)
    per = max(1.0, math.sqrt(4.0 * count * ext[0] / ext[1]))
    n1, n2 = max(1, round(per)), max(1, round(4.0 * count / per))
    s1 = lo[0] + (np.arange(n1) + 0.5) * ext[0] / n1
    s2 = lo[1] + (np.arange(n2) + 0.5) * ext[1] / n2
    grid = np.array([(a, b) for a in s1 for b in s2])
    starts = centre + grid[:, :1] * axes[0] + grid[:, 1:] * axes[1]
    medial = _best_on_lines(normals, offsets, starts, axes[2], (float(lo[2]), float(hi[2])))
    corners = (centre + np.array([0.5, 0.8, 0.95])[:, None, None] * (vertices - centre)[None]).reshape(-1, 3)
    candidates = np.concatenate([centre[None], medial, _touching(normals, offsets, vertices), corners])
    radii = -(candidates @ normals.T + offsets).max(axis=1)
    keep = radii > 1e-6 * size
    candidates, radii = candidates[keep], radii[keep]
    if not len(candidates):
        return np.zeros((0, 3)), np.zeros(0)
    surface = _surface_samples(normals, offsets, vertices, samples)
    squared = (
        (candidates**2).sum(axis=1)[:, None] + (surface**2).sum(axis=1)[None] - 2 * candidates @ surface.T
    )
    gaps = np.sqrt(np.maximum(squared, 0.0)) - radii[:, None]  # (C, S): how far each sample is from each ball
    current = np.full(len(surface), np.inf)
    chosen: list[int] = []
    for _ in range(min(count, len(candidates))):
        cost = (np.minimum(current, gaps) ** 2).sum(axis=1) if chosen else (gaps**2).sum(axis=1)
        if chosen:
            worst = int(np.argmax(current))
            reach = gaps[:, worst]
            cost[reach > reach.min() + 0.25 * (current[worst] - reach.min())] = np.inf
        cost[chosen] = np.inf
        best = int(np.argmin(cost))
        if not np.isfinite(cost[best]):
            break
        chosen.append(best)
        current = np.minimum(current, gaps[best])
    return candidates[chosen], radii[chosen] - BALL_SHRINK


def _touching(normals: np.ndarray, offsets: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Centres of the largest balls inside the polytope that touch a facet at a given foot, for
    feet at each facet's centre and towards its corners: the ball of radius r at f − r n (n the
    facet's normal) stays inside plane j while n_j · f + d_j ≤ r (n_j · n − 1)."""
    size = float(np.ptp(vertices, axis=0).max())
    planes = np.unique(np.round(np.hstack([normals, offsets[:, None] / size]), 9), axis=0)
    planes[:, :3] /= np.linalg.norm(planes[:, :3], axis=1)[:, None]
    on = np.abs(vertices @ planes[:, :3].T + planes[:, 3] * size) <= 1e-8 * size  # (V, F)
    out = []
    for k in np.flatnonzero(on.any(axis=0)):
        n, corners = planes[k, :3], vertices[on[:, k]]
        middle = corners.mean(axis=0)
        feet = np.concatenate(
            [middle[None], middle + 0.5 * (corners - middle), middle + 0.85 * (corners - middle)]
        )
        slope = normals @ n - 1.0  # (F,) ≤ 0
        room = feet @ normals.T + offsets  # (P, F) ≤ 0 on the polytope
        with np.errstate(divide="ignore", invalid="ignore"):
            limits = np.where(slope < -1e-9, room / slope, np.inf)
        radius = np.clip(limits.min(axis=1), 0.0, size)
        out.append(feet - radius[:, None] * n)
    return np.concatenate(out) if out else np.zeros((0, 3))


def _surface_samples(
    normals: np.ndarray, offsets: np.ndarray, vertices: np.ndarray, count: int
) -> np.ndarray:
    """Points on the polytope's boundary: its vertices and area-weighted random points on its
    boundary triangles (seeded)."""
    hull = _hull(vertices)
    if hull is None:
        return vertices
    triangles = hull[2]
    area = 0.5 * np.linalg.norm(
        np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1
    )
    rng = np.random.default_rng(0)
    pick = rng.choice(len(triangles), size=count, p=area / area.sum())
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1
    u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
    t = triangles[pick]
    random = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
    return np.concatenate([vertices, random])


# ---- reading PyBullet's geometry ------------------------------------------------------------


#: Hull vertices of meshes loaded alone (`_Scratch.hulls`), by file, size, change time and scale.
_HULLS: dict[tuple[str, int, int, tuple[float, ...]], list[np.ndarray]] = {}


class _Scratch:
    """A second PyBullet client (opened on first use) that loads one mesh at a time at the
    identity, where `getMeshData(…, collisionShapeIndex=i)` gives the hull of the mesh's object i.
    What it reads is kept for the process (`_HULLS`): a mesh is hulled once."""

    def __init__(self) -> None:
        self.client = -1
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        self._count = itertools.count()

    def close(self) -> None:
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def hulls(self, filename: str, scale: Sequence[float]) -> list[np.ndarray]:
        """The vertices (n_i, 3) of each convex hull PyBullet makes of the mesh, scaled, in the
        mesh's frame ([] when PyBullet makes none)."""
        stat = Path(filename).stat()
        key = (filename, stat.st_size, stat.st_mtime_ns, tuple(float(s) for s in scale))
        if key not in _HULLS:
            if self._tmp is None:
                self.client = pb.connect(pb.DIRECT)
                self._tmp = tempfile.TemporaryDirectory(prefix="softfix-bounds-")
            path = Path(self._tmp.name) / f"m{next(self._count)}.urdf"  # (PyBullet caches a URDF by path)
            size = " ".join(f"{s!r}" for s in key[3])
            path.write_text(
                '<?xml version="1.0"?><robot name="m"><link name="m"><inertial><mass value="1"/>'
                '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial><collision>'
                f"<geometry><mesh filename={quoteattr(filename)} scale={quoteattr(size)}/></geometry>"
                "</collision></link></robot>"
            )
            with captured():
                body = pb.loadURDF(str(path), physicsClientId=self.client)
                total = len(pb.getMeshData(body, -1, physicsClientId=self.client)[1])
                blocks: list[np.ndarray] = []
                while sum(len(b) for b in blocks) < total:
                    index = len(blocks)
                    got = pb.getMeshData(body, -1, collisionShapeIndex=index, physicsClientId=self.client)[1]
                    if not got:
                        break
                    blocks.append(np.asarray(got, dtype=float).reshape(-1, 3))
            pb.removeBody(body, physicsClientId=self.client)
            if sum(len(b) for b in blocks) != total:
                raise GeometryModelError(
                    f"{filename}: PyBullet's hulls of the mesh do not add up to its vertices"
                )
            _HULLS[key] = blocks
        return _HULLS[key]


def read_mesh_triangles(filename: str) -> np.ndarray:
    """The triangles (T, 3, 3) of an OBJ or STL file as PyBullet's concave meshes take them:
    every face of every object, a polygon as a fan from its first corner, the vertex coordinates
    rounded to float32 (how PyBullet stores them); in file units."""
    path = Path(filename)
    if path.suffix.lower() == ".obj":
        vertices: list[list[float]] = []
        faces: list[list[int]] = []
        for line in path.read_text(errors="replace").splitlines():
            head, _, rest = line.strip().partition(" ")
            if head == "v":
                vertices.append([float(v) for v in rest.split()[:3]])
            elif head == "f":
                corners = [int(item.split("/")[0]) for item in rest.split()]
                corners = [k - 1 if k > 0 else len(vertices) + k for k in corners]
                faces += [[corners[0], corners[i], corners[i + 1]] for i in range(1, len(corners) - 1)]
        points = np.asarray(vertices, dtype=np.float32).astype(float).reshape(-1, 3)
        out: np.ndarray = points[np.asarray(faces, dtype=int).reshape(-1, 3)]
        return out
    import trimesh

    mesh = trimesh.load(str(path), force="mesh", process=False)
    if not isinstance(mesh, trimesh.Trimesh):
        raise GeometryModelError(f"{filename}: no triangles in the mesh")
    triangles: np.ndarray = np.asarray(mesh.triangles, dtype=np.float32).astype(float)
    return triangles


def _link_frame(client: int, body: int, link: int) -> Frame:
    """Where a link's inertial (centre-of-mass) frame is in the world."""
    if link < 0:
        pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    else:
        state = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
        pos, orn = state[0], state[1]
    return Frame.of(pos, orn)


def _link_names(client: int, body: int) -> dict[int, str]:
    names = {-1: pb.getBodyInfo(body, physicsClientId=client)[0].decode()}
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        names[j] = pb.getJointInfo(body, j, physicsClientId=client)[12].decode()
    return names


#: The PyBullet shape types modelled (a `GEOM_MESH` as hulls or triangles).
MODELLED = (pb.GEOM_SPHERE, pb.GEOM_BOX, pb.GEOM_CAPSULE, pb.GEOM_PLANE, pb.GEOM_MESH)
SHAPE_NAMES = {pb.GEOM_SPHERE: "sphere", pb.GEOM_BOX: "box", pb.GEOM_CAPSULE: "capsule",
               pb.GEOM_CYLINDER: "cylinder", pb.GEOM_MESH: "mesh", pb.GEOM_PLANE: "plane"}  # fmt: skip


def _body_pieces(
    world: World,
    body: int,
    label: str,
    links: Sequence[int],
    scratch: _Scratch,
    probe: Probe,
    concave_ok: bool,
) -> list[ObstaclePiece]:
    """The pieces of the given links of a loaded body, in world coordinates (see the module's
    docstring for what each shape is). `label` names the body in the pieces' names."""
    c = world.client
    names = _link_names(c, body)
    pieces: list[ObstaclePiece] = []
    for link in links:
        shapes = pb.getCollisionShapeData(body, link, physicsClientId=c)
        if not shapes:
            continue
        first = len(pieces)
        where = f"{label} link '{names[link]}' ({link})"
        frame = _link_frame(c, body, link)
        margin = float(pb.getDynamicsInfo(body, link, physicsClientId=c)[11])
        taken_back = world.margins.get(body, {}).get(link, 0.0)
        kinds = {s[2] for s in shapes}
        for k, shape in enumerate(shapes):
            if shape[2] not in MODELLED:
                what = SHAPE_NAMES.get(shape[2], f"type {shape[2]}")
                raise GeometryModelError(
                    f"{where} shape {k} ({what}): PyBullet {what} shapes are not modelled exactly "
                    f"(dimensions {shape[3]}; softfix loads URDF cylinders as hulls, which are)"
                )
        # A margin the check keeps rounds a box's edges (modelled below); on any other shape but
        # spheres and capsules (whose margin is their radius) it is not modelled.
        rounding = margin - taken_back if kinds <= {pb.GEOM_SPHERE, pb.GEOM_CAPSULE, pb.GEOM_BOX} else 0.0
        if abs(margin - taken_back) > 1e-12 and not kinds <= {pb.GEOM_SPHERE, pb.GEOM_CAPSULE, pb.GEOM_BOX}:
            raise GeometryModelError(
                f"{where}: PyBullet's collision margin {margin:g} m differs from the {taken_back:g} m the "
                "collision check adds back (load the World with exact_edges=True)"
            )
        with captured():
            reported = pb.getMeshData(body, link, physicsClientId=c)[1]
        vertices = np.asarray(reported, dtype=float).reshape(-1, 3)  # every hull's, in shape order
        used = 0
        for k, shape in enumerate(shapes):
            before = len(pieces)
            kind, dims, filename = shape[2], shape[3], shape[4].decode(errors="replace")
            local = Frame.of(shape[5], shape[6])
            place = frame * local
            name = f"{where} shape {k} ({SHAPE_NAMES.get(kind, kind)})"
            if kind == pb.GEOM_SPHERE:
                pieces.append(SpherePiece(name, place.position, dims[0]))
            elif kind == pb.GEOM_BOX:
                half_extents = np.asarray(dims[:3]) / 2
                pieces.append(
                    BoxPiece(name, place.position, place.rotation, half_extents, max(rounding, 0.0))
                )
            elif kind == pb.GEOM_CAPSULE:
                half = place.rotation[:, 2] * dims[0] / 2
                pieces.append(CapsulePiece(name, place.position - half, place.position + half, dims[1]))
            elif kind == pb.GEOM_PLANE:
                pieces.append(PlanePiece(name, place.position, place.rotation @ np.asarray(dims[:3])))
            elif kind == pb.GEOM_MESH and filename == "unknown_file":  # a URDF cylinder's hull
                with captured():
                    got = pb.getMeshData(body, link, collisionShapeIndex=k, physicsClientId=c)[1]
                block = np.asarray(got, dtype=float).reshape(-1, 3)
                if not len(block) or not _matches(vertices[used : used + len(block)], block):
                    raise GeometryModelError(f"{name}: cannot read the hull PyBullet made of it")
                used += len(block)
                pieces.append(ConvexPiece(f"{name} hull", frame.apply(block)))
            elif kind == pb.GEOM_MESH:
                hulls = scratch.hulls(filename, dims[:3])
                count = sum(len(h) for h in hulls)
                expected = local.apply(np.concatenate(hulls)) if hulls else np.zeros((0, 3))
                if count and _matches(vertices[used : used + count], expected):
                    start = used
                    for i, h in enumerate(hulls):  # (PyBullet's numbers, split as the mesh alone splits)
                        own = vertices[start : start + len(h)]
                        pieces.append(ConvexPiece(f"{name} hull {i}", frame.apply(own)))
                        start += len(h)
                    used += count
                elif concave_ok:  # no hull in PyBullet's list: a concave triangle mesh
                    triangles = read_mesh_triangles(filename) * np.asarray(dims[:3])
                    pieces.append(TriangleSoup(f"{name} triangles", place.apply(triangles)))
                else:
                    raise GeometryModelError(
                        f"{name}: {filename}: PyBullet's hulls of it are not where expected"
                    )
            for piece in pieces[before:]:
                piece.shape = k
        if used != len(vertices):
            raise GeometryModelError(
                f"{where}: {len(vertices) - used} hull vertices PyBullet reports belong to no shape"
            )
        for piece in pieces[first:]:
            piece.body, piece.link = body, link
        in_link = pieces[first:]
        for k in sorted({p.shape for p in in_link if isinstance(p, ConvexPiece)}):
            made = [p for p in in_link if isinstance(p, ConvexPiece) and p.shape == k]
            dilation = _hull_dilation(probe, made, [p for p in in_link if p.shape != k])
            for hull in made:
                if dilation:
                    hull.dilate(dilation)
    return pieces


#: Margins (m) PyBullet may leave on a hull that the checker does not add back: none, or the
#: 1 mm URDF hulls are made with — which `World._sharpen` does not clear on the hulls of a mesh
#: that shares its link with other shapes (they sit one compound deeper than its reach; measured).
HULL_MARGINS = (0.0, 0.001)
#: How far outside a facet (m) the margin of a hull is probed.
MARGIN_PROBE_GAP = 0.003


def _hull_dilation(probe: Probe, hulls: Sequence[ConvexPiece], others: Sequence[ObstaclePiece]) -> float:
    """How much larger (m) PyBullet's hulls of one shape (made together, with one margin) are, as
    the checker reads distances, than the bare hulls: PyBullet's distance from probes
    `MARGIN_PROBE_GAP` outside the centres of their largest facets (where no piece of another
    shape of the link is within the gap plus 1.5 mm) against the exact one: the largest of
    `HULL_MARGINS` that the largest difference reaches (to 0.2 mm). Where no probe can be placed,
    or PyBullet's errors hide the margin, 0 (the bare hulls): PyBullet's margin on a hull is never
    below the one `World` adds back (hull links keep it on every hull, other links get none added
    back), so those pieces are at worst smaller than the checker's — the safe side for a proof."""
    candidates = []
    for hull in hulls:
        if hull.solid:
            t = hull.triangles
            area = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
            order = np.argsort(-area)[:8]
            candidates.append(t[order].mean(axis=1) + MARGIN_PROBE_GAP * hull.normals[order])
    if not candidates:
        return 0.0
    points = np.concatenate(candidates)
    own = np.min([h._bare(points, math.inf) for h in hulls], axis=0)
    nearest = (
        np.min([p.sd_upper(points, 1.0) for p in others], axis=0) if others else np.full(len(points), 1.0)
    )
    clear = np.flatnonzero((nearest > own + 0.0015) & (own > 0.5 * MARGIN_PROBE_GAP))[:9]
    if not len(clear):
        return 0.0
    seen = probe.distances(hulls[0].body, hulls[0].link, points[clear], 0.05)
    # PyBullet's distances to hulls come out too large, never too small (`model_error`): the
    # largest difference is the best estimate, and an error only lowers it (towards the bare hull).
    estimate = float((own[clear] - seen).max())
    if estimate > max(HULL_MARGINS) + 2e-4:
        raise GeometryModelError(
            f"{hulls[0].name}: PyBullet collides it {estimate * 1e3:.3f} mm larger than its hull, which no "
            "known collision margin explains"
        )
    return max(m for m in HULL_MARGINS if m <= estimate + 2e-4)


def _matches(got: np.ndarray, expected: np.ndarray) -> bool:
    """Whether two vertex lists are the same (to `VERTEX_MATCH` of their size)."""
    if got.shape != expected.shape or not len(got):
        return False
    size = float(np.ptp(expected, axis=0).max()) + float(np.abs(expected).max())
    return bool(np.abs(got - expected).max() <= VERTEX_MATCH * max(size, 1e-300))


def obstacle_pieces(world: World) -> list[ObstaclePiece]:
    """Every piece of every obstacle (all links with collision geometry, every hull of a
    compound, one `TriangleSoup` per concave mesh) in world coordinates, at the obstacles'
    current configuration in `world` (call `world.set_obstacles` first for a recorded frame)."""
    scratch, probe = _Scratch(), Probe(world)
    try:
        out: list[ObstaclePiece] = []
        for name, body in zip(world.obstacle_names, world.obstacles):
            links = range(-1, pb.getNumJoints(body, physicsClientId=world.client))
            label = f"obstacle '{name}'" if name else f"obstacle {body}"
            out += _body_pieces(world, body, label, links, scratch, probe, concave_ok=True)
        return out
    finally:
        scratch.close()
        probe.close()


def _rigid_links(world: World) -> list[int]:
    """The object's links joined to its base by fixed joints only (base −1 included)."""
    c, body = world.client, world.body
    rigid = {-1}
    for j in range(pb.getNumJoints(body, physicsClientId=c)):
        info = pb.getJointInfo(body, j, physicsClientId=c)
        if info[2] == pb.JOINT_FIXED and info[16] in rigid:
            rigid.add(j)
    return sorted(rigid)


def object_pieces(world: World, base_only: bool = False) -> list[ObstaclePiece]:
    """The object's pieces in its configuration frame (see `Balls`). For an object with revolute
    joints, ValueError unless `base_only`: then the pieces of its base and of the links fixed to
    it (a subset of the object, which escapes whenever the object does)."""
    links = _rigid_links(world)
    movable = pb.getNumJoints(world.body, physicsClientId=world.client) + 1 - len(links)
    if movable and not base_only:
        raise ValueError(
            f"the object has {movable} links on revolute joints: object_pieces/object_balls model rigid "
            "objects (base_only=True gives the base's rigid part)"
        )
    saved = world.get_configuration()
    identity = np.concatenate([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], np.zeros(len(saved) - 7)])
    world.set_configuration(identity)
    scratch, probe = _Scratch(), Probe(world)
    try:
        return _body_pieces(world, world.body, "object", links, scratch, probe, concave_ok=False)
    finally:
        scratch.close()
        probe.close()
        world.set_configuration(saved)


def object_balls(world: World, per_piece: int = 12, base_only: bool = False) -> Balls:
    """Balls inside the object's convex pieces, in its configuration frame: a sphere is its own
    ball; a capsule gets `per_piece` balls of its radius along its axis; a box or convex hull up
    to `per_piece` balls (`polytope_balls`). More balls bound tighter and cost more."""
    pieces = object_pieces(world, base_only)
    centres, radii, owner = [], [], []
    for i, piece in enumerate(pieces):
        c, r = piece.balls(per_piece)
        centres.append(c)
        radii.append(r)
        owner.append(np.full(len(r), i))
    return Balls(
        centres=np.concatenate(centres) if centres else np.zeros((0, 3)),
        radii=np.concatenate(radii) if radii else np.zeros(0),
        piece=np.concatenate(owner) if owner else np.zeros(0, dtype=int),
        names=tuple(p.name for p in pieces),
    )


def deepest_overlap(balls: Balls, config: np.ndarray, pieces: Sequence[ObstaclePiece]) -> float:
    """The largest r − sd_upper (m) over the balls placed at configuration ξ and the pieces: a
    lower bound on how deep some pair of pieces penetrates, as the exact model sees it (≤ 0 when
    no ball overlaps anything; −inf without balls or pieces)."""
    from ..physics.configuration import POSITION, QUATERNION

    frame = Frame.of(config[POSITION].tolist(), config[QUATERNION].tolist())
    centres = frame.apply(balls.centres)
    best = -math.inf
    if len(centres):
        cap = float(balls.radii.max())  # (a ball overlaps nothing at distance ≥ its radius)
        for piece in pieces:
            best = max(best, float((balls.radii - piece.sd_upper(centres, cap)).max()))
    return best


#: The least model error stated (m). PyBullet's closed forms (spheres, capsules, boxes, planes,
#: triangles) agree with the model to 1e-12 m, except a sphere whose centre is within about 10 µm
#: of a box's edge or corner: off by up to 1.4e-6 m (15,000 points measured on box_slot).
MODEL_ERROR_FLOOR = 3e-6
#: The largest difference seen when measuring is multiplied by this: the samples are not all points.
MODEL_ERROR_FACTOR = 2.0
#: The probe sphere's radius (m): PyBullet reports its centre's distance less this.
PROBE_RADIUS = 1e-4


class Probe:
    """A tiny sphere (`PROBE_RADIUS`) loaded in a world's PyBullet client, for PyBullet's distance
    from points to a link as the collision check reads distances; remove it with `close`."""

    def __init__(self, world: World) -> None:
        self.world, c = world, world.client
        shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=PROBE_RADIUS, physicsClientId=c)
        self.body = pb.createMultiBody(1.0, shape, basePosition=[0.0, 0.0, 0.0], physicsClientId=c)

    def close(self) -> None:
        pb.removeBody(self.body, physicsClientId=self.world.client)

    def distances(self, body: int, link: int, points: np.ndarray, cap: float) -> np.ndarray:
        """Per point (N, 3), PyBullet's least signed distance (m) from it to link `link` of `body`
        (over the link's pieces: a compound's children, a mesh's triangles), plus the link's margin
        as `World._distance` adds it: min(that, cap)."""
        c, margin = self.world.client, self.world.margins.get(body, {}).get(link, 0.0)
        out = np.empty(len(points))
        for k, point in enumerate(np.asarray(points, dtype=float)):
            pb.resetBasePositionAndOrientation(
                self.body, point.tolist(), [0.0, 0.0, 0.0, 1.0], physicsClientId=c
            )
            contacts = pb.getClosestPoints(self.body, body, cap, -1, link, physicsClientId=c)
            out[k] = min([ct[8] + PROBE_RADIUS + margin for ct in contacts] + [cap])
        return out


def near_points(piece: ObstaclePiece, offsets: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Points (≤ len(offsets), 3) near a piece: points of its boundary (`boundary_points`) moved
    by `offsets` (m; negative: into it) along its outward normal there, tilted at random by up to
    about 17° (so that edges and corners are approached from many sides)."""
    points, normals = boundary_points(piece, len(offsets), rng)
    tilted = normals + 0.3 * rng.normal(size=normals.shape) / math.sqrt(3.0)
    tilted /= np.maximum(np.linalg.norm(tilted, axis=1), 1e-300)[:, None]
    out: np.ndarray = points + offsets[: len(points), None] * tilted
    return out


#: Around contact, how far (m) from it PyBullet's distances are measured: penetrations and
#: separations up to this much.
CONTACT_BAND = 0.005
#: Placements per sample when the object is one sphere (cheap: its distances in closed form).
SPHERE_PLACEMENTS = 32


def _checker_distance(world: World, links: Sequence[int], cap: float) -> float:
    """The least signed distance (m) between the given links of the object and the obstacles as
    the collision check reads distances (`World._distance`: PyBullet's plus the margins World
    takes back), or `cap` if none is nearer."""
    nearest = cap
    for obstacle in world.obstacles:
        for link in links:
            for contact in pb.getClosestPoints(world.body, obstacle, cap, link, physicsClientId=world.client):
                nearest = min(nearest, world._distance(contact, obstacle))
    return nearest


def core(piece: ObstaclePiece) -> tuple[np.ndarray, float]:
    """Points (n, 3) and a radius (m) such that the piece is the convex hull of the points grown
    by the radius: a sphere's centre and radius, a capsule's axis ends and radius, a box's
    corners, a hull's vertices and dilation. (Not for planes and triangle soups.)"""
    if isinstance(piece, SpherePiece):
        return piece.centre[None], piece.radius
    if isinstance(piece, CapsulePiece):
        return np.stack([piece.a, piece.b]), piece.radius
    if isinstance(piece, BoxPiece):
        return piece.corners(), 0.0
    if isinstance(piece, ConvexPiece):
        return piece.vertices, piece.dilation
    raise TypeError(f"{piece.name}: a {piece.kind} has no core")


def pair_distance(a: tuple[np.ndarray, float], b: tuple[np.ndarray, float]) -> float:
    """The exact signed distance (m) between two convex pieces given by their cores (`core`):
    their Minkowski difference is the hull of the cores' differences grown by both radii, and the
    pair's signed distance is minus that body's signed distance at the origin — the distance
    apart, or minus the penetration depth (the least translation that separates them). A flat
    difference (a point or segment against a triangle) has no inside: 0 when touching."""
    differences = (a[0][:, None] - b[0][None]).reshape(-1, 3)
    sd = float(ConvexPiece("difference", differences).sd_upper(np.zeros((1, 3)))[0])
    return sd - a[1] - b[1]


def least_pair_distance(
    obstacles: Sequence[ObstaclePiece], cores: Sequence[tuple[np.ndarray, float]], near: float
) -> float:
    """The least exact signed distance (m) between the object's pieces, given by their cores
    (`core`, placed), and the obstacle pieces, or `near` if none is nearer: a sphere's is the
    piece's signed distance at its centre less its radius, a capsule's from a capsule or a mesh
    triangle the segment distance less the radii (where the segments or the segment and triangle
    do not meet), a plane's in closed form, anything else `pair_distance` (a mesh triangle by
    triangle). Pairs are taken in the order of a lower bound — the distance from the centre of the
    core's bounding ball to the piece less that ball's radius — while it stays below the least found."""
    best = near
    bounds: list[tuple[float, int, int, int]] = []  # (lower bound, obstacle, core, triangle or −1)
    middles = np.array([(c.min(axis=0) + c.max(axis=0)) / 2 for c, _ in cores])
    reaches = np.array([float(np.linalg.norm(c - m, axis=1).max()) + r for (c, r), m in zip(cores, middles)])
    spheres = np.array([len(c) == 1 for c, _ in cores])
    for i, piece in enumerate(obstacles):
        if isinstance(piece, PlanePiece):
            best = min([best] + [float(((c - piece.point) @ piece.normal).min()) - r for c, r in cores])
            continue
        if spheres.any():  # (a sphere: exact at once)
            exact = piece.sd_upper(middles[spheres], near + float(reaches.max())) - reaches[spheres]
            best = min(best, float(exact.min()))
        if isinstance(piece, TriangleSoup):
            t = piece.triangles
            for j in np.flatnonzero(~spheres).tolist():
                points, radius = cores[j]
                m = np.repeat(middles[j][None], len(t), 0)
                low = point_triangle_distance(m, t[:, 0], t[:, 1], t[:, 2]) - reaches[j]
                close = np.flatnonzero(low < best)
                if len(points) == 2 and len(close):  # (a capsule: segment to triangle)
                    tc, ends = t[close], np.repeat(points[None], len(close), 0)
                    d = segment_triangle_distance(ends[:, 0], ends[:, 1], tc[:, 0], tc[:, 1], tc[:, 2])
                    best = min(best, float(d.min()) - radius)
                    close = close[d <= 0]  # (crossing: the depth, below)
                bounds += [(float(low[k]), i, j, int(k)) for k in close]
            continue
        low = piece.sd_upper(middles, near + float(reaches.max())) - reaches
        for j in np.flatnonzero(~spheres & (low < best)).tolist():
            points, radius = cores[j]
            if len(points) == 2 and isinstance(piece, CapsulePiece):
                gap = float(segment_segment_distance(points[:1], points[1:], piece.a[None], piece.b[None])[0])
                if gap > 0:
                    best = min(best, gap - radius - piece.radius)
                    continue
            bounds.append((float(low[j]), i, j, -1))
    for low, i, j, k in sorted(bounds):
        if low >= best:
            break
        piece = obstacles[i]
        theirs = (piece.triangles[k], 0.0) if isinstance(piece, TriangleSoup) else core(piece)
        best = min(best, pair_distance(cores[j], theirs))
    return best


def measure_model_error(
    world: World, samples: int = 128, seed: int = 0, band: float = CONTACT_BAND
) -> dict[str, dict[str, float]]:
    """The largest |PyBullet's distance − the exact one| (m) seen between the object and the
    obstacles (where they are now) at configurations where they penetrate ("penetrating") or are
    apart ("separated") by up to `band` m, per kind of the pair of pieces placed there.

    Each sample takes an object piece and an obstacle piece (a random triangle of a mesh), turns
    the object at random and places it so that the pair's exact signed distance (`pair_distance`,
    from the Minkowski difference of the two pieces) is a random value in [−band, band] (a
    sphere's centre is put off the piece directly, at 4 such values, `SPHERE_PLACEMENTS` when the
    object is that sphere alone); the
    exact distance between object and obstacles is the least over all pairs of pieces near
    enough, and PyBullet's is what the collision check reads (`_checker_distance`). `samples`
    samples, seeded. (Of an articulated object, its base and the links fixed to it.)"""
    rng = np.random.default_rng(seed)
    obstacles = obstacle_pieces(world)
    rigid = object_pieces(world, base_only=True)
    links = _rigid_links(world)
    targets = [p for p in obstacles if not isinstance(p, PlanePiece)]
    worst: dict[str, dict[str, float]] = {"penetrating": {}, "separated": {}}
    saved = world.get_configuration()
    try:
        for _ in range(samples if targets and rigid else 0):
            piece, target = rigid[rng.integers(len(rigid))], targets[rng.integers(len(targets))]
            q = rng.normal(size=4)
            q /= np.linalg.norm(q)
            turned = Frame(np.zeros(3), _rotation(q.tolist()))
            mine = core(piece)
            lone = len(rigid) == 1 and isinstance(piece, SpherePiece)
            goals = rng.uniform(-band, band, SPHERE_PLACEMENTS if lone else 4)
            tiny = rng.random(len(goals)) < 0.5
            goals[tiny] = np.sign(goals[tiny]) * band * 10 ** rng.uniform(-3, 0, tiny.sum())
            if isinstance(piece, SpherePiece):  # (its centre, placed off the target directly)
                centres = near_points(target, goals + piece.radius, rng)
                positions = centres - turned.apply(piece.centre[None])
            else:  # (off the pair's Minkowski difference, at one distance)
                if isinstance(target, TriangleSoup):
                    theirs = (target.triangles[rng.integers(len(target.triangles))], 0.0)
                else:
                    theirs = core(target)
                difference = ConvexPiece(
                    "difference", (turned.apply(mine[0])[:, None] - theirs[0][None]).reshape(-1, 3)
                )
                # (the pair's signed distance is the difference's at −position, less the radii)
                positions = -near_points(difference, goals[:1] + mine[1] + theirs[1], rng)
            if lone:  # (all placements at once)
                cap = mine[1] + 2 * band
                centres = positions + turned.apply(mine[0])
                exacts = np.min([o.sd_upper(centres, cap) for o in obstacles], axis=0) - mine[1]
            else:
                cores = [core(p) for p in rigid]
                exacts = np.array([least_pair_distance(obstacles, [(Frame(at, turned.rotation).apply(c), r)
                                                                   for c, r in cores], 2 * band)
                                   for at in positions])  # fmt: skip
            for position, exact in zip(positions, exacts):
                if abs(exact) > band:
                    continue
                world.set_configuration(np.concatenate([position, q, np.zeros(len(saved) - 7)]))
                seen = _checker_distance(world, links, 4 * band)
                table = worst["penetrating" if exact <= 0 else "separated"]
                kind = f"{piece.kind}–{target.kind}"
                table[kind] = max(table.get(kind, 0.0), abs(seen - exact))
    finally:
        world.set_configuration(saved)
    return worst


def boundary_points(
    piece: ObstaclePiece, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Random points (≤ count, 3) on a piece's boundary and its outward unit normals there (a
    triangle's either way; none for a plane); a quarter of them at corners, a quarter on edges."""
    if isinstance(piece, SpherePiece):
        d = rng.normal(size=(count, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        return piece.centre + piece.radius * d, d
    if isinstance(piece, CapsulePiece):
        axis = piece.b - piece.a
        u = axis / max(float(np.linalg.norm(axis)), 1e-300)
        d = rng.normal(size=(count, 3))
        t = rng.random(count)
        t[: count // 4] = np.round(t[: count // 4])  # (on the end caps)
        side = (t > 0) & (t < 1)
        d[side] -= np.outer(d[side] @ u, u)  # along the cylinder: perpendicular to the axis
        d[~side] *= np.where((d[~side] @ u > 0) == (t[~side] > 0.5), 1.0, -1.0)[:, None]  # caps: outward
        d /= np.maximum(np.linalg.norm(d, axis=1), 1e-300)[:, None]
        return piece.a + t[:, None] * axis + piece.radius * d, d
    if isinstance(piece, BoxPiece):
        hull = _hull(piece.corners())
        if hull is None:
            return np.zeros((0, 3)), np.zeros((0, 3))
        points, which = _on_triangles(hull[2], count, rng)
        return points, hull[0][which]
    if isinstance(piece, (ConvexPiece, TriangleSoup)):
        points, which = _on_triangles(piece.triangles, count, rng)
        if isinstance(piece, ConvexPiece) and piece.solid:
            return points, piece.normals[which]
        t = piece.triangles[which]
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
        return points, n * rng.choice([-1.0, 1.0], size=(len(n), 1))
    return np.zeros((0, 3)), np.zeros((0, 3))


def _on_triangles(
    triangles: np.ndarray, count: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """`count` points on random triangles (uniform in each; a quarter at corners, a quarter on
    edges) and which triangle each is on."""
    which = rng.integers(len(triangles), size=count)
    w = rng.dirichlet([1.0, 1.0, 1.0], size=count)
    w[: count // 4] = np.eye(3)[rng.integers(3, size=count // 4)]  # corners
    edge = np.arange(count // 4, count // 2)
    w[edge, rng.integers(3, size=len(edge))] = 0.0  # edges
    w /= w.sum(axis=1)[:, None]
    out: np.ndarray = np.einsum("ij,ijk->ik", w, triangles[which])
    return out, which


def model_error(world: World, samples: int = 128, seed: int = 0, separated: bool = False) -> float:
    """A stated bound (m) on how far PyBullet's distances between this scene's pieces differ
    from the exact model where pairs penetrate by up to `CONTACT_BAND` (with `separated`, also
    where they are apart by up to that): `MODEL_ERROR_FACTOR` × the largest difference
    `measure_model_error` sees on the scene's own pairs, at least `MODEL_ERROR_FLOOR`. This is
    the term of tol′ that lets "the model penetrates deeper than tol′" imply "the checker sees
    deeper than tol".

    Measured, not proven; what the measurements showed (PyBullet 3.2.7):
    - closed forms (sphere, capsule, box pairs; planes; a sphere against triangles) and the
      penetration depths of overlapping hulls, boxes and triangles (EPA) agree with the model to
      about 1e-12 m; so most scenes get the floor. Not on every machine: on one (2026-12-21,
      another CPU, the same wheel) a box–box penetration depth of box_slot came out 0.64 mm off,
      and that scene's bound became 1.3 mm.
    - GJK distances from a point or segment to a hull with many close vertices come out too large
      (never too small) by up to 0.5 mm at 0–5 mm; a sphere or capsule meets a hull that way
      while it penetrates less than its radius (its radius is its margin): sphere_cup_mesh gets
      2.8e-5 m, a sphere among pybullet_data's teddy and duck hulls 7.9e-5 m.
    - Outright failures, which sampling finds only by luck and no sampled bound covers: a point
      0.7 mm inside a thin hull reported 0.8 mm outside (1 in 30,000 probes, sphere_cup_mesh);
      and a box penetrating a concave mesh's triangle by 7 mm reported 14 mm away (a box corner
      near a large triangle's edge, one orientation; 40 of 1,440 poses near it) — with both
      margins 0, as `World` leaves boxes and concave meshes. With a 1 mm margin on the mesh,
      added back as for hulls, PyBullet's answers there are exact (5e-17 m)."""
    return error_bound(measure_model_error(world, samples, seed), separated)


def error_bound(measured: dict[str, dict[str, float]], separated: bool = False) -> float:
    """`model_error` from what `measure_model_error` measured (m)."""
    regimes = ("penetrating", "separated") if separated else ("penetrating",)
    largest = max((v for r in regimes for v in measured[r].values()), default=0.0)
    return max(MODEL_ERROR_FLOOR, MODEL_ERROR_FACTOR * largest)
