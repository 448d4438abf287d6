"""Exact distances from points to a triangle mesh's solid, and how far convex shapes stand outside it.

`SurfaceDistance` gives exact point-to-mesh distances, signed (negative inside) by the
pseudo-normals of a closed surface, and insideness by the generalized winding number;
`hull_gap` measures how far a mesh's convex hull stands off its surface, and `bulge` how far
convex pieces (a decomposition's) stand outside the mesh's solid, with an upper bound over the
whole of their hulls. `decomposition` and `bodies` check what a decomposition or a hull changes
of the geometry with these. Lengths in the mesh's units (m for a mesh read by `meshes.read_mesh`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .meshes import read_mesh

if TYPE_CHECKING:
    import trimesh

#: Closest-point features of a triangle (`closest_on_triangles`): its face, edges, vertices.
FACE, EDGE_AB, EDGE_BC, EDGE_CA, VERTEX_A, VERTEX_B, VERTEX_C = range(7)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    out: np.ndarray = np.einsum("ij,ij->i", u, v)
    return out


def closest_on_triangles(
    points: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The point of each triangle (a, b, c: (N, 3)) nearest to each point (N, 3), and which
    feature of the triangle it lies on (`FACE`, `EDGE_*`, `VERTEX_*`), by the Voronoi regions of
    the triangle's vertices, edges and face. Triangles must not be degenerate."""
    ab, ac = b - a, c - a
    ap, bp, cp = points - a, points - b, points - c
    d1, d2, d3, d4, d5, d6 = (
        _dot(ab, ap),
        _dot(ac, ap),
        _dot(ab, bp),
        _dot(ac, bp),
        _dot(ab, cp),
        _dot(ac, cp),
    )
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        q = a + ab * (vb / denom)[:, None] + ac * (vc / denom)[:, None]
        feature = np.full(len(points), FACE)
        edges = [
            (EDGE_BC, (va <= 0) & (d4 >= d3) & (d5 >= d6), b, c - b, (d4 - d3) / ((d4 - d3) + (d5 - d6))),
            (EDGE_CA, (vb <= 0) & (d2 >= 0) & (d6 <= 0), a, ac, d2 / (d2 - d6)),
            (EDGE_AB, (vc <= 0) & (d1 >= 0) & (d3 <= 0), a, ab, d1 / (d1 - d3)),
        ]
        corners = [
            (VERTEX_C, (d6 >= 0) & (d5 <= d6), c),
            (VERTEX_B, (d3 >= 0) & (d4 <= d3), b),
            (VERTEX_A, (d1 <= 0) & (d2 <= 0), a),
        ]
        for code, mask, start, direction, t in edges:
            q[mask] = start[mask] + direction[mask] * t[mask, None]
            feature[mask] = code
        # (a point in a corner's region is also in an edge's: the corner wins, as it is tested first)
        for code, mask, corner in corners:
            q[mask] = corner[mask]
            feature[mask] = code
    return q, feature


#: Patches nearer a surface than this share of its size are not checked by the winding number
#: (their distance, which can count at most that much, stands as the nearest feature says).
SURE = 1e-4


