"""The exact geometry proofs rest on (softfix_cli.bounds.geometry): distances against closed forms,
brute force and a second implementation; balls inside their pieces; and the model against PyBullet
on real scenes (the shipped configs, pybullet_data's files, hulls, a URDF cylinder, concave meshes)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from softfix_cli.bounds import geometry as g
from softfix_cli.physics.bullet import pb
from softfix_cli.physics.world import World
from softfix_cli.scene.config import load_scene, scene_from_dict
from softfix_cli.scene.mesh_distance import closest_on_triangles

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(pybullet_data.getDataPath())


# ---- exact distances ----------------------------------------------------------------------


def ptd(p, a, b, c):
    """point_triangle_distance for one point and one triangle."""
    return float(g.point_triangle_distance(*(np.asarray(x, dtype=float)[None] for x in (p, a, b, c)))[0])


def test_point_triangle_distance_closed_forms():
    a, b, c = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    assert ptd((0.2, 0.3, 0.7), a, b, c) == pytest.approx(0.7, abs=1e-15)  # face region
    assert ptd((0.2, 0.3, -0.4), a, b, c) == pytest.approx(0.4, abs=1e-15)  # the other side
    assert ptd((0.5, -1.0, 0.3), a, b, c) == pytest.approx(math.hypot(1.0, 0.3), abs=1e-15)  # edge ab
    assert ptd((1.0, 1.0, 0.0), a, b, c) == pytest.approx(math.sqrt(0.5), abs=1e-15)  # edge bc, in plane
    assert ptd((-1.0, -1.0, 2.0), a, b, c) == pytest.approx(math.sqrt(6.0), abs=1e-15)  # vertex a
    assert ptd((3.0, -0.5, 0.0), a, b, c) == pytest.approx(math.hypot(2.0, 0.5), abs=1e-15)  # vertex b
    assert ptd((0.25, 0.25, 0.0), a, b, c) == 0.0
    # A degenerate triangle (collinear corners) is the segment it covers.
    assert ptd((0.5, 1.0, 0.0), a, b, (2.0, 0.0, 0.0)) == pytest.approx(1.0, abs=1e-15)
    assert ptd((3.0, 0.0, 0.0), a, a, (2.0, 0.0, 0.0)) == pytest.approx(1.0, abs=1e-15)


def test_point_triangle_distance_against_sampling_and_a_second_method():
    """On random triangles (slivers among them): never above the distance to any point of the
    triangle (a fine barycentric sampling), within the sampling's resolution of it, and equal to
    the Voronoi-region algorithm of softfix_cli.meshes (Ericson's, written independently)."""
    rng = np.random.default_rng(11)
    n = 300
    a, b, c = rng.normal(size=(3, n, 3))
    c[:40] = a[:40] + (b[:40] - a[:40]) * rng.random((40, 1)) + 1e-5 * rng.normal(size=(40, 3))  # slivers
    p = rng.normal(size=(n, 3)) * 1.5
    d = g.point_triangle_distance(p, a, b, c)
    q, _ = closest_on_triangles(p, a, b, c)
    ericson = np.linalg.norm(q - p, axis=1)
    thin = np.arange(n) < 40
    assert np.abs(d - ericson)[~thin].max() < 1e-12
    k = 200  # barycentric grid, step 1/k
    u, v = np.meshgrid(np.arange(k + 1) / k, np.arange(k + 1) / k)
    keep = u + v <= 1
    w = np.stack([1 - u[keep] - v[keep], u[keep], v[keep]], axis=1)  # (S, 3)
    for i in range(n):
        samples = w @ np.stack([a[i], b[i], c[i]])
        nearest = np.linalg.norm(samples - p[i], axis=1).min()
        edge = max(np.linalg.norm(b[i] - a[i]), np.linalg.norm(c[i] - a[i]), np.linalg.norm(c[i] - b[i]))
        assert d[i] <= nearest + 1e-12
        assert d[i] >= nearest - 2 * edge / k  # (the grid's points are within 2 edge/k of every point)
        # A sliver's distance is measured to its edges: still an upper bound, and never below the truth.
        assert d[i] >= ericson[i] - 1e-12


def test_primitive_signed_distances_hand_cases():
    box = g.BoxPiece("box", np.array([1.0, 2.0, 3.0]), np.eye(3), np.array([0.5, 0.2, 0.1]))
    points = [
        (1.0, 2.0, 3.0),
        (1.0, 2.0, 3.05),
        (2.0, 2.0, 3.0),
        (2.0, 3.0, 3.0),
        (2.5, 3.2, 4.1),
        (1.4, 2.1, 3.0),
    ]
    expected = [-0.1, -0.05, 0.5, math.hypot(0.5, 0.8), math.sqrt(1.0**2 + 1.0**2 + 1.0**2), -0.1]
    assert box.sd_upper(np.array(points)) == pytest.approx(expected, abs=1e-15)
    # Turned by 90° about z: its long side along y.
    turned = g.BoxPiece("box", np.zeros(3), g._rotation([0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)]),
                        np.array([0.5, 0.2, 0.1]))  # fmt: skip
    assert turned.sd_upper(np.array([[0.0, 0.7, 0.0], [0.4, 0.0, 0.0]])) == pytest.approx(
        [0.2, 0.2], abs=1e-15
    )
    capsule = g.CapsulePiece("capsule", np.array([0.0, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]), 0.1)
    points = [
        (0.5, 0.0, 0.0),
        (0.5, 0.05, 0.0),
        (0.5, 0.3, 0.4),
        (-0.3, 0.4, 0.0),
        (1.0, 0.0, 0.0),
        (1.1, 0.0, 0.0),
    ]
    assert capsule.sd_upper(np.array(points)) == pytest.approx([-0.1, -0.05, 0.4, 0.4, -0.1, 0.0], abs=1e-15)
    sphere = g.SpherePiece("sphere", np.array([0.0, 0.0, 1.0]), 0.25)
    assert sphere.sd_upper(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0]])) == pytest.approx([-0.25, 0.75])
    plane = g.PlanePiece("plane", np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, 2.0]))
    assert plane.sd_upper(np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.5]])) == pytest.approx([-0.5, 1.0])


