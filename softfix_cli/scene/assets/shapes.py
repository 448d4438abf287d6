"""Built-in procedural bodies, each a function of SI parameters returning URDF text.

Every asset is made of primitives (capsules, spheres, boxes) so that collision checks are exact
and fast. Parameter names carry their units in the docstrings; defaults give the paper's scale.
"""

from __future__ import annotations

import math

from .urdf import Joint, Link, Shape, capsule_between, robot_xml, rpy_from_axes

OBSTACLE_RGBA = (0.55, 0.6, 0.65, 1.0)


def ring(
    major_radius: float = 0.3, tube_radius: float = 0.04, mass: float = 0.102, segments: int = 16
) -> str:
    """A rigid ring (torus) in its local x–y plane, centred on its centre of mass.

    `major_radius` (m) is the centre-line radius, `tube_radius` (m) the tube's, `mass` in kg
    (0.102 kg weighs 1 N at g = 9.81 m/s²). The tube is `segments` capsules along the chords of
    the centre circle, so the hole stays open (one convex hull would fill it).
    """
    n = int(segments)
    if n < 6:
        raise ValueError("segments must be >= 6")
    if not 0 < tube_radius < major_radius:
        raise ValueError("need 0 < tube_radius < major_radius")
    pts = [
        (major_radius * math.cos(2 * math.pi * i / n), major_radius * math.sin(2 * math.pi * i / n), 0.0)
        for i in range(n)
    ]
    shapes = tuple(capsule_between(pts[i], pts[(i + 1) % n], tube_radius) for i in range(n))
    r2, a2 = major_radius**2, tube_radius**2
    inertia = (mass * (r2 / 2 + 5 * a2 / 8), mass * (r2 / 2 + 5 * a2 / 8), mass * (r2 + 3 * a2 / 4))
    return robot_xml("ring", [Link("ring", mass, inertia, shapes=shapes, rgba=(0.85, 0.65, 0.15, 1.0))])


def hook(
    bend_radius: float = 0.15,
    tube_radius: float = 0.03,
    shank_length: float = 1.2,
    tip_length: float = 0.7,
    barb_length: float = 0.06,
    segments: int = 8,
) -> str:
    """A J-shaped fish hook in its local x–z plane, origin at the centre of the bend.

    The shank rises `shank_length` (m) at x = −`bend_radius`; the bend is a half circle of
    `bend_radius` (m) whose lowest point is z = −`bend_radius`; the tip rises `tip_length` (m)
    at x = +`bend_radius` and ends in a barb of `barb_length` (m) pointing down towards the
    shank (0: no barb). All of it is a tube of `tube_radius` (m) built from capsules, the bend
    from `segments` of them.
    """
    n = int(segments)
    if n < 2:
        raise ValueError("segments must be >= 2")
    r = bend_radius
    bend = [
        (r * math.cos(math.pi + math.pi * i / n), 0.0, r * math.sin(math.pi + math.pi * i / n))
        for i in range(n + 1)
    ]
    shapes = [capsule_between((-r, 0.0, shank_length), (-r, 0.0, 0.0), tube_radius)]
    shapes += [capsule_between(bend[i], bend[i + 1], tube_radius) for i in range(n)]
    top = (r, 0.0, tip_length)
    shapes.append(capsule_between((r, 0.0, 0.0), top, tube_radius))
    if barb_length > 0:
        d = barb_length / math.sqrt(2)
        shapes.append(capsule_between(top, (r - d, 0.0, tip_length - d), tube_radius))
    return robot_xml("hook", [Link("hook", 1.0, (1.0, 1.0, 1.0), shapes=tuple(shapes), rgba=OBSTACLE_RGBA)])


