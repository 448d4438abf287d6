"""A user's URDF checked before PyBullet reads it: read as PyBullet reads it, and judged only by
what the body's role uses.

PyBullet's parser takes a negative box size, a NaN origin or text where a number belongs (read
as 0) without a word, and crashes on a joint loop; each of these would make a body the planner
analyses without it meaning anything, so they are refused here, with the body's role, the file,
the link or joint, the element and the attribute named, and what would make the value valid.
What PyBullet itself accepts and uses in a sensible way is accepted:

- **Read as PyBullet reads, judged where it matters.** Only the URDF elements PyBullet reads are
  looked at: `<link>` and `<joint>` under `<robot>`, and in them `<inertial>`, `<collision>`,
  `<origin>`, `<axis>`, `<limit>`. Everything else (`<visual>`, `<contact>`, `inertia_scaling`,
  `<material>`, `<gazebo>`, `<transmission>` …) is ignored as far as the analysis goes. For the
  object every link and joint matters (each link's mass is in the energy); for an obstacle only
  its collision shapes and the joints that place them (`colliding_links`): a sensor frame's
  leftover `$(optenv …)` in a robot file is not looked at. A vector
  attribute holds at least three numbers, of which PyBullet uses the first three; a word that
  starts with a number is read as that number (`0.07,` as 0.07); a mesh `scale` may be one
  number (PyBullet scales uniformly). Text where a number belongs, which PyBullet silently reads
  as 0, is refused.
- **Structure (every role):** one root link, every joint naming existing parent and child links,
  no link the child of two joints and no loop — PyBullet crashes on two root links (exit 139)
  and refuses a loop only with "Cannot load URDF file".
- **Geometry (every role):** collision sizes (box edges, radii, lengths) finite and ≥ 0 m (a zero
  size is a degenerate shape PyBullet handles; a negative one turns the shape inside out), at
  most `MAX_LENGTH[role]`; mesh scale factors finite and non-zero (a negative factor mirrors).
  Origins finite, within `MAX_LENGTH[role]`.
- **Joint types:** the object's joints are revolute, continuous or fixed (softfix's model: torsion
  springs at revolute joints); a floating joint, which PyBullet silently loads as fixed, is refused
  for the object and warned about for an obstacle; an obstacle may have any type PyBullet reads.
- **Joints:** an axis is checked (finite, non-zero) only where the joint type uses one
  (revolute, continuous, prismatic, planar), never on a fixed or floating joint. Limits
  (lower ≤ upper) only for the object, whose joint limits bound the search space; for an
  obstacle PyBullet reads lower > upper as "no limit".
- **Mass and inertia** (the object's only). softfix loads URDFs as PyBullet does by default: each
  link's inertia is computed from its collision shapes and its mass, and the file's `<inertia>`
  is not used (`URDF_USE_INERTIA_FROM_FILE` is not set). For the **object** (it moves and has
  energy) every link's mass must be > 0 kg and at most 10⁴ kg (checked by the world on the loaded
  body) and the file's inertia entries finite, with a diagonal ≥ 0. For an **obstacle** any
  mass and inertia is accepted: mass 0 with a zero (or no) inertia is how URDF marks a fixed
  body (PyBullet's own `plane.urdf`, `tray/traybox.urdf`). What a scripted obstacle's motion
  needs (a mass > 0 on every link a scripted joint moves) is checked by the world after loading.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
from typing import Literal

from ...errors import ConfigError, GeometryWarning

Role = Literal["object", "obstacle"]

#: Lengths (m) beyond these are not a manipulated object, or not a fixture in a robot's reach.
MAX_LENGTH: dict[str, float] = {"object": 1e3, "obstacle": 1e5}

#: Attributes that hold lengths (m) per geometry element, and how many numbers each holds.
GEOMETRY = {
    "box": {"size": 3},
    "sphere": {"radius": 1},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
}
INERTIA_DIAGONAL = ("ixx", "iyy", "izz")
INERTIA_PRODUCTS = ("ixy", "ixz", "iyz")
#: Joint types whose `<axis>` PyBullet uses, and those whose `<limit>` bounds the object's joints.
AXIS_JOINTS = ("revolute", "continuous", "prismatic", "planar")
LIMITED_JOINTS = ("revolute", "prismatic")
#: The joint types PyBullet reads ("spherical" is PyBullet's own), and those the object may have.
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical")
OBJECT_JOINTS = ("revolute", "continuous", "fixed")


#: The number at the start of a word, as PyBullet's parser reads it (`0.07,` is 0.07).
_LEADING_NUMBER = re.compile(r"^[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def _number(word: str) -> float | None:
    """A word of an attribute read as PyBullet reads it: the number it starts with (trailing text
    such as a comma is dropped), or None when it does not start with a number (PyBullet would read
    0 without a word)."""
    match = _LEADING_NUMBER.match(word)
    return float(match.group(0)) if match else None


def _numbers(text: str | None, count: int, where: str, what: str, at_least: bool = False) -> list[float]:
    """The numbers of an attribute's text: exactly `count` finite ones (or, `at_least`, the first
    `count` of that many or more, as PyBullet reads a vector); ConfigError naming `where`."""
    parsed = [_number(p) for p in (text or "").split()]
    values = [v for v in parsed if v is not None] if None not in parsed else []
    enough = len(values) >= count if at_least else len(values) == count
    if not enough or not all(math.isfinite(v) for v in values):
        wanted = "a finite number" if count == 1 else f"{count} finite numbers"
        hint = (
            " (an unexpanded xacro expression: give softfix the .xacro file)" if "$(" in (text or "") else ""
        )
        raise ConfigError(f"{where}: {what} = {text!r}: expected {wanted}{hint}")
    return values[:count]


def body_name(key: str, role: Role) -> str:
    """How messages name a body: its scene key, with its role where the key does not say it
    ('object', 'obstacles[0] (obstacle)')."""
    return key if key == role else f"{key} ({role})"


class _Checker:
    """The checks of one URDF document for one role; `source` names the body and its file."""

    def __init__(self, source: str, role: Role) -> None:
        self.source = source
        self.role = role
        self.max_length = MAX_LENGTH[role]

    def where(self, owner: str, element: ET.Element) -> str:
        return f"{self.source}: {owner} <{element.tag}>"

    def origin(self, element: ET.Element | None, owner: str) -> None:
        if element is None:
            return
        where = self.where(owner, element)
        for name in ("xyz", "rpy"):
            if name in element.attrib:
                values = _numbers(element.get(name), 3, where, name, at_least=True)
                if name == "xyz" and max(abs(v) for v in values) > self.max_length:
                    why = f"beyond {self.max_length:g} m (the largest offset accepted for an {self.role})"
                    raise ConfigError(f"{where}: xyz = {element.get(name)!r}: {why}")

    def geometry(self, geometry: ET.Element | None, owner: str) -> None:
        if geometry is None:
            return
        for shape in geometry:
            where = self.where(owner, shape)
            if shape.tag in GEOMETRY:
                for name, count in GEOMETRY[shape.tag].items():
                    values = _numbers(shape.get(name), count, where, name, at_least=count > 1)
                    if not all(0 <= v <= self.max_length for v in values):
                        why = (
                            f"must be >= 0 and <= {self.max_length:g} m (a negative size turns it inside out)"
                        )
                        raise ConfigError(f"{where}: {name} = {shape.get(name)!r}: {why}")
            elif shape.tag == "mesh" and "scale" in shape.attrib:
                raw = shape.get("scale")
                one = len((raw or "").split()) == 1
                values = _numbers(raw, 1 if one else 3, where, "scale", at_least=not one)
                if not all(v != 0 for v in values):
                    raise ConfigError(
                        f"{where}: scale = {raw!r}: expected non-zero factors (one, or one per axis)"
                    )

    def inertial(self, inertial: ET.Element, owner: str) -> None:
        self.origin(inertial.find("origin"), owner)
        mass = inertial.find("mass")
        if mass is not None:  # (the object's loaded masses are range-checked by the world)
            _numbers(mass.get("value"), 1, self.where(owner, mass), "value")
        inertia = inertial.find("inertia")
        if inertia is not None:
            where = self.where(owner, inertia)
            for name in INERTIA_DIAGONAL + INERTIA_PRODUCTS:
                (value,) = _numbers(inertia.get(name, "0"), 1, where, name)
                if self.role == "object" and name in INERTIA_DIAGONAL and value < 0:
                    why = (
                        "must be >= 0 kg·m² (PyBullet computes the inertia it uses from the collision shapes)"
                    )
                    raise ConfigError(f"{where}: {name} = {inertia.get(name)!r}: {why}")

    def joint(self, joint: ET.Element) -> None:
        kind = joint.get("type", "")
        owner = f"joint '{joint.get('name', '')}'"
        if kind not in JOINT_TYPES:
            raise ConfigError(
                f"{self.source}: {owner}: type = {kind!r}: expected one of {', '.join(JOINT_TYPES)}"
            )
        if self.role == "object" and kind not in OBJECT_JOINTS:
            why = "PyBullet would load it as a fixed joint without a word, " if kind == "floating" else ""
            raise ConfigError(
                f"{self.source}: {owner} is {kind}: {why}softfix's object is a tree of rigid links joined by "
                f"{', '.join(OBJECT_JOINTS)} joints (torsion springs at the revolute ones); use one of those"
            )
        if kind == "floating":
            warnings.warn(f"{self.source}: {owner} is floating: PyBullet loads it as fixed, and so does "
                          "softfix", GeometryWarning, stacklevel=2)  # fmt: skip
        self.origin(joint.find("origin"), owner)
        axis = joint.find("axis")
        if axis is not None and kind in AXIS_JOINTS:
            where = self.where(owner, axis)
            values = _numbers(axis.get("xyz", "1 0 0"), 3, where, "xyz", at_least=True)
            if math.hypot(*values) == 0:
                why = f"a {kind} joint's axis must not be zero"
                raise ConfigError(f"{where}: xyz = {axis.get('xyz')!r}: {why}")
        limit = joint.find("limit")
        if limit is not None and kind in LIMITED_JOINTS and self.role == "object":
            where = self.where(owner, limit)
            given = [n for n in ("lower", "upper") if n in limit.attrib]
            bounds = [_numbers(limit.get(n), 1, where, n)[0] for n in given]
            if len(bounds) == 2 and bounds[0] > bounds[1]:
                unit = "rad" if kind == "revolute" else "m"
                lower, upper = limit.get("lower"), limit.get("upper")
                raise ConfigError(f"{where}: lower = {lower} {unit} is above upper = {upper} {unit}")


def check_tree(root: ET.Element, source: str) -> None:
    """ConfigError unless the links and joints of `root` form one tree: unique link names, every
    joint's parent and child an existing link, no link the child of two joints, one root link
    (no loop). PyBullet crashes on some of these rather than refusing them."""
    links = [link.get("name", "") for link in root.findall("link")]
    if not links:
        raise ConfigError(f"{source}: the URDF has no <link>")
    seen: set[str] = set()
    for name in links:
        if name in seen:
            raise ConfigError(f"{source}: link '{name}' is defined twice (link names must be unique)")
        seen.add(name)
    parent_of: dict[str, str] = {}
    for joint in root.findall("joint"):
        name = joint.get("name", "")
        ends = {}
        for end in ("parent", "child"):
            element = joint.find(end)
            ends[end] = element.get("link", "") if element is not None else ""
            if ends[end] not in seen:
                raise ConfigError(
                    f"{source}: joint '{name}' <{end}> names link '{ends[end]}', which the URDF lacks"
                )
        child = ends["child"]
        if child in parent_of:
            raise ConfigError(
                f"{source}: link '{child}' is the child of two joints (a loop); URDF describes trees only"
            )
        parent_of[child] = ends["parent"]
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        which = ", ".join(f"'{r}'" for r in roots) or "none (every link hangs from another: a loop)"
        raise ConfigError(
            f"{source}: a URDF needs exactly one root link (one without a parent joint); found {which}"
        )


def colliding_links(root: ET.Element) -> set[str]:
    """The names of the links that carry a `<collision>` element or hang (through joints) above one
    that does: the links whose frames place collision geometry."""
    below: dict[str, list[str]] = {}
    for joint in root.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is not None and child is not None:
            below.setdefault(parent.get("link", ""), []).append(child.get("link", ""))
    own = {link.get("name", "") for link in root.findall("link") if link.find("collision") is not None}

    def collides(name: str, seen: frozenset[str]) -> bool:
        return name in own or any(collides(c, seen | {name}) for c in below.get(name, []) if c not in seen)

    return {
        link.get("name", "") for link in root.findall("link") if collides(link.get("name", ""), frozenset())
    }


def check_urdf_values(root: ET.Element, source: str, role: Role) -> None:
    """ConfigError unless the URDF tree `root` is one tree of links whose values make sense for a
    body of `role` ("object" or "obstacle"; see the module docstring for what each role checks);
    `source` names the body and its file in messages (`body_name(key, role): file`)."""
    check_tree(root, source)
    checker = _Checker(source, role)
    matters = colliding_links(root)
    for link in root.findall("link"):
        owner = f"link '{link.get('name', '')}'"
        if role == "object":
            for inertial in link.findall("inertial"):
                checker.inertial(inertial, owner)
        for element in link.findall("collision"):
            checker.origin(element.find("origin"), owner)
            checker.geometry(element.find("geometry"), owner)
    for joint in root.findall("joint"):
        child = joint.find("child")
        if role == "object" or (child is not None and child.get("link", "") in matters):
            checker.joint(joint)