def test_convex_hull_of_a_box_matches_the_box_formula():
    """A box given as a mesh's hull has the box's exact signed distance, inside and outside."""
    rotation = g._rotation([0.2, -0.3, 0.4, 0.8])
    box = g.BoxPiece("box", np.array([0.1, -0.2, 0.3]), rotation, np.array([0.3, 0.1, 0.05]))
    hull = g.ConvexPiece("box as a hull", box.corners())
    rng = np.random.default_rng(3)
    points = box.centre + rng.normal(size=(4000, 3)) * 0.25
    points[:500] = box.corners()[rng.integers(8, size=500)] + rng.normal(size=(500, 3)) * 0.01
    exact = box.sd_upper(points)
    assert (exact < 0).sum() > 150 and (exact > 0).sum() > 2000
    assert np.abs(hull.sd_upper(points) - exact).max() < 1e-14


def test_outside_near_an_edge_is_the_distance_not_the_face_plane_maximum():
    """Outside a polytope near an edge or corner the largest face-plane value underestimates the
    distance: sd_upper must give the true (larger) one."""
    cube = g.ConvexPiece("unit cube", np.array(list(itertools.product([0.0, 1.0], repeat=3))))
    points = np.array([[1.5, 1.5, 0.5], [1.3, 1.4, 1.2], [-0.2, 0.5, -0.2]])
    planes = (points @ cube.normals.T + cube.offsets).max(axis=1)
    truth = np.array([math.sqrt(0.5), math.sqrt(0.09 + 0.16 + 0.04), math.sqrt(0.08)])
    assert np.all(planes < truth - 0.05)
    assert cube.sd_upper(points) == pytest.approx(truth, abs=1e-15)


def random_hull(rng: np.random.Generator, n: int = 40) -> g.ConvexPiece:
    points = rng.normal(size=(n, 3)) * rng.uniform(0.02, 0.3, size=3)
    return g.ConvexPiece("random hull", points @ g._rotation(rng.normal(size=4)).T + rng.normal(size=3))


