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

Two more are built from voxels of 0.01 the way a voxel editor or a marching-cubes export gives
them — every exposed voxel face two triangles, so flat faces are soups of many small coplanar
triangles (scenes/meshes/basket.yaml and slot_box.yaml analyse them):

- `basket.obj`: an open square basket — floor 0.02 thick with its top at z = 0, walls 0.02 thick
  around an inner 0.20 × 0.20 floor (x, y in [−0.10, 0.10]), wall tops at z = 0.12, and a
  rectangular notch in the +x wall, 0.08 wide (y in [−0.04, 0.04]) down to a sill at z = 0.05.
- `slot_box.obj`: a closed box — floor 0.02 thick with its top at z = 0, walls 0.02 thick around an
  inner 0.30 × 0.30 floor, a lid 0.02 thick from z = 0.15 to 0.17 with a slot through it 0.10
  along x (x in [−0.05, 0.05]) and 0.26 along y (y in [−0.13, 0.13]).

One is made of convex pieces on purpose, an OBJ of several objects, each a convex solid, which
softfix uses as they are (no decomposition):

- `hourglass.obj`: the hourglass of configs/band_hourglass.yaml — two cone frustums, each a
  64-sided convex solid (its vertices on the circles named here), meeting at a waist of radius
  0.015 at z = 0: `lower` from a rim of radius 0.05 at z = −0.15 up to the waist, `upper` from
  the waist up to a rim of radius 0.05 at z = 0.15.

Run from anywhere: `python scenes/meshes/make_meshes.py` rewrites the six files next to it.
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


def voxel_surface(solid: np.ndarray, size: float, origin: tuple[float, float, float]
                  ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The closed surface of a voxel solid: every face between a filled voxel of the boolean grid
    `solid` (i, j, k along x, y, z) and an empty one (or the outside) becomes two triangles,
    outward-oriented; voxel (i, j, k) spans origin + size · [i, i+1] × [j, j+1] × [k, k+1].
    Returns vertices (V, 3) and triangles (F, 3)."""
    padded = np.pad(solid, 1)
    index: dict[tuple[int, int, int], int] = {}
    faces = []

    def vertex(corner: tuple[int, int, int]) -> int:
        if corner not in index:
            index[corner] = len(index)
        return index[corner]

    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for sign in (1, -1):
            # A filled voxel whose neighbour along `sign` · axis is empty shows that face.
            shown = padded & ~np.roll(padded, -sign, axis=axis)
            for cell in np.argwhere(shown[1:-1, 1:-1, 1:-1]):
                base = cell.copy()
                if sign > 0:
                    base[axis] += 1
                corners = []
                for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    c = base.copy()
                    c[u] += du
                    c[v] += dv
                    corners.append(vertex((int(c[0]), int(c[1]), int(c[2]))))
                a, b, c2, d = corners if sign > 0 else corners[::-1]
                faces += [(a, b, c2), (a, c2, d)]
    grid = np.zeros((len(index), 3))
    for corner, k in index.items():
        grid[k] = corner
    return np.asarray(origin) + size * grid, np.array(faces)


def voxel_box(lower: tuple[float, ...], upper: tuple[float, ...], size: float,
              origin: tuple[float, float, float], shape: tuple[int, int, int]) -> np.ndarray:  # fmt: skip
    """The boolean voxel grid of `shape` whose voxels' centres lie in the box [lower, upper]."""
    centres = [origin[a] + size * (np.arange(shape[a]) + 0.5) for a in range(3)]
    inside = [(c > lower[a]) & (c < upper[a]) for a, c in enumerate(centres)]
    return inside[0][:, None, None] & inside[1][None, :, None] & inside[2][None, None, :]


def basket(size: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """The voxel basket of `basket.obj` (see the module's docstring)."""
    origin, shape = (-0.12, -0.12, -0.02), (24, 24, 14)
    solid = voxel_box((-0.12, -0.12, -0.02), (0.12, 0.12, 0.12), size, origin, shape)
    solid &= ~voxel_box((-0.10, -0.10, 0.0), (0.10, 0.10, 0.13), size, origin, shape)
    solid &= ~voxel_box((0.09, -0.04, 0.05), (0.13, 0.04, 0.13), size, origin, shape)
    return voxel_surface(solid, size, origin)


def slot_box(size: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """The voxel box of `slot_box.obj` (see the module's docstring)."""
    origin, shape = (-0.17, -0.17, -0.02), (34, 34, 19)
    solid = voxel_box((-0.17, -0.17, -0.02), (0.17, 0.17, 0.17), size, origin, shape)
    solid &= ~voxel_box((-0.15, -0.15, 0.0), (0.15, 0.15, 0.15), size, origin, shape)
    solid &= ~voxel_box((-0.05, -0.13, 0.14), (0.05, 0.13, 0.18), size, origin, shape)
    return voxel_surface(solid, size, origin)


def write_obj(path: Path, name: str, vertices: np.ndarray, faces: np.ndarray) -> None:
    lines = [f"# {name}: {len(vertices)} vertices, {len(faces)} triangles, metres", f"o {name}"]
    lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def frustum(bottom_radius: float, bottom_z: float, top_radius: float, top_z: float,
            sides: int = 64) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """A closed convex cone frustum about the z axis: its two end discs' edges are regular
    `sides`-gons with their vertices on the circles of the given radii (m) at the given heights
    (m). Returns vertices (V, 3) and outward-oriented triangles (F, 3)."""
    return revolve([(0.0, bottom_z), (bottom_radius, bottom_z), (top_radius, top_z), (0.0, top_z)], sides)


def write_objs(path: Path, name: str, parts: list[tuple[str, np.ndarray, np.ndarray]]) -> None:
    """An OBJ of several objects (`parts`: name, vertices, triangles), vertex numbers running on
    through the file as OBJ numbers them."""
    count = sum(len(v) for _, v, _ in parts)
    lines = [f"# {name}: {len(parts)} objects, {count} vertices, metres"]
    offset = 0
    for part, vertices, faces in parts:
        lines.append(f"o {part}")
        lines += [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
        lines += [f"f {a + 1 + offset} {b + 1 + offset} {c + 1 + offset}" for a, b, c in faces]
        offset += len(vertices)
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    circle = arc(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 0.3, 0, 2 * math.pi, 96)[:-1]
    write_obj(HERE / "torus.obj", "torus", *tube(circle, 0.04, sides=24, closed=True))
    write_obj(HERE / "j_hook.obj", "j_hook", *tube(j_hook_path(), 0.03, sides=24))
    cup = [(0.0, -0.02), (0.17, -0.02), (0.17, 0.15), (0.15, 0.15), (0.15, 0.0), (0.0, 0.0)]
    write_obj(HERE / "round_cup.obj", "round_cup", *revolve(cup, 48))
    write_obj(HERE / "basket.obj", "basket", *basket())
    write_obj(HERE / "slot_box.obj", "slot_box", *slot_box())
    lower, upper = frustum(0.05, -0.15, 0.015, 0.0), frustum(0.015, 0.0, 0.05, 0.15)
    write_objs(HERE / "hourglass.obj", "hourglass", [("lower", *lower), ("upper", *upper)])


if __name__ == "__main__":
    main()
