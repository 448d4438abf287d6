"""Exact simplification of flat regions of a triangle mesh (for triangle-mesh obstacles).

PyBullet tests a body against every triangle of a concave obstacle its bounding box overlaps, so
`merge_flat_regions` gives the same surface in fewer triangles: flat regions re-triangulated from
their corners, the points covered unchanged. Lengths in the mesh's units.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np


def _ear_clip(polygon: list[tuple[float, float]]) -> list[tuple[int, int, int]] | None:
    """Triangles (index triples, counter-clockwise) covering a simple polygon given by its 2D
    vertices in counter-clockwise order, by ear clipping; collinear vertices are kept as
    corners of the triangles, never as slivers. None if no ear can be found (not simple)."""
    remaining = list(range(len(polygon)))
    triangles: list[tuple[int, int, int]] = []
    if len(polygon) < 3:
        return None  # (a hole whose border degenerated: the vertex is kept)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    xs, ys = [p[0] for p in polygon], [p[1] for p in polygon]
    eps = 1e-12 * max(max(xs) - min(xs), max(ys) - min(ys)) ** 2
    while len(remaining) > 3:
        n = len(remaining)
        for k in range(n):
            i, j, m = remaining[k - 1], remaining[k], remaining[(k + 1) % n]
            a, b, c = polygon[i], polygon[j], polygon[m]
            if cross(a, b, c) <= eps:
                continue  # reflex or flat: not an ear
            blocked = False
            for other in remaining:
                if other in (i, j, m):
                    continue
                p = polygon[other]
                if cross(a, b, p) >= -eps and cross(b, c, p) >= -eps and cross(c, a, p) >= -eps:
                    blocked = True  # (a vertex inside or on the ear)
                    break
            if not blocked:
                triangles.append((i, j, m))
                del remaining[k]
                break
        else:
            return None
    i, j, m = remaining
    if cross(polygon[i], polygon[j], polygon[m]) <= eps:
        return None
    triangles.append((i, j, m))
    return triangles


def merge_flat_regions(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same surface in fewer triangles: every vertex inside a flat region (all its triangles
    in one plane), and every vertex on a straight crease between two flat regions, is removed and
    the hole it leaves triangulated again in its plane. The triangles cover exactly the same
    points (a removed vertex's neighbourhood is re-covered within the same plane or planes);
    vertices at corners, on open borders or on curved parts are kept. Returns the vertices
    actually used (V', 3) and triangles (F', 3), with their orientation."""
    vertices = np.asarray(vertices, dtype=float)
    faces_list: list[tuple[int, int, int] | None] = [tuple(int(i) for i in f) for f in faces]  # type: ignore[misc]
    size = float(np.ptp(vertices, axis=0).max()) if len(vertices) else 1.0
    star: list[set[int]] = [set() for _ in range(len(vertices))]
    edges: dict[tuple[int, int], int] = {}
    for f, (a, b, c) in enumerate(faces_list):  # type: ignore[misc]
        for v in (a, b, c):
            star[v].add(f)
        for e in ((a, b), (b, c), (c, a)):
            key = (min(e), max(e))
            edges[key] = edges.get(key, 0) + 1

    points = [tuple(p) for p in vertices.tolist()]

    def cross(u: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, float, float]:
        return (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])

    def sub(u: tuple[float, ...], w: tuple[float, ...]) -> tuple[float, float, float]:
        return (u[0] - w[0], u[1] - w[1], u[2] - w[2])

    def dot(u: tuple[float, ...], w: tuple[float, ...]) -> float:
        return u[0] * w[0] + u[1] * w[1] + u[2] * w[2]

    def normal(f: tuple[int, int, int]) -> tuple[float, float, float]:
        a, b, c = (points[i] for i in f)
        n = cross(sub(b, a), sub(c, a))
        length = math.sqrt(dot(n, n)) or 1.0
        return (n[0] / length, n[1] / length, n[2] / length)

    def add(f: tuple[int, int, int]) -> None:
        faces_list.append(f)
        for v in f:
            star[v].add(len(faces_list) - 1)
        for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            key = (min(e), max(e))
            edges[key] = edges.get(key, 0) + 1

    def drop(k: int) -> None:
        f = faces_list[k]
        assert f is not None
        faces_list[k] = None
        for v in f:
            star[v].discard(k)
        for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            key = (min(e), max(e))
            edges[key] -= 1
            if not edges[key]:
                del edges[key]

    def fill(chain: list[int], n: tuple[float, float, float]) -> list[tuple[int, int, int]] | None:
        """Triangles of the polygon `chain` (a closed loop, counter-clockwise about n)."""
        u = cross(n, (1.0, 0.0, 0.0) if abs(n[0]) < 0.9 else (0.0, 1.0, 0.0))
        w = cross(n, u)
        flat = [(dot(points[i], u), dot(points[i], w)) for i in chain]
        found = _ear_clip(flat)
        return None if found is None else [(chain[a], chain[b], chain[c]) for a, b, c in found]

    def remove(v: int) -> bool:
        around = sorted(star[v])
        if len(around) < 3:
            return False
        # The link: each triangle (v, a, b) in its own order gives the edge a → b around v.
        nxt: dict[int, int] = {}
        owner: dict[int, int] = {}
        for k in around:
            f = faces_list[k]
            assert f is not None
            r = f.index(v)
            a, b = f[(r + 1) % 3], f[(r + 2) % 3]
            if a in nxt:
                return False  # not a disc around v
            nxt[a], owner[a] = b, k
        start = next(iter(nxt))
        loop = [start]
        while len(loop) <= len(nxt):
            following = nxt.get(loop[-1])
            if following is None:
                return False  # an open border
            if following == start:
                break
            loop.append(following)
        if len(loop) != len(nxt):
            return False
        normals = [normal(faces_list[owner[a]]) for a in loop]  # type: ignore[arg-type]
        same = [dot(normals[i], normals[i - 1]) > 1 - 1e-12 for i in range(len(loop))]
        if all(same):
            chains = [(loop, normals[0])]
        elif same.count(False) == 2:  # two planes: v must lie on the straight crease between them
            first, second = [i for i, s in enumerate(same) if not s]
            c1, c2 = loop[first], loop[second]
            d1, d2 = sub(points[c1], points[v]), sub(points[c2], points[v])
            if math.sqrt(dot(cross(d1, d2), cross(d1, d2))) > 1e-9 * size**2 or dot(d1, d2) >= 0:
                return False
            chains = [
                (loop[first : second + 1], normals[first]),
                (loop[second:] + loop[: first + 1], normals[second]),
            ]
        else:
            return False
        new: list[tuple[int, int, int]] = []
        for chain, n in chains:
            found = fill(chain, n)
            if found is None:
                return False
            new += found
        planned = {(min(e), max(e)) for f in new for e in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0]))}
        link = {(min(a, nxt[a]), max(a, nxt[a])) for a in loop}
        if any(e in edges for e in planned - link):
            return False  # an edge already used elsewhere: the mesh would no longer be a surface
        for k in around:
            drop(k)
        for f in new:
            add(f)
        return True

    queue = deque(range(len(vertices)))
    waiting = set(queue)
    while queue:
        v = queue.popleft()
        waiting.discard(v)
        neighbours = {u for k in star[v] for u in faces_list[k] or ()} - {v}
        if star[v] and remove(v):
            for u in neighbours - waiting:  # their neighbourhoods changed: try them again
                queue.append(u)
                waiting.add(u)
    kept = np.array([f for f in faces_list if f is not None], dtype=int).reshape(-1, 3)
    used, index = np.unique(kept, return_inverse=True)
    return vertices[used], index.reshape(-1, 3)