def test_polytope_distance_against_a_quadratic_program():
    """Outside a random hull, sd_upper is the projection distance (the nearest point of the hull,
    found by a QP solver); inside, minus the least face distance."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(5)
    for _ in range(6):
        hull = random_hull(rng)
        centre = hull.vertices.mean(axis=0)
        points = centre + rng.normal(size=(25, 3)) * np.ptp(hull.vertices, axis=0)
        got = hull.sd_upper(points)
        for x, d in zip(points, got):
            if d <= 0:
                assert d == pytest.approx(-min(-(hull.normals @ x + hull.offsets)), abs=1e-15)
                continue
            a, b = hull.normals, hull.offsets
            within = {"type": "ineq", "fun": lambda y, a=a, b=b: -(a @ y + b), "jac": lambda y, a=a: -a}
            options = {"ftol": 1e-16, "maxiter": 500}
            result = minimize(lambda y, x=x: ((y - x) ** 2).sum(), centre, jac=lambda y, x=x: 2 * (y - x),
                              constraints=[within], method="SLSQP", options=options)  # fmt: skip
            assert d == pytest.approx(math.sqrt(result.fun), abs=1e-7)  # (the solver's own accuracy)


def test_cap_gives_the_least_of_distance_and_cap():
    rng = np.random.default_rng(7)
    hull = random_hull(rng)
    triangles = rng.normal(size=(200, 3, 3)) * 0.05 + rng.normal(size=(200, 1, 3))
    pieces = [
        hull,
        g.TriangleSoup("soup", triangles),
        g.BoxPiece("box", np.zeros(3), np.eye(3), np.array([0.2, 0.1, 0.3])),
        g.CapsulePiece("capsule", np.zeros(3), np.ones(3), 0.05),
        g.SpherePiece("sphere", np.ones(3), 0.1),
    ]
    for piece in pieces:
        points = (
            piece.lower
            + rng.random((500, 3)) * (piece.upper - piece.lower) * 1.6
            - 0.3 * (piece.upper - piece.lower)
        )
        exact = piece.sd_upper(points)
        for cap in (0.01, 0.1, 0.5):
            assert piece.sd_upper(points, cap) == pytest.approx(np.minimum(exact, cap), abs=1e-14)


def test_triangle_soup_is_the_least_distance_over_all_triangles():
    """Against brute force (every point to every triangle): small and large triangles mixed, so
    that pruning by groups and bounds is exercised."""
    rng = np.random.default_rng(9)
    small = rng.normal(size=(1500, 1, 3)) + rng.normal(size=(1500, 3, 3)) * 0.02
    large = rng.normal(size=(6, 3, 3)) * 2.0
    triangles = np.concatenate([small, large])
    soup = g.TriangleSoup("soup", triangles)
    points = rng.normal(size=(400, 3)) * 1.2
    corners = triangles.transpose(1, 0, 2)
    brute = np.array(
        [g.point_triangle_distance(np.repeat(p[None], len(triangles), 0), *corners).min() for p in points]
    )
    assert soup.sd_upper(points) == pytest.approx(brute, abs=1e-15)
    assert soup.sd_upper(points, 0.05) == pytest.approx(np.minimum(brute, 0.05), abs=1e-15)


def test_a_flat_hull_has_no_inside():
    square = g.ConvexPiece(
        "flat", np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0]], float)
    )
    assert not square.solid
    got = square.sd_upper(np.array([[0.5, 0.5, 0.0], [0.5, 0.5, -0.3], [2.0, 0.5, 0.0]]))
    assert got == pytest.approx([0.0, 0.3, 1.0], abs=1e-15)
    assert square.balls(5)[1].size == 0
    triangle = g.ConvexPiece("triangle", np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float))
    got = triangle.sd_upper(np.array([[0.2, 0.2, 0.5], [1.0, 1.0, 0.0], [-1.0, -1.0, 0.0]]))
    assert got == pytest.approx([0.5, math.sqrt(0.5), math.sqrt(2.0)], abs=1e-15)
    segment = g.ConvexPiece("segment", np.array([[0, 0, 0], [1, 0, 0], [0.5, 0, 0]], float))
    assert segment.sd_upper(np.array([[0.5, 0.3, 0.4], [2.0, 0.0, 0.0]])) == pytest.approx(
        [0.5, 1.0], abs=1e-15
    )
    point = g.ConvexPiece("point", np.array([[1.0, 2.0, 3.0]]))
    assert point.sd_upper(np.array([[1.0, 2.0, 4.0]])) == pytest.approx([1.0], abs=1e-15)


def test_pair_distance_is_the_exact_signed_distance_of_two_pieces():
    """Against closed forms: two spheres, a sphere and a box, two boxes, a point and a triangle, a
    segment through a triangle (its depth: the least sideways shift that frees it) and a capsule
    through a box."""
    sphere = lambda c, r: g.core(g.SpherePiece("s", np.array(c, float), r))  # noqa: E731
    box = lambda c, h: g.core(g.BoxPiece("b", np.array(c, float), np.eye(3), np.array(h, float)))  # noqa: E731
    assert g.pair_distance(sphere([0, 0, 0], 1.0), sphere([3, 0, 0], 0.5)) == pytest.approx(1.5, abs=1e-12)
    assert g.pair_distance(sphere([0, 0, 0], 1.0), sphere([1, 0, 0], 0.5)) == pytest.approx(-0.5, abs=1e-12)
    assert g.pair_distance(sphere([0, 0, 2.0], 0.5), box([0, 0, 0], [1, 1, 1])) == pytest.approx(
        0.5, abs=1e-12
    )
    assert g.pair_distance(sphere([0, 0, 0.8], 0.5), box([0, 0, 0], [1, 1, 1])) == pytest.approx(
        -0.7, abs=1e-12
    )
    assert g.pair_distance(box([0, 0, 0], [1, 1, 1]), box([2.5, 0, 0], [1, 1, 1])) == pytest.approx(
        0.5, abs=1e-12
    )
    assert g.pair_distance(box([0, 0, 0], [1, 1, 1]), box([1.7, 0.2, 0], [1, 1, 1])) == pytest.approx(
        -0.3, abs=1e-12
    )
    corner = box([2.5, 2.5, 0], [1, 1, 1])  # (corner to corner, diagonally: a 0.5 √2 gap)
    assert g.pair_distance(box([0, 0, 0], [1, 1, 1]), corner) == pytest.approx(0.5 * math.sqrt(2), abs=1e-12)
    triangle = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float), 0.0)
    assert g.pair_distance(sphere([0.2, 0.2, 0.3], 0.1), triangle) == pytest.approx(0.2, abs=1e-12)
    assert g.pair_distance(sphere([0.2, 0.2, 0.05], 0.1), triangle) == pytest.approx(-0.05, abs=1e-12)
    through = (np.array([[0.2, 0.3, -1.0], [0.2, 0.3, 1.0]]), 0.0)
    assert g.pair_distance(through, triangle) == pytest.approx(-0.2, abs=1e-12)
    rod = (np.array([[-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), 0.1)
    assert g.pair_distance(rod, box([0, 0, 0.5], [1, 1, 0.25])) == pytest.approx(0.15, abs=1e-12)
    assert g.pair_distance(rod, box([0, 0, 0.0], [1, 1, 0.25])) == pytest.approx(-0.35, abs=1e-12)


# ---- balls ----------------------------------------------------------------------------------


def inside(piece: g.ObstaclePiece, points: np.ndarray) -> np.ndarray:
    """How far (m) each point is outside the piece (≤ 0 inside), by an exact test of each kind
    written apart from sd_upper: a box in its own axes, a capsule by its axis, a hull by planes
    made from its boundary triangles' corners (oriented by its vertices' centroid)."""
    if isinstance(piece, g.SpherePiece):
        return np.linalg.norm(points - piece.centre, axis=1) - piece.radius
    if isinstance(piece, g.CapsulePiece):
        ab = piece.b - piece.a
        t = np.clip((points - piece.a) @ ab / (ab @ ab), 0, 1)
        return np.linalg.norm(points - piece.a - t[:, None] * ab, axis=1) - piece.radius
    if isinstance(piece, g.BoxPiece):
        local = (points - piece.centre) @ piece.rotation
        return (np.abs(local) - piece.half).max(axis=1)
    assert isinstance(piece, g.ConvexPiece)
    t = piece.triangles
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    keep = np.linalg.norm(n, axis=1) > 1e-12 * np.ptp(piece.vertices) ** 2
    t, n = t[keep], n[keep] / np.linalg.norm(n[keep], axis=1)[:, None]
    n *= np.sign(np.einsum("ij,ij->i", t[:, 0] - piece.vertices.mean(axis=0), n))[:, None]
    return np.einsum("pij,ij->pi", points[:, None] - t[None, :, 0], n).max(axis=1)


def assert_balls_inside(piece: g.ObstaclePiece, centres: np.ndarray, radii: np.ndarray) -> None:
    """Each ball lies in the piece: points of its sphere pass `inside`. (A hull PyBullet grows by
    a margin the checker keeps is that hull ⊕ a ball: a ball lies in it when the ball shrunk by
    the dilation lies in the hull.)"""
    if isinstance(piece, g.ConvexPiece):
        radii = radii - piece.dilation
    rng = np.random.default_rng(1)
    directions = rng.normal(size=(300, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    for c, r in zip(centres, radii):
        assert r > 0
        surface = c + r * directions
        size = float(np.ptp(np.stack([piece.lower, piece.upper]), axis=0).max())
        assert inside(piece, surface).max() <= 1e-12 * size, piece.name
        assert inside(piece, c[None])[0] <= -r + 1e-12 * size  # (the whole ball: its centre r deep)


def test_balls_lie_inside_their_pieces():
    rng = np.random.default_rng(2)
    pieces: list[g.ObstaclePiece] = [random_hull(rng, n) for n in (4, 8, 30, 200)]
    pieces += [g.ConvexPiece("thin slab", np.array(list(itertools.product([0, 1.0], [0, 0.4], [0, 0.004]))))]
    pieces += [
        g.BoxPiece("box", rng.normal(size=3), g._rotation(rng.normal(size=4)), np.array([0.1, 0.03, 0.02]))
    ]
    pieces += [g.BoxPiece("cube", np.zeros(3), np.eye(3), np.array([0.05, 0.05, 0.05]))]
    pieces += [g.CapsulePiece("capsule", rng.normal(size=3), rng.normal(size=3), 0.03)]
    pieces += [g.SpherePiece("sphere", rng.normal(size=3), 0.2)]
    for piece in pieces:
        for count in (1, 4, 16):
            centres, radii = piece.balls(count)
            assert 1 <= len(radii) <= count
            assert_balls_inside(piece, centres, radii)


def test_box_balls_reach_the_box_faces():
    """A box's balls touch all six faces (face contacts are claimed exactly): its largest balls
    have half its smallest extent, and pressed d into a floor, some ball overlaps it by d."""
    box = g.BoxPiece("box", np.zeros(3), np.eye(3), np.array([0.1, 0.03, 0.02]))
    centres, radii = box.balls(12)
    assert radii.max() == pytest.approx(0.02, abs=1e-11)
    for axis, sign in itertools.product(range(3), (-1, 1)):
        reach = (sign * centres[:, axis] + radii).max()
        assert reach == pytest.approx(box.half[axis], abs=1e-11)
    balls = g.Balls(centres, radii, np.zeros(len(radii), int), ("box",))
    floor = g.PlanePiece("floor", np.zeros(3), np.array([0.0, 0.0, 1.0]))
    for depth in (0.0005, 0.003):
        config = np.array([0.3, -0.2, 0.02 - depth, 0, 0, 0, 1.0])
        assert g.deepest_overlap(balls, config, [floor]) == pytest.approx(depth, abs=1e-11)


def test_capsule_balls_span_its_axis():
    capsule = g.CapsulePiece("capsule", np.zeros(3), np.array([0.2, 0.0, 0.0]), 0.03)
    centres, radii = capsule.balls(5)
    assert centres[:, 0] == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2])
    assert radii == pytest.approx([0.03] * 5, abs=1e-11)


# ---- against PyBullet, on real scenes ------------------------------------------------------

DUCK = DATA / "duck_vhacd.obj"


def collision(xyz: str, rpy: str, geometry: str) -> str:
    return f'<collision><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{geometry}</geometry></collision>'


def inertial(xyz: str, rpy: str, mass: float, inertia: float) -> str:
    i = f'ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"'
    return f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/><inertia {i}/></inertial>'


#: A rigid object of many kinds of shapes: an inertial frame off and turned against the link frame,
#: a box, a capsule, a URDF cylinder (PyBullet: a hull), pybullet_data's convex duck pieces, and a
#: sphere on a link fixed to the base.
LUMP = "\n".join([
    '<?xml version="1.0"?>', '<robot name="lump">', '<link name="base">',
    inertial("0.01 -0.02 0.015", "0.3 -0.2 0.5", 0.3, 0.001),
    collision("0.04 0 0", "0 0 0.3", '<box size="0.04 0.03 0.02"/>'),
    collision("-0.03 0.01 0", "0.5 0.2 0", '<capsule radius="0.012" length="0.05"/>'),
    collision("0 0.04 0.01", "0 1.0 0", '<cylinder radius="0.015" length="0.03"/>'),
    collision("0 -0.045 0", "0 0 0.4", f'<mesh filename="{DUCK}" scale="0.03 0.03 0.03"/>'),
    "</link>", '<link name="knob">',
    inertial("0 0 0.005", "0 0 0", 0.05, 1e-5),
    collision("0 0.005 0.01", "0 0 0", '<sphere radius="0.015"/>'),
    "</link>",
    '<joint name="fix" type="fixed"><parent link="base"/><child link="knob"/>'
    '<origin xyz="0 0 0.03" rpy="0.2 0 0"/></joint>',
    "</robot>",
])  # fmt: skip
#: An articulated obstacle: a fixed base (inertial frame off and turned) with a box, a URDF
#: cylinder, a capsule and a sphere, and an arm on a revolute joint holding the convex duck.
STAND = "\n".join([
    '<?xml version="1.0"?>', '<robot name="stand">', '<link name="base">',
    inertial("0.05 -0.02 0.1", "0.2 0.1 0.3", 0.0, 0.0),
    collision("0 0 0", "0 0 0", '<box size="0.3 0.2 0.05"/>'),
    collision("0.3 0 0.1", "0.4 0 0", '<cylinder radius="0.05" length="0.2"/>'),
    collision("-0.3 0 0.1", "0 0.7 0", '<capsule radius="0.04" length="0.15"/>'),
    collision("0 0.3 0.1", "0 0 0", '<sphere radius="0.06"/>'),
    "</link>", '<link name="arm">',
    inertial("0.01 0 0", "0 0 0", 1.0, 0.01),
    collision("0 0 0.1", "0 0 0.5", f'<mesh filename="{DUCK}" scale="0.1 0.1 0.1"/>'),
    "</link>",
    '<joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
    '<origin xyz="0 -0.3 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/>'
    '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>',
    "</robot>",
])  # fmt: skip
MESHES = ROOT / "scenes" / "meshes"


def scene_dicts(folder: Path) -> dict[str, dict]:
    """Scenes made here (no convex decomposition: every mesh is convex pieces already, or concave)."""
    (folder / "lump.urdf").write_text(LUMP)
    (folder / "stand.urdf").write_text(STAND)
    stand = {"urdf": str(folder / "stand.urdf"), "position": [0.1, 0.2, 0.3],
             "orientation": [0.1, 0.2, 0.3, 0.9273618], "joints": [0.4], "name": "stand"}  # fmt: skip
    ground = {"urdf": "plane_implicit.urdf", "position": [0.0, 0.0, -0.2], "name": "ground"}
    teddy = {"urdf": "teddy_vhacd.urdf", "position": [0.3, -0.5, 0.1],
             "orientation": [0.3, 0.1, 0.0, 0.9486833], "name": "teddy"}  # fmt: skip
    sphere = {"asset": "sphere", "params": {"radius": 0.03, "mass": 0.1}, "position": [0.0, 0.0, 1.0]}
    concave = {"mode": "concave"}
    return {
        "lump_stand": {"object": {"urdf": str(folder / "lump.urdf"), "position": [0, 0, 1.0]},
                       "obstacles": [stand, ground, teddy]},
        "duck_stand": {"object": {"urdf": "duck_vhacd.urdf", "position": [0, 0, 1.0]},
                       "obstacles": [stand, teddy]},
        "sphere_hulls": {"object": sphere, "obstacles": [stand, teddy]},
        "box_basket_concave": {
            "object": {"asset": "box", "position": [0.0, 0.0, 0.03],
                       "params": {"size_x": 0.06, "size_y": 0.06, "size_z": 0.06, "mass": 0.1}},
            "obstacles": [{"mesh": str(MESHES / "basket.obj"), "collision": concave, "name": "basket"}],
        },
        "ring_hook_concave": {
            "object": {"asset": "ring", "params": {"major_radius": 0.3, "tube_radius": 0.04, "mass": 0.102},
                       "position": [0.17, 0.0, 2.0]},
            "obstacles": [{"urdf": str(MESHES / "j_hook.urdf"), "position": [0.0, 0.0, 1.0],
                           "collision": concave}],
        },
        "sphere_cup_concave": {
            "object": {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0, 0, 0.05]},
            "obstacles": [{"mesh": str(MESHES / "round_cup.obj"), "collision": concave, "name": "cup"}],
        },
    }  # fmt: skip


VALIDATION = (
    "box_slot",
    "capsule_cup",
    "ring_peg",
    "sphere_box",
    "sphere_cup",
    "sphere_notched_cup",
    "sphere_tray",
)
SHIPPED = ["configs/ring_hook.yaml"] + [f"scenes/validation/{n}.yaml" for n in VALIDATION]
MADE = [
    "lump_stand",
    "duck_stand",
    "sphere_hulls",
    "box_basket_concave",
    "ring_hook_concave",
    "sphere_cup_concave",
]


@pytest.fixture(scope="module")
def worlds(tmp_path_factory):
    """The scenes' worlds, loaded once, with their pieces, balls and model errors."""
    folder = tmp_path_factory.mktemp("bound-scenes")
    made = scene_dicts(folder)
    cache: dict[str, tuple] = {}

    def get(name: str):
        if name not in cache:
            if name in made:
                scene = scene_from_dict({"name": name, **made[name], "simulate": {"duration": 0.0}}, folder)
            else:
                scene = load_scene(ROOT / name)
            world = World(scene)
            pieces = g.obstacle_pieces(world)
            balls = g.object_balls(world, per_piece=8)
            measured = g.measure_model_error(world, samples=96, seed=0)
            errors = (g.error_bound(measured), g.error_bound(measured, separated=True))
            cache[name] = (world, pieces, balls, errors)
        return cache[name]

    yield get
    for world, *_ in cache.values():
        world.close()


