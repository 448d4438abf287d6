"""Triangle meshes of user geometry (OBJ, STL): volume, convex hulls, solid mass properties.

trimesh reads the files and computes volumes, convex hulls and inertia tensors (reliable
code for a job that is easy to get subtly wrong by hand). What PyBullet makes of a mesh is
mirrored here: a collision mesh becomes the convex hull of each object of an OBJ file (one
hull for an STL), so `mesh_shape` compares the volume of those hulls with the volume the
mesh's surface encloses. All lengths in m, volumes in m³, masses in kg.

Distances to a mesh's solid and the bulge of convex pieces are in `mesh_distance`; the exact
merging of flat regions (for triangle-mesh obstacles) in `mesh_flat_regions`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:
    import trimesh

#: A mesh whose hulls exceed its own volume by at most this factor counts as convex.
CONVEX_RATIO = 1.02
#: Meshes with more triangles than this get a notice before softfix reads them: reading and
#: checking one took 17 s here for 1.3 million triangles, decomposing it minutes more.
LARGE_MESH_TRIANGLES = 200_000
SECONDS_PER_MILLION = 13.0

log = logging.getLogger("softfix")
_noticed: set[Path] = set()


def triangle_count(path: str | Path) -> int:
    """How many triangles a mesh file holds, counted without parsing it: a binary STL's header
    count, an ASCII STL's facets, an OBJ's faces (a polygon counted as one)."""
    data = Path(path).read_bytes()
    if Path(path).suffix.lower() == ".stl":
        if not data[:5].lower().startswith(b"solid") or b"facet" not in data[:1000]:
            return int.from_bytes(data[80:84], "little") if len(data) >= 84 else 0
        return data.count(b"facet normal")
    return data.count(b"\nf ") + int(data.startswith(b"f "))


def notice_large(path: str | Path) -> None:
    """Say (once per file and process) that a large mesh will take a while, before the work."""
    resolved = Path(path).resolve()
    if resolved in _noticed:
        return
    _noticed.add(resolved)
    count = triangle_count(resolved)
    if count > LARGE_MESH_TRIANGLES:
        log.warning(
            "%s has %s triangles: reading and checking it takes about %.0f s here, decomposing it longer "
            "(a copy simplified to under %s triangles, e.g. in MeshLab or Blender, is as good for collision "
            "and quicker)",
            resolved.name, f"{count:,}", count / 1e6 * SECONDS_PER_MILLION, f"{LARGE_MESH_TRIANGLES:,}",
        )  # fmt: skip


@dataclass(frozen=True)
class MeshShape:
    """A collision mesh as PyBullet sees it: `volume` enclosed by its surface (nan if the surface
    is not closed), `hull_volume` of the convex hulls PyBullet builds (one per OBJ object), and
    `parts`, the number of those hulls."""

    volume: float
    hull_volume: float
    parts: int

    @property
    def closed(self) -> bool:
        return math.isfinite(self.volume)

    @property
    def hull_ratio(self) -> float:
        """How many times the mesh's own volume its hulls fill (nan for an open surface)."""
        return self.hull_volume / self.volume if self.closed and self.volume > 0 else math.nan

    @property
    def convex(self) -> bool:
        """True when the hulls are the mesh: a closed surface that they fill to `CONVEX_RATIO`."""
        return self.closed and self.hull_ratio <= CONVEX_RATIO


