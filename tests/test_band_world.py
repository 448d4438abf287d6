"""A band's collision checks (`physics.band_world`) against distances worked out by hand.

A straight segment of a band of radius r at distance h from a sphere's centre (the foot of the
perpendicular inside the segment) is h − R − r from the sphere of radius R; from a box face it is
the gap to the face minus r. These closed forms decide every expected answer below.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from softfix_cli.errors import ConfigError
from softfix_cli.physics.band import cover_centres
from softfix_cli.physics.band_world import BandWorld, axis_quaternion, piece_lengths, process_band_world
from softfix_cli.physics.loading import automatic_tolerance
from tests.conftest import make_scene
from tests.test_meshes import cube_obj

R_BAND = 0.002
R_BALL = 0.05
BALL = {"asset": "sphere", "params": {"radius": R_BALL}, "name": "ball"}


def open_band(points, ends, **band) -> dict:
    return {"band": {"points": points, "ends": ends, "closed": False, "radius": R_BAND, **band}}


def closed_band(points, **band) -> dict:
    return {"band": {"points": points, "radius": R_BAND, **band}}


def line_at(h: float, x: float = 0.0) -> np.ndarray:
    """The free point of a straight open band along y = h (z = 0) from x = −0.2 to 0.2 m."""
    return np.array([x, h, 0.0])


@pytest.fixture(scope="module")
def line_over_ball():
    """An open band with one free point on the line y = h, over a ball of radius R at the origin."""
    world = BandWorld(make_scene(open_band([[0.0, 0.1, 0.0]], [[-0.2, 0.1, 0.0], [0.2, 0.1, 0.0]],
                                           rest_length=0.2), [BALL]))  # fmt: skip
    yield world
    world.close()


def distance_to_ball(world: BandWorld, x: np.ndarray, centre=(0.0, 0.0, 0.0), radius=R_BALL) -> float:
    """The true distance (m) of the band at x to a ball: the least distance of its segments' axes
    to the ball's centre, less both radii."""
    v = world.model.vertices(x)[0]
    c, best = np.asarray(centre), math.inf
    for a, b in zip(v[:-1], v[1:]):
        d = b - a
        t = np.clip((c - a) @ d / (d @ d), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(a + t * d - c)))
    return best - radius - world.model.radius


def test_tolerance_and_pieces(line_over_ball) -> None:
    world = line_over_ball
    # The automatic tolerance follows the band's radius: 2 % of 2 mm.
    assert world.tolerance == pytest.approx(0.02 * R_BAND) == automatic_tolerance(R_BAND)
    # Halvings of the longest rest length (0.2 m) down to ≤ 2 × tolerance (80 µm): 0.2 / 2^12.
    assert world.pieces[-1] == pytest.approx(0.2)
    assert world.pieces[0] == pytest.approx(0.2 / 2**12) and world.pieces[0] <= 2 * world.tolerance
    assert world.pieces[0] > world.tolerance  # (the least halving that gets there)
    assert np.allclose(world.pieces[1:] / world.pieces[:-1], 2.0)
    assert piece_lengths(0.001, 0.001).tolist() == [0.001]  # already short: one length


def test_in_collision_exactly_either_side_of_the_tolerance(line_over_ball) -> None:
    world, tol = line_over_ball, line_over_ball.tolerance
    touching = R_BALL + R_BAND  # h at which the band's surface touches the ball
    for h, expected in [(touching + 0.001, False), (touching, False), (touching - tol + 1e-6, False),
                        (touching - tol - 1e-6, True), (touching - 0.01, True), (0.0, True)]:  # fmt: skip
        assert world.in_collision(line_at(h)) is expected, h
    # A larger tolerance given to the check moves the threshold with it.
    assert not world.in_collision(line_at(touching - 2 * tol + 1e-6), tolerance=2 * tol)
    assert world.in_collision(line_at(touching - 2 * tol - 1e-6), tolerance=2 * tol)