def test_pieces_are_read_as_pybullet_collides_them(worlds):
    kinds = lambda pieces: sorted(p.kind for p in pieces)  # noqa: E731
    world, pieces, balls, _ = worlds("configs/ring_hook.yaml")
    assert kinds(pieces) == ["capsule"] * 11 and len(balls.names) == 16  # (hook: shank, 8 bend, tip, barb)
    world, pieces, balls, _ = worlds("scenes/validation/sphere_tray.yaml")
    assert kinds(pieces) == ["box"] * 5 and balls.radii == pytest.approx([0.03], abs=1e-11)
    floor = next(
        p for p in pieces if isinstance(p, g.BoxPiece) and p.half[2] < 0.011
    )  # (the tray's floor box)
    assert floor.centre[2] + floor.half[2] == pytest.approx(0.015, abs=1e-12)
    world, pieces, balls, _ = worlds("lump_stand")
    # stand: box, cylinder hull, capsule, sphere, 5 duck hulls; ground: a plane; teddy: 15 hulls.
    assert kinds(pieces) == sorted(["box", "capsule", "sphere", "plane"] + ["convex"] * (1 + 5 + 15))
    assert len(balls.names) == 1 + 1 + 1 + 5 + 1  # box, capsule, cylinder hull, 5 duck hulls, knob sphere
    assert sum("(mesh)" in n for n in balls.names) == 6 and sum("(sphere)" in n for n in balls.names) == 1
    world, pieces, _, _ = worlds("box_basket_concave")
    assert kinds(pieces) == ["triangles"] and len(pieces[0].triangles) == 44  # (the flat regions merged)


