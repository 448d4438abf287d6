"""The numbers of a user's URDF, checked before PyBullet reads them.

PyBullet's URDF parser takes a negative box size, a negative capsule radius, a NaN origin, a zero
joint axis, a negative inertia or a joint limit with lower > upper without a word (and reads text
where a number belongs as 0). Each of these makes a body the planner would analyse without it
meaning anything, so every such value is refused here with the file, the link or joint, the
element and the attribute named.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from ..errors import ConfigError

#: Lengths (m) beyond this are not a manipulated object or its fixture.
MAX_LENGTH = 1e3

#: Attributes that hold lengths (m) per geometry element: how many numbers, all > 0.
GEOMETRY = {
    "box": {"size": 3},
    "sphere": {"radius": 1},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
}
INERTIA_DIAGONAL = ("ixx", "iyy", "izz")
INERTIA_PRODUCTS = ("ixy", "ixz", "iyz")


def _numbers(text: str | None, count: int, where: str, what: str) -> list[float]:
    """`count` finite numbers from an attribute's text; ConfigError naming `where` otherwise."""
    parts = (text or "").split()
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        wanted = "a finite number" if count == 1 else f"{count} finite numbers"
        raise ConfigError(f"{where}: {what} = {text!r}: expected {wanted}")
    return values


def _owner(element: ET.Element, parents: dict[ET.Element, ET.Element]) -> str:
    """'link NAME' or 'joint NAME' of the nearest enclosing link or joint."""
    node: ET.Element | None = element
    while node is not None and node.tag not in ("link", "joint"):
        node = parents.get(node)
    return f"{node.tag} '{node.get('name', '')}'" if node is not None else "robot"


def _is_revolute(joint: ET.Element | None) -> bool:
    return joint is not None and joint.tag == "joint" and joint.get("type") == "revolute"


def check_urdf_values(root: ET.Element, source: str) -> None:
    """ConfigError unless every origin, geometry size, joint axis, mass, inertia and revolute
    joint limit in the URDF tree `root` is a finite number in range; `source` names the file."""
    parents = {child: parent for parent in root.iter() for child in parent}
    for element in root.iter():
        where = f"{source}: {_owner(element, parents)} <{element.tag}>"
        tag = element.tag
        if tag == "origin":
            for name in ("xyz", "rpy"):
                if name in element.attrib:
                    values = _numbers(element.get(name), 3, where, name)
                    if name == "xyz" and max(abs(v) for v in values) > MAX_LENGTH:
                        raise ConfigError(f"{where}: xyz = {element.get(name)!r}: beyond {MAX_LENGTH:g} m")
        elif tag in GEOMETRY:
            for name, count in GEOMETRY[tag].items():
                values = _numbers(element.get(name), count, where, name)
                if not all(0 < v <= MAX_LENGTH for v in values):
                    why = f"must be > 0 and <= {MAX_LENGTH:g} m"
                    raise ConfigError(f"{where}: {name} = {element.get(name)!r}: {why}")
        elif tag == "axis":
            values = _numbers(element.get("xyz", "1 0 0"), 3, where, "xyz")
            if math.hypot(*values) == 0:
                raise ConfigError(f"{where}: xyz = {element.get('xyz')!r}: a joint axis must not be zero")
        elif tag == "mass":
            _numbers(element.get("value"), 1, where, "value")
        elif tag == "inertia":
            for name in INERTIA_DIAGONAL + INERTIA_PRODUCTS:
                (value,) = _numbers(element.get(name, "0"), 1, where, name)
                if name in INERTIA_DIAGONAL and value <= 0:
                    raise ConfigError(f"{where}: {name} = {element.get(name)!r}: must be > 0 kg·m²")
        elif tag == "limit" and _is_revolute(parents.get(element)):
            given = [n for n in ("lower", "upper") if n in element.attrib]
            bounds = [_numbers(element.get(n), 1, where, n)[0] for n in given]
            if len(bounds) == 2 and bounds[0] > bounds[1]:
                lower, upper = element.get("lower"), element.get("upper")
                raise ConfigError(f"{where}: lower = {lower} rad is above upper = {upper} rad")