def test_clearance_and_deepest_are_the_closed_form(line_over_ball) -> None:
    world = line_over_ball
    for h in (0.06, 0.053, 0.052, 0.051, 0.04):
        x = line_at(h)
        assert world.clearance(x, 1.0) == pytest.approx(h - R_BALL - R_BAND, abs=1e-9)
        depth, name = world.deepest(x)
        assert depth == pytest.approx(max(R_BALL + R_BAND - h, 0.0), abs=1e-9)
        assert name == ("ball" if depth > 0 else "")
    assert world.clearance(line_at(0.3), 0.1) == 0.1  # nothing within the cap


def test_clearance_is_a_lower_bound_on_the_distance(line_over_ball) -> None:
    # Random bent bands about the ball: the clearance never exceeds the true distance, and with a
    # primitive obstacle it is that distance (below the cap).
    world, rng = line_over_ball, np.random.default_rng(3)
    for _ in range(300):
        x = rng.uniform([-0.15, -0.1, -0.1], [0.15, 0.1, 0.1])
        true = distance_to_ball(world, x)
        found = world.clearance(x, 0.05)
        assert found <= min(true, 0.05) + 1e-9
        assert found == pytest.approx(min(true, 0.05), abs=1e-7)
        assert world.in_collision(x) is (true < -world.tolerance)


def test_a_segment_crossing_a_thin_wall_between_its_points_collides() -> None:
    # A wall 2 mm thick (x ∈ [−1, 1] mm), 5 cm high and wide, at the origin. The triangle's edge
    # (−0.1, 0, 0) → (0.1, 0, 0) runs through it; every control point is ≥ 0.09 m from it, so
    # checking the points alone would call the band free.
    wall = {"asset": "box", "params": {"size_x": 0.002, "size_y": 0.05, "size_z": 0.05}, "name": "wall"}
    points = [[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.2, 0.0]]
    world = BandWorld(make_scene(closed_band(points, rest_length=0.2), [wall]))
    x = world.start_configuration()
    assert world.in_collision(x)
    (contact,) = world.penetrations(x)
    # The segment runs through the wall along its own axis: the shallowest way out is across it,
    # in y or z, by half the wall's width (or height) plus r.
    assert contact.depth == pytest.approx(0.025 + R_BAND, abs=1e-6) and contact.obstacle == "wall"
    assert contact.segment == 0 and contact.t == pytest.approx(0.5, abs=0.02)
    # Lifted clear over the wall's top (z = 0.025), the band is free iff its gap exceeds −tolerance.
    lift = np.tile([0.0, 0.0, 0.025 + R_BAND], 3)
    assert not world.in_collision(x + lift + [0, 0, 1e-6] * 3)
    assert world.clearance(x + lift + [0, 0, 0.003] * 3, 1.0) == pytest.approx(0.003, abs=1e-9)
    assert world.in_collision(x + lift - [0, 0, world.tolerance + 1e-6] * 3)
    world.close()


