"""The band scenes and their assets: every config loads, the assets are the shapes their
parameters say (probed with PyBullet capsules laid along a band's segments, independently of the
band's own collision code), each band's start is free, and the closed form and hand estimates
agree with numbers computed by hand."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from softfix_cli.scene.assets import asset_urdf
from softfix_cli.scene.band_shapes import circumradius, enclosing_perimeter, inradius, ring_points
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.specs import BandSpec
from softfix_cli.stages import band_truths
from tests.conftest import ROOT

BAND_CONFIGS = [
    ROOT / "scenes" / "validation" / "band_capped_cylinder.yaml",
    ROOT / "configs" / "band_hourglass.yaml",
]


@pytest.fixture
def client() -> Iterator[int]:
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


def load_asset(client: int, name: str, params: dict[str, float], position: Sequence[float] = (0, 0, 0),
               orientation: Sequence[float] = (0, 0, 0, 1)) -> int:  # fmt: skip
    """A built-in asset as a fixed body with collision margin 0 (as softfix checks it)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{name}.urdf"
        path.write_text(asset_urdf(name, params))
        body = pb.loadURDF(str(path), position, orientation, useFixedBase=True, physicsClientId=client)
    for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
        pb.changeDynamics(body, link, collisionMargin=0.0, physicsClientId=client)
    return body


def _z_to(direction: np.ndarray) -> tuple[float, float, float, float]:
    """The quaternion turning +z onto `direction`."""
    d = direction / np.linalg.norm(direction)
    axis = np.cross([0.0, 0.0, 1.0], d)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return (0.0, 0.0, 0.0, 1.0) if d[2] > 0 else (1.0, 0.0, 0.0, 0.0)
    half = math.atan2(s, float(d[2])) / 2
    x, y, z = axis / s * math.sin(half)
    return (float(x), float(y), float(z), math.cos(half))


def load_mesh(client: int, mesh: str | Path, position: Sequence[float] = (0, 0, 0)) -> int:
    """An OBJ of convex pieces as a fixed body (each object one hull)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mesh.urdf"
        inertial = (
            '<inertial><mass value="0"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>'
        )
        path.write_text(f'<robot name="m"><link name="m">{inertial}<collision><geometry>'
                        f'<mesh filename="{mesh}"/></geometry></collision></link></robot>')  # fmt: skip
        return int(pb.loadURDF(str(path), position, useFixedBase=True, physicsClientId=client))


def band_distance(client: int, bodies: Sequence[int], vertices: Sequence[Sequence[float]],
                  radius: float) -> float:  # fmt: skip
    """The least signed distance (m; < 0: penetration) between the capsules of `radius` m along
    the polyline `vertices` and the `bodies` (a mesh body's hidden collision margin, which PyBullet
    takes off its distances, added back)."""
    best = math.inf
    for a, b in zip(np.asarray(vertices[:-1], float), np.asarray(vertices[1:], float)):
        length = float(np.linalg.norm(b - a))
        shape = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=radius, height=max(length, 1e-9),
                                        physicsClientId=client)  # fmt: skip
        capsule = pb.createMultiBody(0, shape, basePosition=(a + b) / 2, baseOrientation=_z_to(b - a),
                                     physicsClientId=client)  # fmt: skip
        for body in bodies:
            margin = (
                pb.getDynamicsInfo(body, -1, physicsClientId=client)[11] if _is_mesh(client, body) else 0.0
            )
            for contact in pb.getClosestPoints(capsule, body, 1.0, physicsClientId=client):
                best = min(best, contact[8] + margin)
        pb.removeBody(capsule, physicsClientId=client)
    return best


def _is_mesh(client: int, body: int) -> bool:
    return all(
        shape[2] == pb.GEOM_MESH for shape in pb.getCollisionShapeData(body, -1, physicsClientId=client)
    )


def band_vertices(band: BandSpec) -> list[tuple[float, float, float]]:
    """The band's polyline: a closed band's first point repeated, an open band's ends added."""
    points = list(band.points)
    return points + points[:1] if band.closed else [band.ends[0], *points, band.ends[1]]


def scene_bodies(client: int, config: Path) -> list[int]:
    """The obstacles of a scene config (built-in assets, and OBJs of convex pieces)."""
    scene = load_scene(config)
    return [load_asset(client, str(o.asset), o.params, o.position, o.orientation) if o.asset is not None
            else load_mesh(client, str(o.mesh), o.position) for o in scene.obstacles]  # fmt: skip


# ---- configs ---------------------------------------------------------------------------------