def peg_hook(peg_length: float = 0.5, peg_radius: float = 0.02, knob_radius: float = 0.15,
             post_height: float = 1.0) -> str:  # fmt: skip
    """A coat hook: a horizontal peg ending in a spherical knob, on a vertical post.

    The origin is the corner where the peg meets the post. The peg runs `peg_length` m along +x
    to the knob's centre; the knob is a sphere of `knob_radius` m; the post rises `post_height` m
    along +z. Peg and post are tubes of `peg_radius` m.
    """
    if knob_radius < peg_radius:
        raise ValueError("knob_radius must be >= peg_radius")
    shapes = (
        capsule_between((0.0, 0.0, 0.0), (peg_length, 0.0, 0.0), peg_radius),
        capsule_between((0.0, 0.0, 0.0), (0.0, 0.0, post_height), peg_radius),
        Shape("sphere", radius=knob_radius, xyz=(peg_length, 0.0, 0.0)),
    )
    return robot_xml("peg_hook", [Link("peg_hook", 1.0, (1.0, 1.0, 1.0), shapes=shapes, rgba=OBSTACLE_RGBA)])


def starfish(arm_length: float = 0.08, arm_radius: float = 0.012, body_radius: float = 0.025,
             mass: float = 0.1) -> str:  # fmt: skip
    """A rigid starfish: a central sphere of `body_radius` m and five capsule arms in the x–y plane,
    `arm_length` m from the centre to each arm's tip centre, `arm_radius` m thick; the first arm
    points along +x. `mass` in kg; the centre of mass is the centre (the body is symmetric)."""
    shapes = [Shape("sphere", radius=body_radius)]
    for k in range(5):
        a = 2 * math.pi * k / 5
        tip = (arm_length * math.cos(a), arm_length * math.sin(a), 0.0)
        shapes.append(capsule_between((0.0, 0.0, 0.0), tip, arm_radius))
    i_plane = mass * (arm_length**2) / 4
    return robot_xml(
        "starfish", [Link("starfish", mass, (i_plane, i_plane, 2 * i_plane), shapes=tuple(shapes))]
    )


def gripper(
    palm_width: float = 0.2,
    palm_thickness: float = 0.03,
    finger_spread: float = 0.045,
    finger_width: float = 0.05,
    phalanx_length: float = 0.06,
    phalanx_thickness: float = 0.02,
    thumb_width: float | None = None,
    spread_limit: float = 0.6,
) -> str:
    """A three-finger gripper after the Robotiq 3-finger hand, palm up, fingers rising from it.

    The palm is a `palm_width` m square box `palm_thickness` m thick whose top face is at z = 0
    (the origin is the centre of that face). Fingers A and B stand side by side at
    x = +`palm_width`/2 − `phalanx_thickness`, y = ±`finger_spread`; finger C faces them at
    x = −(…), y = 0. Each finger has three phalanges `phalanx_length` m long — boxes
    `finger_width` m wide (finger C: `thumb_width`, default the same) and `phalanx_thickness` m
    thick — and three revolute joints about y, each in [−`spread_limit`, 1.6] rad; positive angles
    curl the finger inward over the palm, negative ones spread it outward. Joint order:
    A1 A2 A3 B1 B2 B3 C1 C2 C3.
    """
    lengths = [phalanx_length] * 3
    t = phalanx_thickness
    edge = palm_width / 2 - t
    links = [Link("palm", 1.0, (0.01, 0.01, 0.01), shapes=(
        Shape("box", size=(palm_width, palm_width, palm_thickness), xyz=(0.0, 0.0, -palm_thickness / 2)),),
        rgba=OBSTACLE_RGBA)]  # fmt: skip
    joints: list[Joint] = []
    for name, x, y, sign, width in (
        ("a", edge, finger_spread, 1.0, finger_width),
        ("b", edge, -finger_spread, 1.0, finger_width),
        ("c", -edge, 0.0, -1.0, finger_width if thumb_width is None else thumb_width),
    ):
        _finger(links, joints, name, (x, y), sign, width, lengths, t, spread_limit)
    return robot_xml("gripper", links, joints)


