"""Write the triangle meshes of softfix's mesh scenes, the way a CAD export would give them.

Each mesh is one closed, outward-oriented triangle surface in one OBJ object — no convex
pieces, no primitives — so softfix has to decompose it itself. Geometry (SI units, m):

- `torus.obj`: the ring of configs/ring_hook_mesh.yaml — centre-line radius 0.3, tube radius 0.04,
  in the x–y plane, centred on the origin.
- `j_hook.obj`: a J-shaped fish hook in the x–z plane, origin at the centre of the bend: the shank
  rises 1.2 at x = −0.15, the bend is a half circle of radius 0.15, the tip rises 0.7 at x = +0.15
  and curls over into a barb pointing down towards the shank; a tube of radius 0.03.
- `round_cup.obj`: an open round cup — floor 0.02 thick with its top at z = 0, a wall of inner
  radius 0.15, outer radius 0.17, whose flat top is at z = 0.15 (the test scene of a sphere in a
  cup given as one non-convex mesh).

Run from anywhere: `python scenes/meshes/make_meshes.py` rewrites the three files next to it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def _perpendicular(t: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit vector t."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(t[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n = np.cross(t, helper)
    return n / np.linalg.norm(n)


def tube(path: np.ndarray, radius: float, sides: int = 24, closed: bool = False,
         cap_rings: int = 6) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A tube of `radius` swept along the polyline `path` (N, 3), with rotation-minimising frames;
    an open path gets hemispherical end caps. Returns vertices (V, 3) and triangles (F, 3),
    outward-oriented."""
    path = np.asarray(path, dtype=float)
    n = len(path)
    if closed:
        tangents = np.roll(path, -1, axis=0) - np.roll(path, 1, axis=0)
    else:
        tangents = np.gradient(path, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normal = _perpendicular(tangents[0])
    normals = [normal]
    for k in range(1, n):  # parallel transport: project the previous normal
        v = normals[-1] - tangents[k] * (normals[-1] @ tangents[k])
        normals.append(v / np.linalg.norm(v))
    normals = np.array(normals)
    binormals = np.cross(tangents, normals)
    angles = 2 * math.pi * np.arange(sides) / sides
    cos, sin = np.cos(angles)[None, :, None], np.sin(angles)[None, :, None]
    ring = cos * normals[:, None, :] + sin * binormals[:, None, :]
    vertices = (path[:, None, :] + radius * ring).reshape(-1, 3)
    faces = []

    def band(a: int, b: int, flip: bool = False) -> None:
        """Triangles between the rings of `sides` vertices starting at indices a and b."""
        for s in range(sides):
            s2 = (s + 1) % sides
            pair = [(a + s, b + s, b + s2), (a + s, b + s2, a + s2)]
            faces.extend(tuple(reversed(t)) if flip else t for t in pair)

    for k in range(n - 1 if not closed else n):
        band(k * sides, ((k + 1) % n) * sides)
    vertices = list(vertices)
    if not closed:
        for end, sign in ((0, -1.0), (n - 1, 1.0)):
            t = sign * tangents[end]
            previous = end * sides
            for j in range(1, cap_rings):
                phi = 0.5 * math.pi * j / cap_rings
                start = len(vertices)
                for s in range(sides):
                    offset = radius * (math.cos(phi) * ring[end, s] + math.sin(phi) * t)
                    vertices.append(path[end] + offset)
                band(previous, start, flip=sign < 0)
                previous = start
            pole = len(vertices)
            vertices.append(path[end] + radius * t)
            for s in range(sides):
                s2 = (s + 1) % sides
                if sign > 0:
                    faces.append((previous + s, pole, previous + s2))
                else:
                    faces.append((previous + s, previous + s2, pole))
    return np.array(vertices), np.array(faces)[:, ::-1]  # outward normals


def revolve(profile: list[tuple[float, float]], segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """The closed surface swept by a closed (r, z) profile about the z axis. The profile runs
    counter-clockwise in the (r, z) half-plane from a point on the axis to another on the axis."""
    vertices: list[np.ndarray] = []
    index: dict[tuple[int, int], int] = {}

    def vertex(i: int, s: int) -> int:
        r, z = profile[i]
        key = (i, 0 if r == 0 else s % segments)
        if key not in index:
            a = 2 * math.pi * (s % segments) / segments
            index[key] = len(vertices)
            vertices.append(np.array([r * math.cos(a), r * math.sin(a), z]))
        return index[key]

    faces = []
    for i in range(len(profile) - 1):
        for s in range(segments):
            a, b = vertex(i, s), vertex(i + 1, s)
            c, d = vertex(i + 1, s + 1), vertex(i, s + 1)
            for tri in ((a, b, c), (a, c, d)):
                if len(set(tri)) == 3:
                    faces.append(tri)
    return np.array(vertices), np.array(faces)[:, ::-1]  # outward normals


def arc(center: np.ndarray, u: np.ndarray, v: np.ndarray, radius: float, a0: float, a1: float,
        steps: int) -> np.ndarray:  # fmt: skip
    """Points center + radius (cos a u + sin a v) for a from a0 to a1 (rad), steps + 1 of them."""
    a = np.linspace(a0, a1, steps + 1)
    return center + radius * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * v)


def j_hook_path(bend: float = 0.15, shank: float = 1.2, tip: float = 0.7, curl: float = 0.035,
                barb: float = 0.04) -> np.ndarray:  # fmt: skip
    """The hook's centre line: shank down, half-circle bend, tip up, curl over into the barb."""
    x, z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    shank_pts = np.linspace([-bend, 0, shank], [-bend, 0, 0], 25)
    bend_pts = arc(np.zeros(3), x, z, bend, math.pi, 2 * math.pi, 48)
    tip_pts = np.linspace([bend, 0, 0], [bend, 0, tip], 15)
    curl_pts = arc(np.array([bend - curl, 0, tip]), x, z, curl, 0.0, 0.75 * math.pi, 18)
    direction = np.array([-1.0, 0.0, -1.0]) / math.sqrt(2)
    barb_pts = curl_pts[-1] + np.linspace(0, barb, 5)[:, None] * direction
    return np.concatenate([shank_pts, bend_pts[1:], tip_pts[1:], curl_pts[1:], barb_pts[1:]])


def write_obj(path: Path, name: str, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"# {name}: {len(vertices)} vertices, {len(faces)} triangles, metres", f"o {name}"]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    circle = arc(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 0.3, 0, 2 * math.pi, 96)[:-1]
    write_obj(HERE / "torus.obj", "torus", *tube(circle, 0.04, sides=24, closed=True))
    write_obj(HERE / "j_hook.obj", "j_hook", *tube(j_hook_path(), 0.03, sides=24))
    cup = [(0.0, -0.02), (0.17, -0.02), (0.17, 0.15), (0.15, 0.15), (0.15, 0.0), (0.0, 0.0)]
    write_obj(HERE / "round_cup.obj", "round_cup", *revolve(cup, 48))


if __name__ == "__main__":
    main()