@pytest.mark.parametrize("config", BAND_CONFIGS, ids=[c.stem for c in BAND_CONFIGS])
def test_a_band_config_loads_and_its_start_is_free(config: Path, client: int) -> None:
    scene = load_scene(config)
    assert scene.is_band and scene.name == config.stem
    band = scene.object
    assert isinstance(band, BandSpec)
    clearance = band_distance(client, scene_bodies(client, config), band_vertices(band), band.radius)
    assert clearance > 0.0002  # free (the handle rests on its hook 0.29 mm clear; the others by mm)


# ---- the capped post: the validation scene ---------------------------------------------------


def test_the_capped_posts_cap_is_exactly_round_and_where_its_params_say(client: int) -> None:
    params = {"plate_width": 0.5, "plate_thickness": 0.02, "post_radius": 0.01, "post_height": 0.1,
              "cap_radius": 0.06, "cap_height": 0.24}  # fmt: skip
    body = load_asset(client, "capped_post", params)
    low, high = pb.getAABB(body, -1, physicsClientId=client)
    assert low == pytest.approx((-0.25, -0.25, -0.02), abs=1e-9)
    assert high == pytest.approx((0.25, 0.25, 0.1 + 0.12 + 0.24), abs=1e-9)
    r = 0.002
    for z in (0.16, 0.28, 0.40):  # the cylinder's ends and middle
        for phase in (0.0, 0.3, math.pi / 6):
            # A hexagon whose sides touch the circle of radius R_c + r: touching, not penetrating;
            # 0.5 mm smaller: 0.5 mm deep.
            for shrink in (0.0, 0.0005):
                hexagon = ring_points((0, 0), (0.062 - shrink) / math.cos(math.pi / 6), 6, z, phase)
                depth = band_distance(client, [body], [*hexagon, hexagon[0]], r)
                assert depth == pytest.approx(-shrink, abs=1e-7)
    # The post: radius 0.01 m; the start ring of the validation scene clears it by 3.5885 mm.
    start = ring_points((0, 0), 0.018, 6, 0.05)
    assert band_distance(client, [body], [*start, start[0]], r) == pytest.approx(
        0.018 * math.cos(math.pi / 6) - 0.012, abs=1e-7
    )


def test_the_capped_band_truth_is_the_hand_computed_number() -> None:
    scene = load_scene(ROOT / "scenes" / "validation" / "band_capped_cylinder.yaml")
    # By hand: side of the hexagon circumscribed about ρ = 0.062 m is 2ρ/√3 = 0.0715914 m; stretch
    # 0.0515914 m per segment; 6 · ½ · 5 · 0.0515914² = 0.0399251 J. At τ = 0.2 mm, ρ = 0.0618 m:
    # side 0.0713605 m, 15 · 0.0513605² = 0.0395685 J.
    assert band_truths.capped_band_truth(scene) == pytest.approx(0.0399251, abs=1e-7)
    assert band_truths.capped_band_truth(scene, tolerance=0.0002) == pytest.approx(0.0395685, abs=1e-7)


def test_the_capped_band_truth_refuses_a_scene_its_proof_does_not_cover() -> None:
    scene = load_scene(ROOT / "scenes" / "validation" / "band_capped_cylinder.yaml")
    band = scene.object
    assert isinstance(band, BandSpec)
    post = scene.obstacles[0]
    short = replace(scene, obstacles=(replace(post, params={**post.params, "cap_height": 0.1}),))
    with pytest.raises(ValueError, match="cap_height"):
        band_truths.capped_band_truth(short)
    with pytest.raises(ValueError, match="massless"):
        band_truths.capped_band_truth(replace(scene, object=replace(band, mass=0.01)))
    beside = tuple((x + 0.1, y, z) for x, y, z in band.points)  # not wound round the post
    with pytest.raises(ValueError, match="wound"):
        band_truths.capped_band_truth(replace(scene, object=replace(band, points=beside)))


# ---- band shapes -----------------------------------------------------------------------------


def test_regular_polygon_helpers_match_hand_values() -> None:
    # A unit-perimeter hexagon: side 1/6, circumradius 1/6, inradius 1/6 · √3/2.
    assert circumradius(1.0, 6) == pytest.approx(1 / 6)
    assert inradius(1.0, 6) == pytest.approx(math.sqrt(3) / 12)
    # A square round a unit disc: perimeter 8; a triangle: 6√3.
    assert enclosing_perimeter(1.0, 4) == pytest.approx(8.0)
    assert enclosing_perimeter(1.0, 3) == pytest.approx(6 * math.sqrt(3))
    ring = np.array(ring_points((1.0, 2.0), 0.5, 5, 3.0))
    assert np.allclose(np.linalg.norm(ring[:, :2] - [1.0, 2.0], axis=1), 0.5) and np.allclose(ring[:, 2], 3.0)
    sides = np.linalg.norm(np.roll(ring, -1, axis=0) - ring, axis=1)
    assert np.allclose(sides, 2 * 0.5 * math.sin(math.pi / 5))