@pytest.mark.parametrize("name", SHIPPED + MADE)
def test_balls_lie_inside_the_pieces_of_scene_objects(worlds, name):
    world, _, balls, _ = worlds(name)
    pieces = g.object_pieces(world, base_only=True)
    assert len(balls) >= len(pieces)
    for i, piece in enumerate(pieces):
        mine = balls.piece == i
        assert mine.any(), piece.name
        assert_balls_inside(piece, balls.centres[mine], balls.radii[mine])


def random_poses(world, pieces, balls, count, rng):
    """Configurations that put some ball of the object near some obstacle piece, at random
    orientations (about half of them penetrate)."""
    finite = [p for p in pieces if np.all(np.isfinite(p.lower))]
    for _ in range(count):
        piece = finite[rng.integers(len(finite))]
        target = piece.lower + rng.random(3) * (piece.upper - piece.lower)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        k = rng.integers(len(balls))
        position = target - g._rotation(q) @ balls.centres[k] + rng.normal(size=3) * balls.radii[k]
        yield np.concatenate([position, q, np.zeros(world.chain.dof_count)])


def near_contact(world, pieces, balls, configs, rng, band):
    """Each configuration slid along a random direction until the model's deepest overlap is a
    random value in [0, band] (bisection on the overlap; skipped where that fails)."""
    for config in configs:
        goal = rng.uniform(0.0, band)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        at = lambda t, c=config, d=direction: np.concatenate([c[:3] + t * d, c[3:]])  # noqa: E731
        lo, hi = 0.0, 2 * world.object_radius() + 0.2
        if g.deepest_overlap(balls, at(lo), pieces) < goal or g.deepest_overlap(balls, at(hi), pieces) > goal:
            continue
        for _ in range(16):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if g.deepest_overlap(balls, at(mid), pieces) > goal else (lo, mid)
        yield at(lo)