def _finger(links: list[Link], joints: list[Joint], name: str, root: tuple[float, float], sign: float,
            width: float, lengths: list[float], thickness: float, spread_limit: float) -> None:  # fmt: skip
    """Append a finger rising from the palm at `root` = (x, y) m: phalanges `finger_<name>k`,
    boxes `thickness` m along x, `width` m along y and `lengths[k]` m long, each on a revolute
    joint `joint_<name>k` about y in [−`spread_limit`, 1.6] rad; positive angles curl it towards
    x = 0 (`sign` +1 for a finger at +x, −1 at −x)."""
    parent, origin = "palm", (root[0], root[1], 0.0)
    for k, length in enumerate(lengths):
        child = f"finger_{name}{k + 1}"
        box = Shape("box", size=(thickness, width, length), xyz=(0.0, 0.0, length / 2))
        links.append(Link(child, 0.05, (1e-4, 1e-4, 1e-4), com=(0.0, 0.0, length / 2), shapes=(box,),
                          rgba=OBSTACLE_RGBA))  # fmt: skip
        # Rotating about +y moves +z toward +x; fingers at +x curl toward −x: axis −y there.
        joints.append(Joint(f"joint_{name}{k + 1}", parent, child, xyz=origin, axis=(0.0, -sign, 0.0),
                            limit=1.6, lower=-spread_limit))  # fmt: skip
        parent, origin = child, (0.0, 0.0, length)


def hand(
    palm_length: float = 0.12,
    palm_width: float = 0.16,
    palm_thickness: float = 0.02,
    fingers: int = 4,
    finger_pitch: float = 0.045,
    finger_width: float = 0.016,
    phalanges: int = 3,
    phalanx_length: float = 0.04,
    phalanx_thickness: float = 0.014,
    thumb_width: float = 0.03,
    thumb_phalanges: int = 2,
    thumb_length: float = 0.045,
    spread_limit: float = 0.3,
) -> str:
    """A hand, palm up: a palm with a row of fingers along its +x edge and a thumb facing them.

    The palm is a box `palm_length` m along x, `palm_width` m along y and `palm_thickness` m
    thick whose top face is at z = 0 (the origin is its centre). The `fingers` rise from the +x
    edge at x = `palm_length`/2 − `phalanx_thickness`/2, their centres `finger_pitch` m apart,
    symmetric about y = 0 (an even count leaves a gap of `finger_pitch` − `finger_width` m at
    the middle); each has `phalanges` phalanges `phalanx_length` m long, boxes `finger_width` m
    wide and `phalanx_thickness` m thick. The thumb rises from the −x edge at y = 0,
    `thumb_width` m wide, with `thumb_phalanges` phalanges `thumb_length` m long. Every joint
    turns about y within [−`spread_limit`, 1.6] rad; positive angles curl a finger (or the thumb)
    over the palm. Joint order: finger 1 (at −y) joints 1…, finger 2 …, then the thumb's.
    """
    n = int(fingers)
    span = (n - 1) * finger_pitch + finger_width
    if span > palm_width or finger_width > finger_pitch:
        raise ValueError("the fingers must fit side by side on the palm's edge (finger_pitch, finger_width)")
    t = phalanx_thickness
    edge = palm_length / 2 - t / 2
    links = [Link("palm", 1.0, (0.01, 0.01, 0.01), shapes=(
        Shape("box", size=(palm_length, palm_width, palm_thickness), xyz=(0.0, 0.0, -palm_thickness / 2)),),
        rgba=OBSTACLE_RGBA)]  # fmt: skip
    joints: list[Joint] = []
    for k in range(n):
        y = (k - (n - 1) / 2) * finger_pitch
        _finger(links, joints, str(k + 1), (edge, y), 1.0, finger_width, [phalanx_length] * int(phalanges),
                t, spread_limit)  # fmt: skip
    _finger(links, joints, "t", (-edge, 0.0), -1.0, thumb_width, [thumb_length] * int(thumb_phalanges), t,
            spread_limit)  # fmt: skip
    return robot_xml("hand", links, joints)