class SurfaceDistance:
    """Exact distances from points to a triangle mesh, and whether they lie outside its solid.

    For a closed, consistently oriented surface (`solid`), `signed_distance` counts a point as
    outside when the vector from its nearest surface point to it points along the angle-weighted
    pseudo-normal of the feature (face, edge or vertex) that nearest point lies on — exact for a
    surface that does not cross itself (Bærentzen and Aanæs, 2005); for any other surface it gives
    the unsigned distance. `inside` decides by the generalized winding number (the solid angle the
    surface subtends at the point over 4π, at least 1/2 inside; Jacobson et al., 2013), which is
    right also for closed parts that overlap (a union of voxel cubes), doubled inner faces or small
    holes, and slower (every triangle for every point); `bulge` asks it for the points that decide
    the answer. An open sheet bounds no solid: every point is outside it. Lengths in the mesh's
    units.
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        from scipy.spatial import cKDTree

        triangles = np.asarray(mesh.triangles, dtype=float)
        cross = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
        area2 = np.linalg.norm(cross, axis=1)
        keep = area2 > 1e-12 * max(float(np.max(area2, initial=0.0)), 1e-300)
        faces = np.asarray(mesh.faces)[keep]
        self.triangles = triangles[keep]
        self.normals = cross[keep] / area2[keep, None]
        self.solid = bool(mesh.is_watertight and mesh.is_winding_consistent)
        if self.solid and mesh.volume < 0:
            self.normals = -self.normals  # inward-facing triangles: the same solid
        # Pseudo-normals: an edge's is the sum of its faces' normals, a vertex's their sum
        # weighted by the angle each face has at it.
        corners = np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1)
        keys = np.sort(corners.reshape(-1, 2), axis=1)
        _, edge_of = np.unique(keys, axis=0, return_inverse=True)
        edge_normals = np.zeros((int(edge_of.max(initial=-1)) + 1, 3))
        np.add.at(edge_normals, edge_of.ravel(), np.repeat(self.normals, 3, axis=0))
        self.edge_normals = edge_normals[edge_of.reshape(-1, 3)]  # (F, 3 edges AB BC CA, 3)
        vertex_normals = np.zeros((len(mesh.vertices), 3))
        for k in range(3):
            u = self.triangles[:, (k + 1) % 3] - self.triangles[:, k]
            v = self.triangles[:, (k + 2) % 3] - self.triangles[:, k]
            cos = _dot(u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            np.add.at(vertex_normals, faces[:, k], self.normals * angle[:, None])
        self.vertex_normals = vertex_normals[faces]  # (F, 3 vertices A B C, 3)
        # For finding the triangles near a point, large triangles are cut into small patches
        # (each standing for its triangle), grouped by size, each group with a k-d tree of their
        # centroids: the nearest point of a triangle within d of a point lies in one of its
        # patches, whose centroid is then within d + the patch's radius.
        patches, parent = self.triangles, np.arange(len(self.triangles))
        diagonal = float(np.linalg.norm(np.ptp(self.triangles.reshape(-1, 3), axis=0)))
        self.size = diagonal
        # (patches about as wide as the triangles' typical shortest edge: slivers cut short)
        shortest = np.linalg.norm(np.roll(self.triangles, -1, axis=1) - self.triangles, axis=2).min(axis=1)
        small = min(diagonal / 50, max(2 * float(np.median(shortest)), diagonal / 1000))
        for _ in range(60):
            large = _radii(patches) > small
            if not large.any():
                break
            patches = np.concatenate([patches[~large], _bisect(patches[large])])
            parent = np.concatenate([parent[~large], np.tile(parent[large], 2)])
        centroids, radii = patches.mean(axis=1), _radii(patches)
        size_class = np.floor(np.log2(radii / radii.max())).astype(int)
        self.groups = []
        for k in np.unique(size_class):
            members = np.flatnonzero(size_class == k)
            self.groups.append((parent[members], cKDTree(centroids[members]), float(radii[members].max())))

    def _exact(self, points: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance, nearest point and feature of triangle tri[i] for each point[i]."""
        t = self.triangles[tri]
        q, feature = closest_on_triangles(points, t[:, 0], t[:, 1], t[:, 2])
        return np.linalg.norm(points - q, axis=1), q, feature

    def outside_distance(self, points: np.ndarray) -> np.ndarray:
        """Per point (N, 3), its distance to the solid: to the surface if outside, 0 if inside
        (for an open surface, the distance to the surface)."""
        out: np.ndarray = np.maximum(self.signed_distance(points), 0.0)
        return out

    def signed_distance(self, points: np.ndarray, chunk: int = 2_000) -> np.ndarray:
        """Per point (N, 3), its distance to the surface, negative inside the solid (for an open
        surface, the unsigned distance). Points are taken `chunk` at a time (memory)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.zeros(len(points))
        for start in range(0, len(points), chunk):
            out[start : start + chunk] = self._signed(points[start : start + chunk])
        return out

    def _signed(self, points: np.ndarray) -> np.ndarray:
        if len(points) == 0:
            return np.zeros(0)
        count = len(self.triangles)
        # An upper bound per point: its distance to the triangles of its nearest patches.
        pairs = []
        for parents, tree, _ in self.groups:
            k = min(8, len(parents))
            _, near = tree.query(points, k=k)
            pairs.append(np.arange(len(points)).repeat(k) * count + parents[near.reshape(-1)])
        first = np.unique(np.concatenate(pairs))
        d = self._exact(points[first // count], first % count)[0]
        bound = np.full(len(points), np.inf)
        np.minimum.at(bound, first // count, d)
        # Every triangle that may be nearer: one of its patches' centroids is within reach.
        for parents, tree, radius in self.groups:
            reach = bound * (1 + 1e-9) + radius + 1e-12
            k = min(24, len(parents))
            gap, near = tree.query(points, k=k)
            gap, near = gap.reshape(len(points), k), near.reshape(len(points), k)
            rows, cols = np.nonzero(gap <= reach[:, None])
            pairs.append(rows * count + parents[near[rows, cols]])
            # Where even the k-th nearest patch is within reach, ask for all of them.
            more = np.flatnonzero(gap[:, -1] <= reach) if k < len(parents) else np.zeros(0, dtype=np.intp)
            if len(more):
                hits = tree.query_ball_point(points[more], reach[more])
                lengths = np.fromiter(map(len, hits), dtype=np.intp, count=len(more))
                found = np.fromiter(
                    itertools.chain.from_iterable(hits), dtype=np.intp, count=int(lengths.sum())
                )
                pairs.append(more.repeat(lengths) * count + parents[found])
        both = np.unique(np.concatenate(pairs))
        p, t = both // count, both % count
        d, q, feature = self._exact(points[p], t)
        order = np.lexsort((d, p))
        nearest = order[np.r_[True, p[order][1:] != p[order][:-1]]]
        best = d[nearest]
        if not self.solid:
            return best
        normal = self._pseudo_normal(t[nearest], feature[nearest])
        side = _dot(points[p[nearest]] - q[nearest], normal)
        signed: np.ndarray = np.where(side > 0, best, -best)
        return signed

    def inside(self, points: np.ndarray) -> np.ndarray:
        """Per point (N, 3), whether it lies inside the surface by its winding number (at least
        1/2 in size): right also where closed parts overlap or a surface has small holes."""
        inner: np.ndarray = np.abs(self.winding_number(points)) >= 0.5
        return inner

    def winding_number(self, points: np.ndarray, pairs: int = 2_000_000) -> np.ndarray:
        """Per point (N, 3), the solid angle the triangles subtend at it over 4π (1 inside a closed
        outward surface, 0 outside; Van Oosterom and Strackee's formula), `pairs` point-triangle
        pairs at a time."""
        out = np.zeros(len(points))
        step = max(1, pairs // max(len(self.triangles), 1))
        for start in range(0, len(points), step):
            p = points[start : start + step]
            a, b, c = (self.triangles[None, :, k] - p[:, None] for k in range(3))
            la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
            det = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
            dots = (la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", b, c) * la
                    + np.einsum("ijk,ijk->ij", c, a) * lb)  # fmt: skip
            out[start : start + step] = (2 * np.arctan2(det, dots)).sum(axis=1) / (4 * math.pi)
        return out

    def _pseudo_normal(self, tri: np.ndarray, feature: np.ndarray) -> np.ndarray:
        normal = self.normals[tri].copy()
        edge = (feature >= EDGE_AB) & (feature <= EDGE_CA)
        normal[edge] = self.edge_normals[tri[edge], feature[edge] - EDGE_AB]
        vertex = feature >= VERTEX_A
        normal[vertex] = self.vertex_normals[tri[vertex], feature[vertex] - VERTEX_A]
        out: np.ndarray = normal
        return out


def hull_gap(
    path: str | Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0), samples: int = 5_000
) -> float:
    """How far (m) a mesh's convex hull stands off its surface: the largest distance from points
    sampled on the hull (its vertices and `samples` seeded random points on its faces) to the
    nearest triangle of the mesh — what taking the hull changes, for a surface that bounds no solid."""
    mesh = read_mesh(path, scale)
    hull = mesh.convex_hull
    points = np.concatenate([hull.vertices, hull.sample(samples, seed=0)])
    return float(SurfaceDistance(mesh).outside_distance(points).max())


def convex_hull_triangles(points: np.ndarray) -> np.ndarray:
    """The triangles (T, 3, 3) of the convex hull of points (N, 3), the hull PyBullet makes of an
    OBJ object; a flat set gives its flat hull's triangles (both sides), fewer than 3 points none."""
    from scipy.spatial import ConvexHull

    points = np.unique(np.asarray(points, dtype=float).reshape(-1, 3), axis=0)
    if len(points) < 3:
        return np.zeros((0, 3, 3))
    try:
        hull: np.ndarray = points[ConvexHull(points).simplices]
        return hull
    except Exception:  # qhull refuses flat sets: joggle them (the triangles keep the exact points)
        try:
            joggled: np.ndarray = points[ConvexHull(points, qhull_options="QJ").simplices]
            return joggled
        except Exception:  # collinear: no area to sample
            return np.zeros((0, 3, 3))


@dataclass(frozen=True)
class Bulge:
    """How far (mesh units) convex pieces stand outside a mesh: `measured`, the largest distance
    to the solid of points sampled on the pieces' hulls, and `bound`, an upper bound on it over
    the whole of the hulls' surfaces (every sample stands for a patch no wider than its distance
    to the patch's corners, and the distance to a solid changes no faster than the point moves)."""

    measured: float
    bound: float


def _radii(tri: np.ndarray) -> np.ndarray:
    """Per triangle (N, 3, 3), the largest distance from its centroid to a corner."""
    out: np.ndarray = np.linalg.norm(tri - tri.mean(axis=1)[:, None], axis=2).max(axis=1)
    return out


def _bisect(tri: np.ndarray) -> np.ndarray:
    """Each triangle (N, 3, 3) cut in two at the midpoint of its longest edge (2N, 3, 3; same
    orientation): repeated, this keeps patches well shaped, where splitting in four keeps slivers."""
    edges = np.linalg.norm(np.roll(tri, -1, axis=1) - tri, axis=2)  # edge k runs from corner k to k+1
    k = np.argmax(edges, axis=1)
    rows = np.arange(len(tri))
    a, b, c = tri[rows, k], tri[rows, (k + 1) % 3], tri[rows, (k + 2) % 3]
    m = (a + b) / 2
    return np.concatenate([np.stack([a, m, c], axis=1), np.stack([m, b, c], axis=1)])


def _split(tri: np.ndarray) -> np.ndarray:
    """Each triangle (N, 3, 3) as its four half-size triangles (4N, 3, 3)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
    return np.concatenate(
        [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    )


def bulge(pieces: list[np.ndarray], surface: SurfaceDistance, samples: int = 20_000, rounds: int = 8,
          refine: int = 2_000) -> Bulge:  # fmt: skip
    """The one-sided Hausdorff distance from the convex hulls of `pieces` (each the vertices (N, 3)
    of one piece) to the solid of `surface`, counting only points outside it (`Bulge`).

    The hulls' triangles are cut in two at their longest edges until about `samples` patches
    cover them; then, `rounds` times,
    the `refine` patches whose bound (distance at the centroid plus the centroid's distance to
    the patch's corners) is highest, among those at least half as far out as the farthest found,
    are split in four. The distances are signed (negative inside), so a patch deep inside the
    solid bounds its neighbourhood as inside too.
    """
    hulls = [t for t in (convex_hull_triangles(p) for p in pieces) if len(t)]
    if not hulls:
        return Bulge(0.0, 0.0)
    tri = np.concatenate(hulls)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    spacing = math.sqrt(2.0 * area / samples)
    for _ in range(80):
        edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2).max(axis=1)
        large = edges > spacing
        if not large.any():
            break
        tri = np.concatenate([tri[~large], _bisect(tri[large])])

    def evaluate(patches: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance at each patch's centroid, and the centroid's distance to its corners."""
        return surface.signed_distance(patches.mean(axis=1)), _radii(patches)

    signed, radius = evaluate(tri)
    confirmed = np.zeros(len(tri), dtype=bool)

    def settle() -> None:
        """Confirm by the winding number, from the farthest down, that the farthest patch found
        outside is outside; a patch found inside after all counts as on the surface (0)."""
        nonlocal signed, confirmed
        while True:
            doubtful = np.flatnonzero((signed > SURE * surface.size) & ~confirmed)
            sure = signed[confirmed & (signed > 0)]
            if not len(doubtful) or float(signed[doubtful].max()) <= float(sure.max(initial=0.0)):
                return
            top = doubtful[np.argsort(-signed[doubtful])[:64]]
            inner = surface.inside(tri[top].mean(axis=1))
            signed[top[inner]] = 0.0
            confirmed[top] = True

    settle()
    for _ in range(rounds):
        best = max(float(signed.max()), 0.0)
        # Refine where the largest distances were found and could still be exceeded.
        candidates = np.flatnonzero((signed + radius > best) & (signed > 0.5 * best) & (signed > 0))
        if not len(candidates):
            break
        chosen = candidates[np.argsort(-(signed + radius)[candidates])[:refine]]
        finer = _split(tri[chosen])
        d, r = evaluate(finer)
        keep = np.ones(len(tri), dtype=bool)
        keep[chosen] = False
        tri = np.concatenate([tri[keep], finer])
        signed, radius = np.concatenate([signed[keep], d]), np.concatenate([radius[keep], r])
        confirmed = np.concatenate([confirmed[keep], np.zeros(len(d), dtype=bool)])
        settle()
    return Bulge(max(float(signed.max()), 0.0), max(float((signed + radius).max()), 0.0))