@pytest.mark.parametrize("name", SHIPPED + MADE)
def test_ball_overlaps_never_exceed_pybullet_penetrations(worlds, name):
    """Where the model claims an overlap D (some ball inside some piece by r − sd_upper), PyBullet's
    penetration as the collision check reads it is at least min(D, CONTACT_BAND) − model_error:
    the model claims no penetration, up to the band model_error is measured in, that PyBullet
    does not see (deeper claims need only be seen that deep). For a sphere (its own ball) the two
    agree within model_error up to the band. (On these samples: PyBullet fails rarely where it
    should not — test_pybullet_misses_a_box_in_a_triangle_without_margins.)"""
    world, pieces, balls, (error, _) = worlds(name)
    band, rng = g.CONTACT_BAND, np.random.default_rng(21)
    claims = []
    poses = list(random_poses(world, pieces, balls, 150, rng))
    for config in poses[:100] + list(near_contact(world, pieces, balls, poses[100:], rng, band)):
        claimed = g.deepest_overlap(balls, config, pieces)
        seen, _ = world.separations(config, 0.05)
        claims.append((claimed, -seen))
    claims = np.array(claims)
    hit = claims[:, 0] > 0
    assert hit.sum() >= 30 and (hit & (claims[:, 0] < band)).sum() >= 20  # (the poses do test something)
    excess = np.minimum(claims[hit, 0], band) - np.minimum(np.maximum(claims[hit, 1], 0.0), band)
    assert excess.max() <= error, (
        f"{name}: claimed {excess.max():.3g} m deeper than PyBullet (model error {error:.3g} m)"
    )
    if len(balls.names) == 1 and "sphere" in balls.names[0]:
        assert np.abs(excess).max() <= error


#: How much larger PyBullet's distance from a point to a hull may come out than the exact one
#: (its GJK on hulls of many close vertices; measured up to 0.5 mm, see `model_error`).
POINT_HULL_SLACK = 0.001


@pytest.mark.parametrize("name", SHIPPED + MADE)
def test_sd_upper_agrees_with_pybullet_at_points(worlds, name):
    """Near every obstacle piece (within `CONTACT_BAND` of it, and of the offsets the object's
    spheres and capsules meet it at), PyBullet's distance from a probe sphere to the piece's link
    is never below the least sd_upper over the link's pieces (the model is never larger than what
    PyBullet collides: frames, margins and vertices are read right) and is above it by no more
    than PyBullet's own error: the model error's floor for primitives and triangles, which it
    computes in closed form, and `POINT_HULL_SLACK` near hulls."""
    world, pieces, _, _ = worlds(name)
    radii = {0.0} | {p.radius for p in g.object_pieces(world, base_only=True) if hasattr(p, "radius")}
    band, rng = g.CONTACT_BAND, np.random.default_rng(22)
    probe = g.Probe(world)
    checked = 0
    try:
        for body in world.obstacles:
            for link in sorted({p.link for p in pieces if p.body == body}):
                own = [p for p in pieces if p.body == body and p.link == link]
                slack = POINT_HULL_SLACK if any(p.kind == "convex" for p in own) else g.MODEL_ERROR_FLOOR
                for radius in radii:
                    points = np.concatenate(
                        [g.near_points(p, radius + rng.uniform(-band, band, 64), rng) for p in own]
                    )
                    if not len(points):  # (a plane)
                        points = own[0].point + rng.uniform(-band, band, (40, 1)) * own[0].normal
                    model = np.min([p.sd_upper(points, 1.0) for p in own], axis=0)
                    near = np.abs(model - radius) <= band
                    if not near.any():
                        continue
                    error = probe.distances(body, link, points[near], 1.0) - model[near]
                    assert error.min() >= -g.MODEL_ERROR_FLOOR, f"{name}: body {body} link {link}"
                    assert error.max() <= slack, f"{name}: body {body} link {link}"
                    checked += near.sum()
    finally:
        probe.close()
    assert checked >= 40