def sphere(radius: float = 0.05, mass: float = 0.2) -> str:
    """A solid sphere of `radius` m and `mass` kg, centred on its centre of mass."""
    i = 0.4 * mass * radius**2
    return robot_xml("sphere", [Link("sphere", mass, (i, i, i), shapes=(Shape("sphere", radius=radius),))])


def capsule(radius: float = 0.03, length: float = 0.2, mass: float = 0.2) -> str:
    """A solid capsule along its local x axis: cylinder `length` m plus two hemispheres of `radius` m."""
    ixx = 0.5 * mass * radius**2
    iyy = mass * (3 * radius**2 + length**2) / 12
    shape = Shape("capsule", radius=radius, length=length, rpy=(0.0, math.pi / 2, 0.0))
    return robot_xml("capsule", [Link("capsule", mass, (ixx, iyy, iyy), shapes=(shape,))])


def cup(
    inner_width: float = 0.3,
    wall_height: float = 0.15,
    wall_thickness: float = 0.02,
    floor_thickness: float = 0.02,
    notch_width: float = 0.0,
    notch_depth: float = 0.0,
    window_width: float = 0.0,
    window_bottom: float = 0.0,
    window_height: float = 0.0,
) -> str:
    """An open square cup of boxes; origin at the centre of the floor's top face.

    The inside is `inner_width` × `inner_width` m, the walls rise `wall_height` m above the floor
    and are `wall_thickness` m thick. The +x wall may have one opening, centred on y = 0:
    a notch `notch_width` m wide cut `notch_depth` m deep from its top (lowest pass at
    `wall_height` − `notch_depth`), or a window `window_width` m wide and `window_height` m high
    whose sill is `window_bottom` m above the floor.
    """
    w, h, t, f = inner_width, wall_height, wall_thickness, floor_thickness
    outer = w + 2 * t
    shapes = [Shape("box", size=(outer, outer, f), xyz=(0.0, 0.0, -f / 2))]
    for sx, sy in [(-1, 0), (0, 1), (0, -1)]:
        size = (t, outer, h) if sx else (outer, t, h)
        shapes.append(Shape("box", size=size, xyz=(sx * (w + t) / 2, sy * (w + t) / 2, h / 2)))
    x = (w + t) / 2
    if notch_width > 0 and notch_depth > 0:
        opening = (notch_width, h - notch_depth, h)
    elif window_width > 0 and window_height > 0:
        opening = (window_width, window_bottom, window_bottom + window_height)
    else:
        opening = None
    if opening is None:
        shapes.append(Shape("box", size=(t, outer, h), xyz=(x, 0.0, h / 2)))
    else:
        width, low, high = opening
        if not (0 < width < outer and 0 <= low < high <= h):
            raise ValueError("the wall opening must lie inside the +x wall")
        side = (outer - width) / 2
        for sy in (-1, 1):  # the wall on either side of the opening, full height
            shapes.append(Shape("box", size=(t, side, h), xyz=(x, sy * (outer - side) / 2, h / 2)))
        if low > 0:  # below the opening
            shapes.append(Shape("box", size=(t, width, low), xyz=(x, 0.0, low / 2)))
        if high < h:  # above the opening
            shapes.append(Shape("box", size=(t, width, h - high), xyz=(x, 0.0, (high + h) / 2)))
    return robot_xml("cup", [Link("cup", 1.0, (1.0, 1.0, 1.0), shapes=tuple(shapes), rgba=OBSTACLE_RGBA)])


def box(size_x: float = 0.2, size_y: float = 0.06, size_z: float = 0.04, mass: float = 0.2) -> str:
    """A solid box (cuboid) of edge lengths `size_x`, `size_y`, `size_z` m and `mass` kg."""
    inertia = (
        mass * (size_y**2 + size_z**2) / 12,
        mass * (size_x**2 + size_z**2) / 12,
        mass * (size_x**2 + size_y**2) / 12,
    )
    shape = Shape("box", size=(size_x, size_y, size_z))
    return robot_xml("box", [Link("box", mass, inertia, shapes=(shape,))])


