"""User geometry → the URDF PyBullet loads, with every collision mesh made what the user drew.

A body given as `urdf:` or as the short form `mesh:` is rewritten before loading:

- every mesh file name (visual and collision) becomes an absolute path, found as PyBullet finds
  it and then in the scene's search folders (`assets.search.find_mesh`), so the rewritten URDF can live
  anywhere and pictures show the visual meshes as they are;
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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, GeometryWarning
from .assets.search import find_mesh
from .assets.shapes import OBSTACLE_RGBA
from .assets.urdf import Link, Shape, robot_xml
from .assets.urdf_values import Role, body_name, check_urdf_values
from .decomposition import decompose, flat_merged
from .mesh_distance import hull_gap
from .meshes import convex_pieces, mesh_shape, solid_mass_properties
from .specs import BodySpec

#: A hull asked for explicitly whose volume exceeds the mesh's by more than this factor is warned
#: about: the body the planner sees is then clearly not the one the user drew.
HULL_WARNING_RATIO = 1.1
COLLISION_MESH_SUFFIXES = (".obj", ".stl")


@dataclass(frozen=True)
class PreparedBody:
    """The URDF text to load, the names of its links whose collision shapes are all convex
    meshes (they carry PyBullet's convex margin), the user's files it was made from, and the
    URDF's `<mimic>` couplings (follower joint → leader joint, multiplier, offset), which PyBullet
    ignores and softfix applies to the joint values a scene sets."""

    urdf: str
    hull_links: frozenset[str]
    sources: tuple[Path, ...]
    mimic: dict[str, tuple[str, float, float]]


def prepare_body(spec: BodySpec, key: str, role: Role, search: Sequence[Path] = ()) -> PreparedBody:
    """The URDF of a user body (`spec.urdf` or `spec.mesh`) ready to load; `key` names the body in
    messages (e.g. 'obstacles[0]'), `role` is "object" or "obstacle" (a fixed-base body), `search`
    the scene's search folders for mesh files (`search.scene_folders`)."""
    fixed = role == "obstacle"
    if spec.mesh is not None:
        source = spec.mesh
        text, folder = mesh_urdf(spec, fixed), Path(spec.mesh).parent
    elif spec.urdf is not None:
        source = spec.urdf
        folder = Path(spec.urdf).parent
        text = urdf_text(spec, key, search)
    else:
        raise ValueError(f"{key}: prepare_body needs a body given as 'urdf' or 'mesh'")
    try:  # (PyBullet's parser takes white space before the XML declaration and a NUL after the end)
        root = ET.fromstring(text.strip().strip("\x00").strip())
    except ET.ParseError as exc:
        raise ConfigError(f"{key}: {source} is not valid URDF XML ({exc})") from None
    if root.tag != "robot":
        raise ConfigError(f"{key}: {source}: the top element is <{root.tag}>, not <robot> (not a URDF)")
    named = f"{body_name(key, role)}: {source}"
    check_urdf_values(root, named, role)
    hull_links = set()
    sources = [Path(source)]
    for link in root.findall("link"):
        where = f"{named}: link '{link.get('name', '')}'"
        for element in link.findall("collision"):
            mesh = element.find("geometry/mesh")
            if mesh is not None:
                sources.append(find_mesh(mesh.get("filename", ""), folder, search, where))
        kinds = {
            _prepare_collision(c, link, spec, key, fixed, folder, search) for c in link.findall("collision")
        }
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is not None:
                mesh.set("filename", str(find_mesh(mesh.get("filename", ""), folder, search, where)))
        link.attrib.pop("concave", None)
        if kinds == {"hull"}:
            hull_links.add(link.get("name", ""))
    return PreparedBody(urdf=ET.tostring(root, encoding="unicode"), hull_links=frozenset(hull_links),
                        sources=tuple(dict.fromkeys(sources)), mimic=mimic_of(root, named))  # fmt: skip


def mimic_of(root: ET.Element, source: str) -> dict[str, tuple[str, float, float]]:
    """The `<mimic joint="…" multiplier="…" offset="…"/>` couplings of a URDF's joints."""
    out = {}
    for joint in root.findall("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and mimic.get("joint"):
            where = f"{source}: joint '{joint.get('name', '')}' <mimic>"
            factors = [_number(mimic.get(name, default), where, name) for name, default in
                       (("multiplier", "1"), ("offset", "0"))]  # fmt: skip
            out[joint.get("name", "")] = (mimic.get("joint", ""), factors[0], factors[1])
    return out


def _number(text: str, where: str, name: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ConfigError(f"{where}: {name} = {text!r}: expected a finite number")
    return value


def urdf_text(spec: BodySpec, key: str, search: Sequence[Path] = ()) -> str:
    """The URDF text of a body given as `urdf:`; a `.xacro` file is expanded with the `xacro`
    package and the body's `xacro_args`, `$(find pkg)` resolving to the nearest folder named
    `pkg` above the file, else `pkg` below one of the scene's search folders (no ROS needed)."""
    if spec.urdf is None:
        raise ValueError(f"{key}: urdf_text needs a body given as 'urdf'")
    path = Path(spec.urdf)
    if path.suffix.lower() != ".xacro":
        return path.read_text(errors="replace")
    import xacro  # (imported on first use: only xacro scenes need it)
    from xacro import substitution_args

    def find(package: str) -> str:
        candidates = [f for f in path.parents if f.name == package] + [f / package for f in search]
        found = next((c for c in candidates if c.is_dir()), None)
        if found is None:
            raise ConfigError(f"{key}: {path}: $(find {package}): no folder named '{package}' above the file "
                              f"or in the search folders ({', '.join(str(f) for f in search)})")  # fmt: skip
        return str(found)

    original = getattr(substitution_args, "_eval_find", None)
    substitution_args._eval_find = find
    try:
        document = xacro.process_file(str(path), mappings=dict(spec.xacro_args))
    except ConfigError:
        raise
    except Exception as exc:  # xacro raises its own and Python's exceptions for a bad file
        message = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"{key}: xacro could not expand {path}: {message}") from None
    finally:
        substitution_args._eval_find = original
    text: str = document.toxml()
    return text


def _prepare_collision(
    element: ET.Element,
    link: ET.Element,
    spec: BodySpec,
    key: str,
    fixed: bool,
    folder: Path,
    search: Sequence[Path] = (),
) -> str:
    """Rewrite one `<collision>` element in place; returns its kind: 'primitive', 'hull' (convex
    meshes, decomposed or not) or 'concave' (an exact triangle surface)."""
    mesh = element.find("geometry/mesh")
    if mesh is None:
        return "primitive"
    where = f"{key}: link '{link.get('name', '')}'"
    path = find_mesh(mesh.get("filename", ""), folder, search, where)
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
    if not shape.closed:
        # An open surface bounds no solid: convex pieces of it are not defined (CoACD spent over
        # 20 min on Franka's open link6.obj and still stood 8 mm out). PyBullet's hull is used.
        gap = 1e3 * hull_gap(path, scale)
        warnings.warn(
            f"{where}: {path.name} is an open surface and not convex, so it bounds no solid to decompose; "
            f"its convex hull is used, which stands up to {gap:.1f} mm off the surface drawn (close the "
            "mesh to have it decomposed, or give collision: {mode: hull} to say you mean the hull)",
            GeometryWarning, stacklevel=2,
        )  # fmt: skip
        return "hull"
    pieces = decompose(path, spec.collision, max(abs(v) for v in scale))
    mesh.set("filename", str(pieces.path))
    return "hull"


def _scale(mesh: ET.Element, where: str) -> tuple[float, float, float]:
    """A `<mesh scale="...">` attribute as three factors, read as PyBullet reads it: one number
    scales uniformly, of three or more the first three are used (default 1; checked non-zero by
    `check_urdf_values`; a negative factor mirrors the mesh)."""
    raw = mesh.get("scale", "1 1 1").split()
    values = [float(v) for v in raw]  # (checked to be numbers before)
    if len(values) == 1:
        values *= 3
    if len(values) < 3 or not all(math.isfinite(v) and v != 0 for v in values):
        raise ConfigError(f"{where}: mesh scale {' '.join(raw)!r}: expected one or three non-zero factors")
    return (values[0], values[1], values[2])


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