def test_model_error_follows_the_shapes(worlds):
    """Primitives, triangles and pairs of hulls (whose overlaps PyBullet measures exactly):
    the floor; a sphere against hulls (PyBullet's GJK from its centre) and pairs of small dense
    hulls apart: measurably more."""
    floor = g.MODEL_ERROR_FLOOR
    for name in SHIPPED + ["box_basket_concave", "ring_hook_concave", "sphere_cup_concave"]:
        world, _, _, errors = worlds(name)
        if errors == (floor, floor):
            continue
        # Seen 2026-12-21 on a machine with another CPU than before (the same PyBullet 3.2.7
        # wheel): one of box_slot's 96 box–box penetration samples came out 0.64 mm off the exact
        # depth, where every earlier machine gave the floor. Only box–box pairs have shown it, and
        # the stated bound then covers what was measured, which is what keeps a lower bound sound.
        measured = g.measure_model_error(world, samples=96, seed=0)
        others = {k: v for k, v in measured["penetrating"].items() if k != "box–box"}
        assert all(v <= floor for v in others.values()), (name, others)
        assert errors[0] >= g.MODEL_ERROR_FACTOR * measured["penetrating"]["box–box"] > 0, name
    assert worlds("duck_stand")[3][0] == g.MODEL_ERROR_FLOOR  # (duck hulls in teddy hulls: EPA)
    assert worlds("sphere_hulls")[3][0] > g.MODEL_ERROR_FLOOR


def test_hull_margins_the_checker_keeps_are_modelled(worlds):
    """A mesh sharing its link with other shapes keeps PyBullet's 1 mm margin on its hulls (they
    sit one compound deeper than World's margin reset reaches), which the checker does not take
    back: the model grows those hulls by 1 mm. A URDF cylinder's hull in such a link, and the hulls
    of a link made only of meshes (whose margin World adds back), stay bare."""
    world, pieces, balls, _ = worlds("lump_stand")
    objects = g.object_pieces(world)
    dilation = {p.name: p.dilation for p in objects if isinstance(p, g.ConvexPiece)}
    assert sorted(dilation.values()) == [0.0] + [0.001] * 5  # (the cylinder; the duck's 5 hulls)
    assert all(v == 0.001 for k, v in dilation.items() if "shape 3" in k)
    assert all(p.dilation == 0.0 for p in pieces if isinstance(p, g.ConvexPiece))
    probe = g.Probe(world)
    saved = world.get_configuration()
    try:
        world.set_configuration(np.array([0, 0, 0, 0, 0, 0, 1.0]))
        duck = [p for p in objects if "shape 3" in p.name]
        rng = np.random.default_rng(4)
        points = np.concatenate([g.near_points(p, rng.uniform(-0.002, 0.004, 40), rng) for p in duck])
        model = np.min([p.sd_upper(points, 0.05) for p in objects], axis=0)
        bare = np.min(
            [p._bare(points, 0.05) if p in duck else p.sd_upper(points, 0.05) for p in objects], axis=0
        )
        seen = probe.distances(world.body, -1, points, 0.05)
        assert (seen - model).min() > -1e-9  # never nearer than the model
        assert (seen - bare).min() < -0.0009  # the bare hulls would be up to 1 mm too small
    finally:
        probe.close()
        world.set_configuration(saved)


def test_pybullet_misses_a_box_in_a_triangle_without_margins(tmp_path):
    """A known PyBullet failure the exact model does not share: a 6 cm box whose corner is 7 mm
    into a large triangle (the floor's underside of scenes/meshes/basket.obj, near its edge) — the
    depth found two ways here (the Minkowski difference and the separating axes of box and
    triangle) — is reported 14 mm away when the box and the triangle mesh have margin 0, as
    `World` loads them; with a 1 mm margin on the mesh, taken back, PyBullet gets it right."""
    triangle = np.array([[0.12, -0.12, -0.02], [-0.12, -0.12, -0.02], [-0.12, 0.12, -0.02]])
    (tmp_path / "triangle.obj").write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in triangle.tolist()) + "f 1 2 3\n"
    )
    box = {"asset": "box", "params": {"size_x": 0.06, "size_y": 0.06, "size_z": 0.06, "mass": 0.1}}
    mesh = {"mesh": str(tmp_path / "triangle.obj"), "collision": {"mode": "concave"}}
    scene = scene_from_dict({"name": "t", "simulate": {"duration": 0.0}, "object": box, "obstacles": [mesh]})
    world = World(scene)
    try:
        q = np.array([0.1631, -0.6336, 0.5474, -0.5219])
        config = np.concatenate([[0.0676, -0.1104, -0.0577], q / np.linalg.norm(q)])
        (soup,) = g.obstacle_pieces(world)
        frame = g.Frame.of(config[:3].tolist(), config[3:].tolist())
        corners = frame.apply(g.core(g.object_pieces(world)[0])[0])
        exact = g.pair_distance((corners, 0.0), (soup.triangles[0], 0.0))
        triangle = soup.triangles[0]  # (as PyBullet stores it: float32 corners)
        axes = [
            *g._rotation(config[3:].tolist()).T,
            np.cross(triangle[1] - triangle[0], triangle[2] - triangle[0]),
        ]
        axes += [
            np.cross(a, e)
            for a in g._rotation(config[3:].tolist()).T
            for e in triangle - np.roll(triangle, 1, 0)
        ]
        gaps = [max((triangle @ a).min() - (corners @ a).max(), (corners @ a).min() - (triangle @ a).max())
                / np.linalg.norm(a) for a in axes if np.linalg.norm(a) > 1e-12]  # fmt: skip
        assert exact == pytest.approx(max(gaps), abs=1e-12) and exact == pytest.approx(-0.00702, abs=1e-5)
        assert world.separations(config, 0.1)[0] > 0.01  # (PyBullet: 14 mm apart)
        pb.changeDynamics(world.obstacles[0], -1, collisionMargin=0.001, physicsClientId=world.client)
        world.margins[world.obstacles[0]] = {-1: 0.001}
        assert world.separations(config, 0.1)[0] == pytest.approx(exact, abs=1e-9)
    finally:
        world.close()