def bowl(
    radius: float = 0.25,
    depth: float = 0.12,
    thickness: float = 0.01,
    rings: int = 6,
    rim_radius: float = 0.01,
) -> str:
    """A bowl: a spherical cap of `radius` m and `depth` m tiled with flat boxes, and a rim.

    The origin is the lowest point of the inner surface. Ring k of tiles (k = 1 … `rings`) sits
    at polar angle θ_k on the sphere, each tile a box `thickness` m thick tangent to it from
    outside, with enough tiles per ring to close the surface; a disc of one tile covers the
    bottom. The rim is a ring of capsules of `rim_radius` m along the top edge. All pieces are
    convex primitives: no hidden collision margin, fast checks.
    """
    n = int(rings)
    if not 0 < depth < radius:
        raise ValueError("need 0 < depth < radius")
    top = math.acos(1.0 - depth / radius)
    step = top / (n + 0.5)
    overlap = 1.15
    shapes = [Shape("box", size=(2 * radius * math.sin(step / 2) * overlap,) * 2 + (thickness,),
                    xyz=(0.0, 0.0, -thickness / 2))]  # fmt: skip
    for k in range(1, n + 1):
        theta = (k + 0.5) * step if k == n else k * step
        theta = min(theta, top)
        ring_r = radius * math.sin(theta)
        count = max(6, math.ceil(2 * math.pi * ring_r / (radius * step)))
        width = 2 * math.pi * ring_r / count * overlap
        for j in range(count):
            phi = 2 * math.pi * (j + 0.5 * (k % 2)) / count
            out = (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), -math.cos(theta))
            e_theta = (math.cos(theta) * math.cos(phi), math.cos(theta) * math.sin(phi), math.sin(theta))
            e_phi = (-math.sin(phi), math.cos(phi), 0.0)
            inward = (-out[0], -out[1], -out[2])
            surface = (radius * out[0], radius * out[1], radius + radius * out[2])
            center = (surface[0] + out[0] * thickness / 2, surface[1] + out[1] * thickness / 2,
                      surface[2] + out[2] * thickness / 2)  # fmt: skip
            shapes.append(Shape("box", size=(radius * step * overlap, width, thickness), xyz=center,
                                rpy=rpy_from_axes(e_theta, e_phi, inward)))  # fmt: skip
    rim_r, rim_z = radius * math.sin(top), depth
    segments = 24
    angles = [2 * math.pi * i / segments for i in range(segments)]
    points = [(rim_r * math.cos(a), rim_r * math.sin(a), rim_z) for a in angles]
    shapes += [capsule_between(points[i], points[(i + 1) % segments], rim_radius) for i in range(segments)]
    return robot_xml("bowl", [Link("bowl", 1.0, (1.0, 1.0, 1.0), shapes=tuple(shapes), rgba=OBSTACLE_RGBA)])


def plate(width: float = 1.0, thickness: float = 0.02, slot_length: float = 0.0,
          slot_width: float = 0.0) -> str:  # fmt: skip
    """A flat square plate `width` m wide and `thickness` m thick; origin at the centre of its top
    face. With `slot_length` and `slot_width` > 0 it has a rectangular slot through its centre,
    `slot_length` m along y and `slot_width` m along x (a slotted lid)."""
    t = thickness
    if slot_length <= 0 or slot_width <= 0:
        shapes: tuple[Shape, ...] = (Shape("box", size=(width, width, t), xyz=(0.0, 0.0, -t / 2)),)
    else:
        if not (slot_length < width and slot_width < width):
            raise ValueError("the slot must be smaller than the plate")
        side = (width - slot_width) / 2  # the two strips along y, beside the slot
        end = (width - slot_length) / 2  # the two pieces across the slot's ends
        shapes = (
            Shape("box", size=(side, width, t), xyz=(-(slot_width + side) / 2, 0.0, -t / 2)),
            Shape("box", size=(side, width, t), xyz=((slot_width + side) / 2, 0.0, -t / 2)),
            Shape("box", size=(slot_width, end, t), xyz=(0.0, -(slot_length + end) / 2, -t / 2)),
            Shape("box", size=(slot_width, end, t), xyz=(0.0, (slot_length + end) / 2, -t / 2)),
        )
    return robot_xml("plate", [Link("plate", 1.0, (1.0, 1.0, 1.0), shapes=shapes, rgba=OBSTACLE_RGBA)])