def test_least_stretch_energy_is_equal_stretches() -> None:
    # 3 segments, rest 0.3 m in all, length 0.6 m: stretches 0.1 m each, 3 · ½ · 10 · 0.01 = 0.15 J.
    assert band_truths.least_stretch_energy(0.6, 0.3, 3, 10.0) == pytest.approx(0.15)
    assert band_truths.least_stretch_energy(0.2, 0.3, 3, 10.0) == 0.0


# ---- the hourglass -----------------------------------------------------------------------------

HOURGLASS = ROOT / "scenes" / "meshes" / "hourglass.obj"


def test_the_hourglass_mesh_is_two_convex_frustums_with_the_rims_and_waist_it_says(client: int) -> None:
    from softfix_cli.scene.meshes import convex_pieces, obj_objects

    assert convex_pieces(HOURGLASS)
    lower, upper = obj_objects(HOURGLASS)
    for part, (z_rim, z_waist) in ((lower, (-0.15, 0.0)), (upper, (0.15, 0.0))):
        radius = np.linalg.norm(part[:, :2], axis=1)
        assert np.allclose(radius[np.isclose(part[:, 2], z_rim)].max(), 0.05, atol=1e-7)
        assert np.allclose(radius[np.isclose(part[:, 2], z_waist)].max(), 0.015, atol=1e-7)
    body = load_mesh(client, HOURGLASS)
    r, slack = 0.002, 0.05 * (1 - math.cos(math.pi / 64)) + 5e-5  # the 64-gon inside R; PyBullet's snapping
    for z_rim in (-0.15, 0.15):
        for phase in (0.0, 0.2):
            # Level with a rim, the hexagon whose sides touch R + r touches; 0.5 mm smaller: 0.5 mm deep.
            for shrink in (0.0, 0.0005):
                hexagon = ring_points((0, 0), (0.052 - shrink) / math.cos(math.pi / 6), 6, z_rim, phase)
                depth = band_distance(client, [body], [*hexagon, hexagon[0]], r)
                assert -shrink - 5e-5 <= depth <= -shrink + slack
            # 3 mm inside the rim's height the frustum is narrower: the same hexagon is free.
            inside = ring_points((0, 0), 0.052 / math.cos(math.pi / 6), 6, z_rim * 0.98, phase)
            assert band_distance(client, [body], [*inside, inside[0]], r) > 0.0005
    # At the waist: the start hexagon's sides (0.0303109 m from the axis) are (0.0303109 − 0.015)
    # cos α − r from the cones, tan α = 0.035 / 0.15.
    start = ring_points((0, 0), 0.035, 6, 0.0)
    expected = (0.035 * math.cos(math.pi / 6) - 0.015) * 0.15 / math.hypot(0.15, 0.035) - r
    assert band_distance(client, [body], [*start, start[0]], r) == pytest.approx(expected, abs=5e-5)


def test_the_hourglass_estimate_is_the_hand_computed_number() -> None:
    scene = load_scene(ROOT / "configs" / "band_hourglass.yaml")
    estimate = band_truths.hourglass_estimate(scene)
    # By hand: P = 12 · 0.052 / √3 = 0.360267 m; 6 · ½ · 25 · ((0.360267 − 0.21) / 6)² = 0.047042 J;
    # the band's weight 0.049050 N over 0.15 m: 0.007358 J.
    assert estimate["lower"] == pytest.approx(0.047042 - 0.007358, abs=2e-6)
    assert estimate["upper"] == pytest.approx(0.047042 + 0.007358, abs=2e-6)
    assert estimate["escape"] == estimate["lower"]


@pytest.mark.parametrize("n", range(3, 10))
def test_a_band_variant_is_a_regular_ngon_at_the_waist_with_the_same_rest_length(n: int, client: int) -> None:
    from softfix_cli.scene.band_shapes import band_variant

    scene = load_scene(ROOT / "configs" / "band_hourglass.yaml")
    variant = band_variant(scene, n)
    band = variant.object
    assert isinstance(band, BandSpec) and band.point_count == n and variant.name == f"band_hourglass_{n}"
    points = np.array(band.points)
    sides = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    assert np.allclose(sides, 0.21 / n) and np.isclose(band.rest_length, 0.21 / n)
    assert np.allclose(points[:, 2], 0.2) and np.allclose(points.mean(axis=0)[:2], 0.0, atol=1e-9)
    assert (band.stiffness, band.radius, band.mass) == (25.0, 0.002, 0.005)
    assert (
        band_distance(client, [load_mesh(client, HOURGLASS, (0, 0, 0.2))], band_vertices(band), 0.002) > 0.001
    )
    if n == 6:  # the config's own band
        assert np.allclose(points, scene.object.points, atol=1e-7)


