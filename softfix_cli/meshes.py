"""Triangle meshes of user geometry (OBJ, STL): volume, convex hulls, solid mass properties.

trimesh reads the files and computes volumes, convex hulls and inertia tensors (reliable
code for a job that is easy to get subtly wrong by hand). What PyBullet makes of a mesh is
mirrored here: a collision mesh becomes the convex hull of each object of an OBJ file (one
hull for an STL), so `mesh_shape` compares the volume of those hulls with the volume the
mesh's surface encloses. All lengths in m, volumes in m³, masses in kg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import ConfigError

if TYPE_CHECKING:
    import trimesh

#: A mesh whose hulls exceed its own volume by at most this factor counts as convex.
CONVEX_RATIO = 1.02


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

    try:
        mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types for malformed files
        raise ConfigError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ConfigError(f"{path}: the file holds no triangles")
    mesh.apply_transform(np.diag([*scale, 1.0]))
    return mesh


def obj_objects(path: str | Path) -> list[np.ndarray]:
    """The vertices used by each object (`o`/`g` group with faces) of an OBJ file, in file units."""
    vertices: list[list[float]] = []
    groups: list[set[int]] = [set()]
    for line in Path(path).read_text(errors="replace").splitlines():
        head, _, rest = line.strip().partition(" ")
        if head == "v":
            vertices.append([float(v) for v in rest.split()[:3]])
        elif head in ("o", "g"):
            if groups[-1]:
                groups.append(set())
        elif head == "f":
            for item in rest.split():
                k = int(item.split("/")[0])
                groups[-1].add(k - 1 if k > 0 else len(vertices) + k)
    points = np.asarray(vertices, dtype=float).reshape(-1, 3)
    return [points[sorted(g)] for g in groups if g]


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