def _serial_chain(
    name: str, link_length: float, radii: list[float], masses: list[float], joint_limit: float
) -> str:
    """Capsule links along x, each `link_length` m between joints, joined by revolute joints
    about y limited to ±`joint_limit` rad. Link i has radius radii[i] (m) and mass masses[i] (kg);
    the base (link 0) is centred on its centre of mass."""
    half = link_length / 2
    links, joints = [], []
    for i, (r, m) in enumerate(zip(radii, masses)):
        ixx = 0.5 * m * r**2
        iyy = m * (3 * r**2 + link_length**2) / 12
        center = (0.0 if i == 0 else half, 0.0, 0.0)
        shape = Shape("capsule", radius=r, length=max(link_length - 2 * r, 1e-4), xyz=center,
                      rpy=(0.0, math.pi / 2, 0.0))  # fmt: skip
        links.append(Link(f"link_{i}", m, (ixx, iyy, iyy), com=center, shapes=(shape,)))
        if i:
            joint_x = half if i == 1 else link_length
            joints.append(Joint(f"joint_{i - 1}", f"link_{i - 1}", f"link_{i}", xyz=(joint_x, 0.0, 0.0),
                                limit=joint_limit))  # fmt: skip
    return robot_xml(name, links, joints)


def chain(
    links: int = 4,
    link_length: float = 0.1,
    radius: float = 0.015,
    mass: float = 0.2,
    joint_limit: float = 0.5,
) -> str:
    """A planar chain of `links` equal capsules along x, joined by revolute joints about y.

    Each link is `link_length` m between joints, a capsule of `radius` m, `mass`/`links` kg; the
    base is the first link, centred on its centre of mass; joints are limited to ±`joint_limit` rad.
    """
    n = int(links)
    if n < 1:
        raise ValueError("links must be >= 1")
    return _serial_chain("chain", link_length, [radius] * n, [mass / n] * n, joint_limit)


def fish(
    links: int = 12,
    length: float = 0.3,
    mass: float = 0.1,
    head_radius: float = 0.012,
    tail_radius: float = 0.004,
    joint_limit: float = 0.5,
) -> str:
    """A deformable fish: `links` capsules over `length` m, tapering from the head (the base link,
    `head_radius` m) to the tail (`tail_radius` m), `mass` kg in all, split in proportion to each
    link's cross-section; joints bend about y (up and down) within ±`joint_limit` rad.
    """
    n = int(links)
    if n < 2:
        raise ValueError("links must be >= 2")
    link_length = length / n
    if 2 * head_radius > link_length:
        raise ValueError("head_radius must be at most half a link's length (length / links / 2)")
    radii = [head_radius + (tail_radius - head_radius) * i / (n - 1) for i in range(n)]
    weights = [r * r for r in radii]
    masses = [mass * w / sum(weights) for w in weights]
    return _serial_chain("fish", link_length, radii, masses, joint_limit)