# ---- the mask band behind the ear --------------------------------------------------------------


def test_the_ear_is_where_its_params_say_and_the_mask_bands_ends_are_beyond_it(client: int) -> None:
    scene = load_scene(ROOT / "configs" / "band_mask_ear.yaml")
    (body,) = scene_bodies(client, ROOT / "configs" / "band_mask_ear.yaml")
    low, high = pb.getAABB(body, -1, physicsClientId=client)
    assert low == pytest.approx((-0.1, -0.12, -0.1), abs=1e-9)
    assert high == pytest.approx((0.1, 0.02, 0.1), abs=1e-9)  # the pinna's outer face: y = 0.012 + 0.008
    band = scene.object
    assert isinstance(band, BandSpec) and not band.closed
    # The goal region of an open band needs its ends beyond a face of the obstacles' box (+y here).
    assert all(end[1] > 0.02 + band.radius + 0.001 for end in band.ends)
    # The route of the estimate: from each end to the pinna's back corner inflated by r, in the
    # pinna's mid-plane, and down its back: touching; 0.5 mm in, 0.5 mm deep.
    a, b = np.array(band.ends)
    for inward in (0.0, 0.0005):
        top = np.array([-0.052 + inward, 0.016, 0.037 - inward])
        bottom = top * [1, 1, -1]
        back = [top + (bottom - top) * k / 5 for k in range(6)]
        assert band_distance(client, [body], [a, *back, b], 0.002) == pytest.approx(-inward, abs=1e-9)


def test_the_mask_ear_estimate_is_the_hand_computed_number() -> None:
    scene = load_scene(ROOT / "configs" / "band_mask_ear.yaml")
    # By hand: |(0.03, 0.025, 0.045) − (−0.052, 0.016, 0.037)| = √(0.082² + 0.009² + 0.008²) = 0.0828794 m;
    # L* = 2 · 0.0828794 + 0.074 = 0.2397589 m; Λ = 0.1369694 m; 7 · ½ · 50 · (0.1027895 / 7)² = 0.0377345 J.
    assert band_truths.mask_ear_estimate(scene) == pytest.approx(0.0377345, abs=2e-7)


# ---- the handle on the hook ----------------------------------------------------------------------


def test_the_handle_hangs_at_rest_and_its_estimates_route_clears_the_tip(client: int) -> None:
    from softfix_cli.physics.band import BandModel

    config = ROOT / "configs" / "band_handle_hook.yaml"
    scene = load_scene(config)
    band = scene.object
    assert isinstance(band, BandSpec) and band.inextensible and band.closed
    points = np.array(band.points)
    assert not BandModel.of(band, scene.gravity).overstretched(points.ravel())[0]
    (hook,) = scene_bodies(client, config)
    # Moved centre to centre from the bend's lowest point (0, 0, 0.46) to the tip's top
    # (0.04, 0, 0.58), the loop clears the tip; 1 mm lower it does not.
    for drop, free in ((0.0, True), (0.001, False)):
        moved = points + (0.04, 0.0, 0.12 - drop)
        assert (band_distance(client, [hook], [*moved, moved[0]], band.radius) > 0) == free
    # The start rests on the tube: 1 mm lower as a whole, it is in it.
    assert band_distance(client, [hook], [*(points - (0, 0, 0.001)), points[0] - (0, 0, 0.001)], 0.003) < 0


def test_the_handle_hook_estimate_is_the_hand_computed_number() -> None:
    scene = load_scene(ROOT / "configs" / "band_handle_hook.yaml")
    assert band_truths.handle_hook_estimate(scene) == pytest.approx(0.05 * 9.81 * 0.12)  # 0.05886 J


def test_a_closed_band_may_say_it_has_no_ends_with_an_empty_list() -> None:
    """`ends: []` on a closed band is the same as leaving the key out; fixed ends are refused."""
    from softfix_cli.errors import ConfigError
    from softfix_cli.scene.config import scene_from_dict

    band = {"points": [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]}
    with_empty = scene_from_dict({"name": "b", "object": {"band": {**band, "ends": []}}})
    assert with_empty == scene_from_dict({"name": "b", "object": {"band": band}})
    with pytest.raises(ConfigError, match="a closed band has no fixed ends"):
        scene_from_dict({"name": "b", "object": {"band": {**band, "ends": [[0, 0, 0], [1, 1, 1]]}}})
