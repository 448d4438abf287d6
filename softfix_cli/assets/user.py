"""User geometry → the URDF PyBullet loads, with every collision mesh made what the user drew.

A body given as `urdf:` or as the short form `mesh:` is rewritten before loading:

- every mesh file name (visual and collision) becomes an absolute path (relative names resolve
  against the URDF's folder, `package://pkg/...` against the nearest ancestor folder named pkg),
  so the rewritten URDF can live anywhere and pictures show the visual meshes as they are;
- every collision mesh follows the body's `collision` spec (`CollisionSpec`): a convex mesh, or
  an OBJ of objects that are each convex, is kept (PyBullet's hulls of them are exact); a
  non-convex one is decomposed into convex pieces that stand at most a limit outside it
  (`decomposition`), kept as PyBullet's single hull ("hull", with a warning when that hull is
  clearly not the mesh), or kept as the exact triangle surface ("concave": fixed obstacles
  only — PyBullet's triangle meshes collide only as static bodies);
- `concave="yes"` written on a `<link>` (where PyBullet ignores it) counts as asking for
  "concave" on that link's collision meshes, and is moved to the `<collision>` elements.

`PreparedBody.hull_links` names the links whose collision shapes are all convex meshes: PyBullet
gives those a hidden collision margin, which `World` takes off every distance it measures.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from ..config import BodySpec
from ..decomposition import decompose, flat_merged
from ..errors import ConfigError, GeometryWarning
from ..meshes import convex_pieces, mesh_shape, solid_mass_properties
from .shapes import OBSTACLE_RGBA
from .urdf import Link, Shape, robot_xml
from .urdf_values import check_urdf_values

#: A hull asked for explicitly whose volume exceeds the mesh's by more than this factor is warned
#: about: the body the planner sees is then clearly not the one the user drew.
HULL_WARNING_RATIO = 1.1
COLLISION_MESH_SUFFIXES = (".obj", ".stl")


@dataclass(frozen=True)
class PreparedBody:
    """The URDF text to load, the names of its links whose collision shapes are all convex
    meshes (they carry PyBullet's convex margin) and the user's files it was made from."""

    urdf: str
    hull_links: frozenset[str]
    sources: tuple[Path, ...]


def prepare_body(spec: BodySpec, key: str, fixed: bool) -> PreparedBody:
    """The URDF of a user body (`spec.urdf` or `spec.mesh`) ready to load; `key` names the body in
    messages (e.g. 'obstacles[0]'), `fixed` says whether it is a fixed obstacle."""
    if spec.mesh is not None:
        source = spec.mesh
        text, folder = mesh_urdf(spec, fixed), Path(spec.mesh).parent
    elif spec.urdf is not None:
        source = spec.urdf
        folder = Path(spec.urdf).parent
        text = Path(spec.urdf).read_text(errors="replace")
    else:
        raise ValueError(f"{key}: prepare_body needs a body given as 'urdf' or 'mesh'")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ConfigError(f"{key}: {source} is not valid URDF XML ({exc})") from None
    check_urdf_values(root, f"{key}: {source}")
    hull_links = set()
    sources = [Path(source)]
    for link in root.iter("link"):
        for element in link.iter("collision"):
            mesh = element.find("geometry/mesh")
            if mesh is not None:
                sources.append(resolve_mesh(mesh.get("filename", ""), folder, key))
        kinds = {_prepare_collision(c, link, spec, key, fixed, folder) for c in link.iter("collision")}
        for visual in link.iter("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is not None:
                mesh.set("filename", str(resolve_mesh(mesh.get("filename", ""), folder, key)))
        link.attrib.pop("concave", None)
        if kinds == {"hull"}:
            hull_links.add(link.get("name", ""))
    return PreparedBody(urdf=ET.tostring(root, encoding="unicode"), hull_links=frozenset(hull_links),
                        sources=tuple(dict.fromkeys(sources)))  # fmt: skip


def _prepare_collision(
    element: ET.Element, link: ET.Element, spec: BodySpec, key: str, fixed: bool, folder: Path
) -> str:
    """Rewrite one `<collision>` element in place; returns its kind: 'primitive', 'hull' (convex
    meshes, decomposed or not) or 'concave' (an exact triangle surface)."""
    mesh = element.find("geometry/mesh")
    if mesh is None:
        return "primitive"
    where = f"{key}: link '{link.get('name', '')}'"
    path = resolve_mesh(mesh.get("filename", ""), folder, key)
    if path.suffix.lower() not in COLLISION_MESH_SUFFIXES:
        raise ConfigError(f"{where}: collision mesh {path.name}: PyBullet collides OBJ and STL meshes only")
    mesh.set("filename", str(path))
    mode = spec.collision.mode
    if element.get("concave") == "yes" or link.get("concave") == "yes":
        mode = "concave"
    if mode == "concave":
        if not fixed:
            raise ConfigError(
                f"{where}: {path.name} asks for an exact (concave) triangle mesh, which PyBullet collides "
                "only for fixed obstacles; use collision: {mode: decompose} for the object"
            )
        element.set("concave", "yes")
        mesh.set("filename", str(flat_merged(path)))  # the same surface, quicker to check
        return "concave"
    scale = _scale(mesh, where)
    shape = mesh_shape(path, scale)
    if shape.convex or convex_pieces(path):  # (already convex pieces: used as drawn, not decomposed)
        return "hull"
    if mode == "hull":
        if not shape.closed:
            warnings.warn(f"{where}: {path.name} is not a closed surface; its convex hull (collision: "
                          "hull) may be far from the shape drawn", GeometryWarning, stacklevel=2)  # fmt: skip
        elif shape.hull_ratio > HULL_WARNING_RATIO:
            warnings.warn(
                f"{where}: the convex hull of {path.name} (collision: hull) is {shape.hull_ratio:.2f} x the "
                "mesh's volume: the planner sees a body that fills its holes and hollows",
                GeometryWarning, stacklevel=2,
            )  # fmt: skip
        return "hull"
    pieces = decompose(path, spec.collision, max(abs(v) for v in scale))
    mesh.set("filename", str(pieces.path))
    return "hull"


def _scale(mesh: ET.Element, where: str) -> tuple[float, float, float]:
    """A `<mesh scale="...">` attribute as three factors (default 1)."""
    raw = mesh.get("scale", "1 1 1").split()
    try:
        values = [float(v) for v in raw]
    except ValueError:
        values = []
    if len(values) == 1:
        values *= 3
    if len(values) != 3 or not all(math.isfinite(v) and v > 0 for v in values):
        raise ConfigError(f"{where}: mesh scale {' '.join(raw)!r}: expected one or three factors > 0")
    return (values[0], values[1], values[2])


def resolve_mesh(name: str, folder: Path, key: str) -> Path:
    """The absolute path of a URDF mesh file name (relative, absolute, file:// or package://)."""
    if not name:
        raise ConfigError(f"{key}: a <mesh> element without a filename")
    if name.startswith("file://"):
        name = name[len("file://") :]
    if name.startswith("package://"):
        package, _, rest = name[len("package://") :].partition("/")
        for ancestor in [folder, *folder.parents]:
            if ancestor.name == package and (ancestor / rest).is_file():
                return (ancestor / rest).resolve()
        raise ConfigError(f"{key}: mesh {name}: no folder named '{package}' above {folder} holds {rest}")
    path = Path(name)
    path = path if path.is_absolute() else (folder / path)
    if not path.is_file():
        raise ConfigError(f"{key}: mesh file not found: {path.resolve()}")
    return path.resolve()


def mesh_urdf(spec: BodySpec, fixed: bool) -> str:
    """A one-link URDF for the `mesh:` short form. The object's link weighs `spec.mass` kg spread
    uniformly over the mesh's volume (its centre of mass and the diagonal of its inertia tensor in
    the mesh's axes — PyBullet reads no products of inertia); a fixed obstacle gets unit mass."""
    if spec.mesh is None:
        raise ValueError("mesh_urdf needs a body given as 'mesh'")
    shape = Shape("mesh", filename=spec.mesh, size=spec.scale)
    name = re.sub(r"[^A-Za-z0-9_]", "_", Path(spec.mesh).stem) or "mesh"
    if fixed:
        return robot_xml(name, [Link(name, 1.0, (1.0, 1.0, 1.0), shapes=(shape,), rgba=OBSTACLE_RGBA)])
    if spec.mass is None:
        raise ConfigError(f"{spec.mesh}: an object given as 'mesh' needs a mass (kg)")
    com, inertia = solid_mass_properties(spec.mesh, spec.scale, float(spec.mass))
    diagonal = (float(inertia[0, 0]), float(inertia[1, 1]), float(inertia[2, 2]))
    return robot_xml(name, [Link(name, float(spec.mass), diagonal, com=tuple(com), shapes=(shape,))])