def capped_post(
    plate_width: float = 0.5,
    plate_thickness: float = 0.02,
    post_radius: float = 0.01,
    post_height: float = 0.1,
    cap_radius: float = 0.06,
    cap_height: float = 0.24,
) -> str:
    """A vertical post with a round cap on top, standing on a square base plate (a fixed obstacle).

    The origin is the centre of the plate's top face; the plate is `plate_width` m square and
    `plate_thickness` m thick. The post is a vertical capsule of `post_radius` m rising from the
    plate into the cap; the cap is a vertical capsule of `cap_radius` m whose lowest point is
    `post_height` m above the plate and whose cylindrical part is `cap_height` m long: it spans
    z = `post_height` + `cap_radius` … `post_height` + `cap_radius` + `cap_height`, where every
    horizontal section of the cap is a disc of radius `cap_radius` — exactly, since PyBullet's
    capsules are implicit shapes (a URDF cylinder would load as a 32-gon prism). The top is
    `post_height` + 2 `cap_radius` + `cap_height` m above the plate.
    """
    if not post_radius < cap_radius:
        raise ValueError("need post_radius < cap_radius")
    if post_radius > plate_thickness:
        raise ValueError("need post_radius <= plate_thickness (the post's rounded foot stays in the plate)")
    if 2 * cap_radius > plate_width:
        raise ValueError("need 2 cap_radius <= plate_width")
    t = plate_thickness
    cap_bottom = post_height + cap_radius  # the lower end of the cap's axis
    shapes = (
        Shape("box", size=(plate_width, plate_width, t), xyz=(0.0, 0.0, -t / 2)),
        capsule_between((0.0, 0.0, 0.0), (0.0, 0.0, cap_bottom), post_radius),
        capsule_between((0.0, 0.0, cap_bottom), (0.0, 0.0, cap_bottom + cap_height), cap_radius),
    )
    return robot_xml(
        "capped_post", [Link("capped_post", 1.0, (1.0, 1.0, 1.0), shapes=shapes, rgba=OBSTACLE_RGBA)]
    )


def ear(
    head_width: float = 0.2,
    head_depth: float = 0.12,
    head_height: float = 0.2,
    stem_radius: float = 0.004,
    gap: float = 0.012,
    pinna_front: float = 0.01,
    pinna_length: float = 0.06,
    pinna_height: float = 0.07,
    pinna_thickness: float = 0.008,
) -> str:
    """A stylised ear on the side of a head (a fixed obstacle), for a mask's band to hook behind.

    The origin is on the side of the head, where the ear is rooted; +y points out of the head,
    +x forward (towards the face), +z up. The head is a box `head_width` m along x,
    `head_height` m along z, reaching `head_depth` m into −y from its side face y = 0. The ear's
    root is a capsule of `stem_radius` m along y from the head to the middle of the pinna; the
    pinna is a flat plate (a box) parallel to the head, `pinna_thickness` m thick, its inner face
    `gap` m out from the head (the crease behind the ear a band sits in), reaching from its front
    edge at x = `pinna_front` m back `pinna_length` m, and `pinna_height` m tall, centred on z = 0.
    """
    if not stem_radius <= pinna_thickness / 2:
        raise ValueError("need stem_radius <= pinna_thickness / 2 (the root's end stays in the pinna)")
    if not (pinna_front >= stem_radius and pinna_length > pinna_front + stem_radius):
        raise ValueError("the root must lie under the pinna (pinna_front >= stem_radius, and longer)")
    if not (2 * stem_radius < pinna_height and pinna_height < head_height and pinna_front < head_width / 2):
        raise ValueError("the pinna must fit on the head and be taller than its root")
    y_mid = gap + pinna_thickness / 2
    shapes = (
        Shape("box", size=(head_width, head_depth, head_height), xyz=(0.0, -head_depth / 2, 0.0)),
        capsule_between((0.0, 0.0, 0.0), (0.0, gap, 0.0), stem_radius),
        Shape("box", size=(pinna_length, pinna_thickness, pinna_height),
              xyz=(pinna_front - pinna_length / 2, y_mid, 0.0)),
    )  # fmt: skip
    return robot_xml("ear", [Link("ear", 1.0, (1.0, 1.0, 1.0), shapes=shapes, rgba=OBSTACLE_RGBA)])