def test_a_stretched_segment_takes_many_pieces_and_penetrations_say_where() -> None:
    # One segment 0.2 m long with a rest length of 1 cm: 20 pieces of 1 cm. A small ball
    # (R = 5 mm) sits 6 mm off the axis at 73 % of the way along segment 1.
    small = {"asset": "sphere", "params": {"radius": 0.005}, "position": [0.146, 0.006, 0.0], "name": "bead"}
    ends = [[-0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]
    world = BandWorld(make_scene(open_band([[0.0, 0.0, 0.0]], ends, rest_length=0.01), [small]))
    x = world.start_configuration()
    assert world.in_collision(x)
    (contact,) = world.penetrations(x)
    assert len(world._pool[-1]) == 20  # (the pool grew to lay segment 1; segment 0 is near nothing)
    assert contact.segment == 1 and contact.t == pytest.approx(0.73, abs=1e-6)
    assert contact.depth == pytest.approx(0.005 + R_BAND - 0.006, abs=1e-9)
    assert contact.normal == pytest.approx([0.0, -1.0, 0.0], abs=1e-6)  # out of the bead, into the band
    assert contact.point == pytest.approx([0.146, R_BAND, 0.0], abs=1e-6)  # the band's side facing the bead
    assert world.queries == 2  # (one per placed configuration)
    world.close()


def test_penetrations_of_several_segments() -> None:
    # A band bent over the ball: ends at (±0.2, 0, 0), its free point at (0, 0.03, 0) inside the
    # ball. Each segment sinks in, nearest the centre at the foot of the perpendicular (t ≈ 0.978
    # and 0.022), inside both of its two overlapping pieces: each reported once, with its index
    # and t, the depth R + r less the foot's distance, and the normal out of the centre.
    band = open_band([[0.0, 0.03, 0.0]], [[-0.2, 0.0, 0.0], [0.2, 0.0, 0.0]], rest_length=0.2)
    world = BandWorld(make_scene(band, [BALL]))
    x = world.start_configuration()
    contacts = world.penetrations(x)
    assert sorted(c.segment for c in contacts) == [0, 1]
    v = world.model.vertices(x)[0]
    for c in contacts:
        a, b = v[c.segment], v[c.segment + 1]
        d = b - a
        foot = float(-a @ d / (d @ d))
        assert 0 < foot < 1
        assert c.t == pytest.approx(foot, abs=1e-6)
        gap = float(np.linalg.norm(a + foot * d))
        assert c.depth == pytest.approx(R_BALL + R_BAND - gap, abs=1e-9)
        assert c.normal == pytest.approx((a + foot * d) / gap, abs=1e-6)
        assert c.point == pytest.approx((a + foot * d) * (1 - R_BAND / gap), abs=1e-6)
    assert world.deepest(x) == (pytest.approx(max(c.depth for c in contacts)), "ball")
    world.close()


def test_a_short_segment_overhangs_by_at_most_the_tolerance() -> None:
    # A segment shorter than the shortest piece p, standing upright over a box top (z = 0.02):
    # it is checked as the piece centred on it, which reaches (p − L) / 2 below its lower end.
    block = {"asset": "box", "params": {"size_x": 0.1, "size_y": 0.1, "size_z": 0.04}, "name": "block"}
    gap, length = 0.001, 1e-5
    low = 0.02 + R_BAND + gap
    ends = [[0.0, 0.0, low], [0.0, 0.0, low + 0.1]]
    world = BandWorld(make_scene(open_band([[0.0, 0.0, low + length]], ends, rest_length=0.05), [block]))
    p = world.pieces[0]
    assert length < p <= 2 * world.tolerance
    clearance = world.clearance(world.start_configuration(), 1.0)
    assert clearance == pytest.approx(gap - (p - length) / 2, abs=1e-9)
    assert gap - clearance <= world.tolerance
    # Two points at one place: a segment of length 0, checked as the shortest piece about it.
    x = np.array([0.0, 0.0, low])
    assert world.clearance(x, 1.0) == pytest.approx(gap - p / 2, abs=1e-9)
    assert not world.in_collision(x)
    # The free point 1 mm into the block: the ends of both segments there, 1 mm deep.
    sunk = {c.segment: c for c in world.penetrations(x - [0, 0, gap + 0.001])}
    assert sorted(sunk) == [0, 1] and sunk[0].t == 1.0 and sunk[1].t == 0.0
    assert sunk[0].depth == pytest.approx(0.001, abs=1e-9) == sunk[1].depth
    world.close()


def test_convex_mesh_obstacle_has_its_margin_added_back(tmp_path) -> None:
    # A convex cube mesh (half-width 0.1 m) and a box primitive of the same size, a triangle band
    # in a plane beside the face x = 0.1: PyBullet pads the mesh by 1 mm; with the margin added
    # back the band sees the same face in both.
    cube = cube_obj(tmp_path / "cube.obj")
    points = [[0.2, -0.05, -0.05], [0.2, 0.05, -0.05], [0.2, 0.0, 0.05]]
    band = closed_band(points, rest_length=0.1)
    size = dict.fromkeys(("size_x", "size_y", "size_z"), 0.2)
    mesh = BandWorld(make_scene(band, [{"mesh": str(cube), "name": "cube"}]))
    box = BandWorld(make_scene(band, [{"asset": "box", "params": size, "name": "cube"}]))
    assert mesh.margins[mesh.obstacles[0]] == {-1: pytest.approx(0.001)}
    tol = mesh.tolerance
    start = mesh.start_configuration()
    for gap in (0.003, 0.0008, 0.0, -tol + 1e-6, -tol - 1e-6, -0.0005, -0.002):
        x = start + np.tile([0.1 + R_BAND + gap - 0.2, 0.0, 0.0], 3)  # the band's surface `gap` off the face
        for world in (mesh, box):
            assert world.in_collision(x) is (gap < -tol), (gap, world is mesh)
        assert mesh.clearance(x, 0.01) == pytest.approx(box.clearance(x, 0.01), abs=1e-6)
        assert box.clearance(x, 0.01) == pytest.approx(gap, abs=1e-9)
        if gap < -tol:
            deepest = mesh.penetrations(x)[0]
            assert deepest.depth == pytest.approx(-gap, abs=2e-5) and deepest.obstacle == "cube"
            assert deepest.normal == pytest.approx([1.0, 0.0, 0.0], abs=1e-6)
    mesh.close()
    box.close()


def test_a_real_pybullet_data_obstacle() -> None:
    # pybullet_data's tray: its floor is a box whose top is at z = 0.015 m. A ring of radius 0.1 m
    # lying 1 mm over it is 1 mm clear (the tray's slanted walls are farther); 1 mm low collides.
    angles = np.arange(8) * 2 * math.pi / 8
    points = [[0.1 * math.cos(a), 0.1 * math.sin(a), 0.015 + R_BAND + 0.001] for a in angles]
    world = BandWorld(make_scene(closed_band(points, rest_length=0.08), [{"urdf": "tray/traybox.urdf"}]))
    x = world.start_configuration()
    assert world.clearance(x, 0.01) == pytest.approx(0.001, abs=1e-9)
    assert not world.in_collision(x)
    assert world.in_collision(x - np.tile([0.0, 0.0, 0.002], 8))
    world.close()


def test_obstacles_move_and_the_checks_follow(line_over_ball) -> None:
    world = line_over_ball
    x = line_at(R_BALL + R_BAND)  # touching
    configs = world.obstacle_configurations()
    assert not world.in_collision(x)
    moved = [c.copy() for c in configs]
    moved[0][1] += 0.01  # the ball 1 cm towards the band
    world.set_obstacles(moved)
    assert world.in_collision(x) and world.clearance(x, 1.0) == pytest.approx(-0.01, abs=1e-9)
    world.set_obstacles(configs)
    assert not world.in_collision(x) and world.clearance(x, 1.0) == pytest.approx(0.0, abs=1e-9)


def test_extents_start_and_process_world(line_over_ball) -> None:
    scene = make_scene(closed_band([[0, 0, 0], [0.3, 0, 0], [0, 0.4, 0]]), [BALL])
    world = process_band_world(scene, None)
    assert process_band_world(scene, None) is world
    assert world.start_configuration() == pytest.approx([0, 0, 0, 0.3, 0, 0, 0, 0.4, 0])
    assert world.object_radius() == pytest.approx(0.25)  # half the 3-4-5 triangle's hypotenuse
    assert world.energy is world.model and world.model.dimension == 9
    lo, hi = world.obstacle_aabb()
    assert lo == pytest.approx([-R_BALL] * 3) and hi == pytest.approx([R_BALL] * 3)
    # An open band's fixed ends count.
    assert line_over_ball.object_radius() == pytest.approx(0.2)


def test_refusals() -> None:
    scene = make_scene(closed_band([[0, 0, 0], [0.3, 0, 0], [0, 0.4, 0]]), [BALL])
    with pytest.raises(ConfigError, match=r"collision tolerance 0\.002 m .* band .* radius is 0\.002 m"):
        BandWorld(scene, tolerance=0.002)
    BandWorld(scene, tolerance=0.001).close()  # half the radius is allowed
    rigid = make_scene({"asset": "sphere"}, [BALL])
    with pytest.raises(TypeError, match="not a band"):
        BandWorld(rigid)


def test_cover_centres_lay_the_segment_flush() -> None:
    pieces = [0.01, 0.02, 0.04]
    k, centres = cover_centres([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], pieces)
    assert k == 2 and len(centres) == 3  # ceil(0.1 / 0.04)
    assert [c[0] for c in centres] == pytest.approx([0.02, 0.05, 0.08])
    k, centres = cover_centres([0.0, 0.0, 0.0], [0.0, 0.0, 0.005], pieces)
    assert k == 0 and centres == [[0.0, 0.0, 0.0025]]  # shorter than all: the shortest, centred


def test_axis_quaternions_turn_z_onto_the_segment() -> None:
    rng = np.random.default_rng(1)
    for d in [*rng.normal(size=(50, 3)), [0, 0, 1.0], [0, 0, -2.0], [1e-9, 0, -1.0]]:
        q = axis_quaternion(*d)
        z = np.asarray(pb.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
        assert z == pytest.approx(np.asarray(d) / np.linalg.norm(d), abs=1e-6)
    assert axis_quaternion(0.0, 0.0, 0.0) == [0.0, 0.0, 0.0, 1.0]


def test_pieces_are_invisible_and_the_tube_is_drawn(line_over_ball) -> None:
    world = line_over_ball
    view = pb.computeViewMatrixFromYawPitchRoll([0, 0.1, 0], 0.15, 0, -89, 0, 2, physicsClientId=world.client)
    proj = pb.computeProjectionMatrixFOV(45, 1.0, 0.01, 5.0, physicsClientId=world.client)

    def image() -> np.ndarray:
        rgba = pb.getCameraImage(
            64, 64, view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=world.client
        )[2]
        return np.asarray(rgba).reshape(64, 64, 4)[..., :3]

    x = line_at(0.1)
    world.hide_tube()
    world.in_collision(line_at(0.03))  # (pieces placed in view)
    before = image()
    world.in_collision(x)
    assert np.array_equal(image(), before)  # the pieces draw nothing wherever they are
    world.show_tube(x, (0.0, 1.0, 0.0, 1.0))
    drawn = image()
    changed = np.any(drawn != before, axis=-1)
    assert changed.sum() > 60 and np.all(drawn[changed][:, 1] > drawn[changed][:, 0])  # green
    assert not world.in_collision(line_at(0.06))  # the tube is no obstacle
    world.hide_tube()
    assert np.array_equal(image(), before)


ARM = """<?xml version="1.0"?>
<robot name="arm">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision><origin xyz="0 0 -0.5"/><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
    <collision><origin xyz="0.05 0 0"/><geometry><box size="0.1 0.01 0.01"/></geometry></collision>
  </link>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
</robot>
"""


def test_a_moving_obstacle_link_is_followed_between_set_obstacles(tmp_path) -> None:
    # An arm 0.1 m long (x ∈ [0, 0.1], 1 cm square) turning about z at the origin, the band
    # straight along y = 0.05. Turned a quarter by its joint alone (as a simulation step turns it,
    # without set_obstacles), it crosses the band: 5 mm + r deep across its width.
    (tmp_path / "arm.urdf").write_text(ARM)
    band = open_band([[0.0, 0.05, 0.0]], [[-0.2, 0.05, 0.0], [0.2, 0.05, 0.0]], rest_length=0.2)
    world = BandWorld(make_scene(band, [{"urdf": str(tmp_path / "arm.urdf"), "name": "arm"}]))
    x = world.start_configuration()
    assert not world.in_collision(x) and world.clearance(x, 1.0) == pytest.approx(0.05 - 0.005 - R_BAND)
    body, (joint,) = world.obstacles[0], world.obstacle_joints[0]
    pb.resetJointState(body, joint, math.pi / 2, physicsClientId=world.client)
    assert world.in_collision(x)
    assert world.deepest(x) == (pytest.approx(0.005 + R_BAND, abs=1e-6), "arm")
    world.close()
