"""A small URDF writer for bodies built from primitive shapes (capsules, spheres, boxes).

Primitives keep collision checks exact and fast: PyBullet adds a hidden ~1 mm margin to convex
meshes but not to primitives (see the project README, "Collision checking").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr


@dataclass(frozen=True)
class Shape:
    """One collision/visual primitive placed at `xyz` (m) with fixed-axis `rpy` (rad) in its link.

    `kind` is "capsule" (radius, length of the cylindrical part along local z), "sphere" (radius),
    "box" (size: full edge lengths in m) or "mesh" (a mesh file `filename`, scaled by `size`).
    """

    kind: str
    radius: float = 0.0
    length: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    filename: str = ""

    def geometry_xml(self) -> str:
        if self.kind == "mesh":
            scale = "{:.9g} {:.9g} {:.9g}".format(*self.size)
            return f'<mesh filename={quoteattr(self.filename)} scale="{scale}"/>'
        if self.kind == "capsule":
            return f'<capsule radius="{self.radius:.9g}" length="{self.length:.9g}"/>'
        if self.kind == "sphere":
            return f'<sphere radius="{self.radius:.9g}"/>'
        if self.kind == "box":
            return '<box size="{:.9g} {:.9g} {:.9g}"/>'.format(*self.size)
        raise ValueError(f"unknown shape kind {self.kind!r}")

    def origin_xml(self) -> str:
        return '<origin xyz="{:.9g} {:.9g} {:.9g}" rpy="{:.9g} {:.9g} {:.9g}"/>'.format(*self.xyz, *self.rpy)


@dataclass(frozen=True)
class Link:
    """A URDF link: `mass` in kg, principal `inertia` (Ixx, Iyy, Izz) in kg·m² about the centre of
    mass at `com` (m, in the link frame), and its shapes."""

    name: str
    mass: float
    inertia: tuple[float, float, float]
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    shapes: tuple[Shape, ...] = field(default_factory=tuple)
    rgba: tuple[float, float, float, float] = (0.8, 0.6, 0.2, 1.0)

    def xml(self) -> str:
        ixx, iyy, izz = self.inertia
        parts = [
            f'<link name="{self.name}">',
            "<inertial>",
            '<origin xyz="{:.9g} {:.9g} {:.9g}" rpy="0 0 0"/>'.format(*self.com),
            f'<mass value="{self.mass:.9g}"/>',
            f'<inertia ixx="{ixx:.9g}" iyy="{iyy:.9g}" izz="{izz:.9g}" ixy="0" ixz="0" iyz="0"/>',
            "</inertial>",
        ]
        color = "{:.3g} {:.3g} {:.3g} {:.3g}".format(*self.rgba)
        for s in self.shapes:
            parts.append(
                f"<visual>{s.origin_xml()}<geometry>{s.geometry_xml()}</geometry>"
                f'<material name="c"><color rgba="{color}"/></material></visual>'
            )
            parts.append(f"<collision>{s.origin_xml()}<geometry>{s.geometry_xml()}</geometry></collision>")
        parts.append("</link>")
        return "\n".join(parts)


@dataclass(frozen=True)
class Joint:
    """A revolute joint about `axis` at `xyz` (m) in the parent link frame, limited to
    [`lower`, `limit`] rad (`lower` defaults to −`limit`)."""

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 1.0, 0.0)
    limit: float = 0.5
    lower: float | None = None

    def xml(self) -> str:
        return "\n".join(
            [
                f'<joint name="{self.name}" type="revolute">',
                f'<parent link="{self.parent}"/><child link="{self.child}"/>',
                '<origin xyz="{:.9g} {:.9g} {:.9g}" rpy="0 0 0"/>'.format(*self.xyz),
                '<axis xyz="{:.9g} {:.9g} {:.9g}"/>'.format(*self.axis),
                f'<limit lower="{-self.limit if self.lower is None else self.lower:.9g}" '
                f'upper="{self.limit:.9g}" effort="1000" velocity="100"/>',
                "</joint>",
            ]
        )


def robot_xml(name: str, links: list[Link], joints: Sequence[Joint] = ()) -> str:
    """The URDF document of a robot made of `links` joined by `joints`."""
    body = "\n".join([link.xml() for link in links] + [j.xml() for j in joints])
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}\n</robot>\n'


def rpy_from_axes(x_axis: tuple[float, float, float], y_axis: tuple[float, float, float],
                  z_axis: tuple[float, float, float]) -> tuple[float, float, float]:  # fmt: skip
    """URDF roll, pitch, yaw (rad) of the rotation whose columns are the given unit axes."""
    import math

    r20, r21, r22 = x_axis[2], y_axis[2], z_axis[2]
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    roll = math.atan2(r21, r22)
    yaw = math.atan2(x_axis[1], x_axis[0])
    return (roll, pitch, yaw)


def capsule_between(a: tuple[float, float, float], b: tuple[float, float, float], radius: float) -> Shape:
    """A capsule of `radius` whose axis runs from point a to point b (m)."""
    import math

    dx, dy, dz = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    # Local z → direction (dx, dy, dz): pitch about y then yaw about z.
    pitch = math.acos(max(-1.0, min(1.0, dz / length))) if length > 0 else 0.0
    yaw = math.atan2(dy, dx)
    mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2)
    return Shape("capsule", radius=radius, length=length, xyz=mid, rpy=(0.0, pitch, yaw))