def test_pieces_follow_the_obstacles_configuration(worlds):
    """Pieces are read where the obstacles are now: turning the stand's arm moves its duck."""
    world, pieces, _, _ = worlds("lump_stand")
    stand = world.obstacles[0]
    before = [p.vertices.mean(axis=0) for p in pieces if p.body == stand and p.link == 0]
    saved = world.obstacle_configurations()
    moved = [c.copy() for c in saved]
    moved[0][7] = -0.6
    world.set_obstacles(moved)
    try:
        after = [p.vertices.mean(axis=0) for p in g.obstacle_pieces(world) if p.body == stand and p.link == 0]
    finally:
        world.set_obstacles(saved)
    assert len(before) == len(after) == 5
    assert min(np.linalg.norm(a - b) for a, b in zip(before, after)) > 0.01


def test_unmodelled_geometry_is_refused_with_a_clear_error_and_rounded_boxes_are_modelled(worlds, tmp_path):
    world, _, _, _ = worlds("lump_stand")
    # An implicit cylinder (a load flag softfix does not pass).
    (tmp_path / "can.urdf").write_text(
        '<?xml version="1.0"?><robot name="can"><link name="can"><inertial><mass value="0"/>'
        '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial><collision><geometry>'
        '<cylinder radius="0.1" length="0.2"/></geometry></collision></link></robot>'
    )
    can = pb.loadURDF(str(tmp_path / "can.urdf"), [3.0, 0.0, 0.0], useFixedBase=True,
                      flags=pb.URDF_USE_IMPLICIT_CYLINDER, physicsClientId=world.client)  # fmt: skip
    world.margins[can] = {}
    world.obstacles.append(can)
    world.obstacle_names.append("can")
    try:
        with pytest.raises(
            g.GeometryModelError, match=r"obstacle 'can' link 'can' \(-1\) shape 0 \(cylinder\)"
        ):
            g.obstacle_pieces(world)
    finally:
        world.obstacles.pop()
        world.obstacle_names.pop()
        pb.removeBody(can, physicsClientId=world.client)
    # Rounded edges (the drop simulation's world): boxes are modelled with PyBullet's rounding.
    rounded = World(load_scene(ROOT / "scenes/validation/box_slot.yaml"), exact_edges=False)
    try:
        boxes = [p for p in g.obstacle_pieces(rounded) if isinstance(p, g.BoxPiece)]
        assert boxes and all(p.rounding == pytest.approx(0.001) for p in boxes)
    finally:
        rounded.close()
    # An articulated object: only its base, and only when asked.
    chain = World(load_scene(ROOT / "scenes/validation/chain_plate.yaml"))
    try:
        with pytest.raises(ValueError, match="revolute joints"):
            g.object_balls(chain)
        base = g.object_pieces(chain, base_only=True)
        assert [p.kind for p in base] == ["capsule"]
    finally:
        chain.close()


def test_a_child_links_box_keeps_pybullets_margin_and_is_modelled_rounded(tmp_path):
    # PyBullet's changeDynamics(collisionMargin=0) reaches a body's base but not its child links
    # (measured): a child link's box keeps its 1 mm margin, i.e. its edges are rounded with radius
    # 1 mm. Off an edge, diagonally, the rounded box is sqrt(2)(d + m) − m − (d·sqrt(2)) farther.
    urdf = tmp_path / "two.urdf"
    box = collision("0 0 0", "0 0 0", '<box size="0.1 0.1 0.1"/>')
    urdf.write_text(
        f'<robot name="two"><link name="base">{inertial("0 0 0", "0 0 0", 0.0, 0.001)}{box}</link>'
        f'<link name="child">{inertial("0 0 0", "0 0 0", 1.0, 0.001)}{box}</link>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="child"/><origin xyz="0.5 0 0"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    c = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=c)
        for link in (-1, 0):
            pb.changeDynamics(body, link, collisionMargin=0.0, physicsClientId=c)
        margin = pb.getDynamicsInfo(body, 0, physicsClientId=c)[11]
        assert pb.getDynamicsInfo(body, -1, physicsClientId=c)[11] == 0.0 and margin == pytest.approx(0.001)
        probe = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.01, physicsClientId=c),
                                   physicsClientId=c)  # fmt: skip
        pb.changeDynamics(probe, -1, collisionMargin=0.0, physicsClientId=c)
        d = 0.02 / np.sqrt(2)
        for link, centre, rounding in ((-1, np.zeros(3), 0.0), (0, np.array([0.5, 0, 0]), margin)):
            point = centre + np.array([0.05 + d, 0.05 + d, 0.0])
            pb.resetBasePositionAndOrientation(probe, point.tolist(), [0, 0, 0, 1], physicsClientId=c)
            got = min(p[8] for p in pb.getClosestPoints(probe, body, 1.0, linkIndexB=link, physicsClientId=c))
            piece = g.BoxPiece("box", centre, np.eye(3), np.full(3, 0.05), rounding)
            expected = 0.02 if rounding == 0 else np.sqrt(2) * (d + rounding) - rounding
            assert piece.sd_upper(point[None])[0] == pytest.approx(expected, abs=1e-12)
            assert got + 0.01 == pytest.approx(expected, abs=1e-6)
    finally:
        pb.disconnect(c)