def read_mesh(path: str | Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> trimesh.Trimesh:
    """All triangles of an OBJ or STL file as one `trimesh.Trimesh`, scaled per axis; ConfigError
    if the file holds no triangles or cannot be read."""
    import trimesh  # (imported on first use: a second to import, and only mesh scenes need it)

    notice_large(path)
    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise ConfigError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ConfigError(f"{path}: the file holds no triangles")
    # Vertices at one place are one vertex, whatever texture coordinates or normals they carry: a
    # textured export repeats each corner once per face (pybullet_data's cube.obj, Franka's
    # collision meshes), and without this the closed, convex surface reads as an open one.
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.apply_transform(np.diag([*scale, 1.0]))
    return mesh


def _obj_groups(path: str | Path) -> tuple[np.ndarray, list[list[list[int]]]]:
    """An OBJ file's vertices (V, 3) and, per object (`o`/`g` group with faces), its faces as
    lists of 0-based vertex indices."""
    vertices: list[list[float]] = []
    groups: list[list[list[int]]] = [[]]
    for line in Path(path).read_text(errors="replace").splitlines():
        head, _, rest = line.strip().partition(" ")
        if head == "v":
            vertices.append([float(v) for v in rest.split()[:3]])
        elif head in ("o", "g"):
            if groups[-1]:
                groups.append([])
        elif head == "f":
            face = []
            for item in rest.split():
                k = int(item.split("/")[0])
                face.append(k - 1 if k > 0 else len(vertices) + k)
            groups[-1].append(face)
    return np.asarray(vertices, dtype=float).reshape(-1, 3), [g for g in groups if g]


def obj_objects(path: str | Path) -> list[np.ndarray]:
    """The vertices used by each object (`o`/`g` group with faces) of an OBJ file, in file units."""
    points, groups = _obj_groups(path)
    return [points[sorted({k for face in g for k in face})] for g in groups]


def convex_pieces(path: str | Path) -> bool:
    """True for an OBJ file of two or more objects that are each convex — every vertex and the
    centroid of every face of an object on the boundary of its convex hull (to 1e-4 of the
    object's size): a decomposition made elsewhere (V-HACD's output, a CAD export of convex
    parts), which PyBullet collides as the union of those hulls, exactly as drawn."""
    if Path(path).suffix.lower() != ".obj":
        return False
    from scipy.spatial import ConvexHull

    points, groups = _obj_groups(path)
    if len(groups) < 2:
        return False
    for faces in groups:
        used = points[sorted({k for face in faces for k in face})]
        size = float(np.ptp(used, axis=0).max()) if len(used) else 0.0
        try:
            planes = ConvexHull(used).equations  # rows (n, d): n · x + d <= 0 inside
        except Exception:  # a flat or degenerate piece: its hull is what it is
            continue
        centroids = np.array([points[face].mean(axis=0) for face in faces])
        probes = np.concatenate([used, centroids])
        height = (probes @ planes[:, :3].T + planes[:, 3]).max(axis=1)  # 0 on the boundary, < 0 inside
        if height.min() < -1e-4 * size:
            return False
    return True


def hull_volume(points: np.ndarray) -> float:
    """Volume (m³) of the convex hull of points (N, 3); 0 for flat or degenerate sets."""
    if len(points) < 4:
        return 0.0
    import trimesh

    try:
        return float(trimesh.convex.convex_hull(points).volume)
    except Exception:  # qhull refuses coplanar points: a flat hull has no volume
        return 0.0


def mesh_shape(path: str | Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> MeshShape:
    """The volume of a mesh and of the convex hulls PyBullet makes of it (see `MeshShape`)."""
    mesh = read_mesh(path, scale)
    volume = float(abs(mesh.volume)) if mesh.is_watertight else math.nan
    if Path(path).suffix.lower() == ".obj":
        parts = [p * np.asarray(scale) for p in obj_objects(path)]
    else:
        parts = [mesh.vertices]
    return MeshShape(volume=volume, hull_volume=sum(hull_volume(p) for p in parts), parts=len(parts))


def solid_mass_properties(
    path: str | Path, scale: tuple[float, float, float], mass: float
) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass (3,) in the mesh's frame (m) and the inertia tensor (3, 3) about it (kg·m²)
    of a solid of uniform density and total `mass` (kg) bounded by a closed mesh."""
    mesh = read_mesh(path, scale)
    if not mesh.is_watertight or abs(mesh.volume) <= 0:
        raise ConfigError(
            f"{path}: the mesh is not a closed surface, so its volume, centre of mass and inertia are "
            "undefined; give the body as a URDF with an <inertial> element instead"
        )
    if mesh.volume < 0:
        mesh.invert()  # inward-facing triangles: the same solid
    density = mass / float(mesh.volume)
    return np.asarray(mesh.center_mass, dtype=float), np.asarray(mesh.moment_inertia, dtype=float) * density