def clip(
    half_span: float = 0.0135,
    leg_length: float = 0.025,
    radius: float = 0.003,
    nub_radius: float = 0.003,
    nub_reach: float = 0.006,
    mass: float = 0.02,
    open_limit: float = 1.0,
    close_limit: float = 0.1,
) -> str:
    """A snap clip: a bar with a sprung leg at each end, each leg ending in a nub that points in
    (an inverted U whose mouth is narrower than what it holds).

    The base link is a capsule of `radius` m along x between the hinges at x = ±`half_span` m
    (origin at its centre of mass, the middle). Each leg is a capsule of `radius` m hanging
    `leg_length` m down from its hinge, with a sphere of `nub_radius` m at its lower end set
    `nub_reach` m in towards the other leg. The hinges turn about y; a positive angle swings a
    leg's tip outward (opening the mouth), within [−`close_limit`, `open_limit`] rad; at 0 the legs
    hang straight down. `mass` kg in all: a third in the bar, a third in each leg. Joint order:
    the −x leg, the +x leg. (Springs are the scene's: `object.stiffness` in N·m/rad.)
    """
    if not 0 < nub_reach < half_span:
        raise ValueError("need 0 < nub_reach < half_span (the nubs point in, and do not cross)")
    m = mass / 3
    a, length = half_span, leg_length
    bar_i = (0.5 * m * radius**2, m * (3 * radius**2 + (2 * a) ** 2) / 12)
    links = [Link("bar", m, (bar_i[0], bar_i[1], bar_i[1]),
                  shapes=(capsule_between((-a, 0.0, 0.0), (a, 0.0, 0.0), radius),))]  # fmt: skip
    joints = []
    leg_i = m * (3 * radius**2 + length**2) / 12
    for name, side in (("left", -1.0), ("right", 1.0)):
        shapes = (
            capsule_between((0.0, 0.0, 0.0), (0.0, 0.0, -length), radius),
            Shape("sphere", radius=nub_radius, xyz=(-side * nub_reach, 0.0, -length)),
        )
        links.append(Link(f"leg_{name}", m, (leg_i, leg_i, 0.5 * m * radius**2), com=(0.0, 0.0, -length / 2),
                          shapes=shapes))  # fmt: skip
        # Turning about +y swings −z towards −x: the +x leg opens about −y, the −x leg about +y.
        joints.append(Joint(f"hinge_{name}", "bar", f"leg_{name}", xyz=(side * a, 0.0, 0.0),
                            axis=(0.0, -side, 0.0), limit=open_limit, lower=-close_limit))  # fmt: skip
    return robot_xml("clip", links, joints)


def rail(
    bar_radius: float = 0.01,
    bar_length: float = 0.12,
    bar_height: float = 0.15,
    post_radius: float = 0.02,
    plate_width: float = 0.3,
    plate_thickness: float = 0.02,
) -> str:
    """A rail to snap a clip onto (a fixed obstacle): a horizontal bar between two posts on a plate.

    The origin is the centre of the square plate's top face (`plate_width` m wide,
    `plate_thickness` m thick). The bar is a capsule of `bar_radius` m along y at height
    `bar_height` m, `bar_length` m between the posts' axes; the posts are vertical capsules of
    `post_radius` m at y = ±`bar_length`/2, from the plate up to the bar. The posts close the
    frame: nothing round the bar can slide off its ends.
    """
    if not (bar_radius <= post_radius and 2 * post_radius < bar_length < plate_width):
        raise ValueError("need bar_radius <= post_radius, 2 post_radius < bar_length < plate_width")
    t, half = plate_thickness, bar_length / 2
    shapes = (
        Shape("box", size=(plate_width, plate_width, t), xyz=(0.0, 0.0, -t / 2)),
        capsule_between((0.0, -half, bar_height), (0.0, half, bar_height), bar_radius),
        capsule_between((0.0, -half, 0.0), (0.0, -half, bar_height), post_radius),
        capsule_between((0.0, half, 0.0), (0.0, half, bar_height), post_radius),
    )
    return robot_xml("rail", [Link("rail", 1.0, (1.0, 1.0, 1.0), shapes=shapes, rgba=OBSTACLE_RGBA)])
