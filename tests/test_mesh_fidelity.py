"""Meshes kept as the user drew them: the pieces' bulge, refusing a decomposition that changes the
answer, a damaged cache entry recomputed, convex pieces made elsewhere used as they are."""

from __future__ import annotations

import json
import logging
import math
import re
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
import trimesh

from softfix_cli.errors import ConfigError
from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from softfix_cli.scene import decomposition, meshes
from softfix_cli.scene.decomposition import bulge_limit, cache_dir, decompose
from softfix_cli.scene.mesh_distance import SurfaceDistance, bulge, hull_gap
from softfix_cli.scene.mesh_flat_regions import merge_flat_regions
from softfix_cli.scene.meshes import convex_pieces, obj_objects, read_mesh, triangle_count
from softfix_cli.scene.specs import CollisionSpec
from tests.conftest import MESHES, make_scene

G = 9.81
PYBULLET_DATA = Path(pybullet_data.getDataPath())


def box_points(lower: tuple[float, float, float], upper: tuple[float, float, float]) -> np.ndarray:
    """The 8 corners of an axis-aligned box (m)."""
    return np.array([[x, y, z] for x in (lower[0], upper[0]) for y in (lower[1], upper[1])
                     for z in (lower[2], upper[2])])  # fmt: skip


def box_signed_distance(points: np.ndarray, half: float) -> np.ndarray:
    """The exact signed distance (m, negative inside) of points to the cube [-half, half]³."""
    q = np.abs(points) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    return outside + np.minimum(q.max(axis=1), 0.0)


@pytest.fixture(scope="module")
def cube() -> SurfaceDistance:
    return SurfaceDistance(trimesh.creation.box(extents=(0.2, 0.2, 0.2)))


def test_signed_distance_to_a_cube_matches_the_closed_form(cube) -> None:
    points = np.random.default_rng(3).uniform(-0.3, 0.3, size=(3000, 3))
    assert cube.solid
    assert cube.signed_distance(points) == pytest.approx(box_signed_distance(points, 0.1), abs=1e-12)


def test_signed_distance_to_the_voxel_basket_at_known_points() -> None:
    # The basket's solid (scenes/meshes/make_meshes.py): walls 0.02 m thick around x, y in
    # [-0.10, 0.10], tops at z = 0.12, a notch in the +x wall for |y| < 0.04 down to z = 0.05.
    surface = SurfaceDistance(read_mesh(MESHES / "basket.obj"))
    points = np.array([
        [0.11, 0.0, 0.10],    # in the notch: 0.04 m from its sides, 0.05 m from its sill
        [0.11, 0.0, 0.06],    # in the notch, 1 cm above the sill
        [0.11, 0.0, 0.13],    # above the notch: nearest the wall tops' edges at |y| = 0.04, z = 0.12
        [0.11, 0.08, 0.11],   # inside the +x wall, 1 cm below its top
        [0.0, 0.0, 0.05],     # inside the basket, 5 cm above the floor
        [-0.13, 0.0, 0.05],   # outside the -x wall by 1 cm
    ])  # fmt: skip
    expected = [0.04, 0.01, math.hypot(0.04, 0.01), -0.01, 0.05, 0.01]
    assert surface.signed_distance(points) == pytest.approx(expected, abs=1e-12)


def test_bulge_of_pieces_sticking_out_by_a_known_distance(cube) -> None:
    flush = bulge([box_points((-0.1, -0.1, -0.1), (0.1, 0.1, 0.1))], cube, samples=4000)
    assert flush.measured == pytest.approx(0.0, abs=1e-12)
    inside = bulge([box_points((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05))], cube, samples=4000)
    assert inside.measured == 0.0 and inside.bound == 0.0
    # A slab 1 cm past the +x face: every point of its outer face is 1 cm out.
    face = bulge([box_points((-0.1, -0.1, -0.1), (0.11, 0.1, 0.1))], cube, samples=4000)
    assert face.measured == pytest.approx(0.01, abs=1e-12)
    # 1 cm past three faces: the far corner is √3 cm from the cube's corner; samples are patch
    # centroids, so the measure comes within the patches' size of it, and the bound above it.
    corner = bulge([box_points((-0.1, -0.1, -0.1), (0.11, 0.11, 0.11))], cube, samples=4000)
    assert 0.0172 < corner.measured <= math.sqrt(3) * 0.01 <= corner.bound
    # Pieces count together: the worst one decides.
    both = bulge([box_points((-0.1, -0.1, -0.1), (0.0, 0.1, 0.1)),
                  box_points((0.0, -0.1, -0.1), (0.1, 0.1, 0.13))], cube, samples=4000)  # fmt: skip
    assert both.measured == pytest.approx(0.03, abs=1e-12)


def test_overlapping_closed_parts_bound_their_union() -> None:
    # Two cubes of 0.2 m overlapping by half, as one mesh (a union of voxel cubes is such a mesh):
    # the first cube's +x face at x = 0.1 lies inside the second, so a piece whose face is 2 cm
    # past it (nearer to it than to any face of the second) is inside the union, and one reaching
    # 1 cm past the second's +x face is 1 cm out.
    a = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    b = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    b.apply_translation((0.1, 0.0, 0.0))
    union = SurfaceDistance(trimesh.util.concatenate([a, b]))
    inside = bulge([box_points((-0.1, -0.1, -0.1), (0.12, 0.1, 0.1))], union, samples=3000)
    assert inside.measured == pytest.approx(0.0, abs=1e-12)
    past = bulge([box_points((-0.1, -0.1, -0.1), (0.21, 0.1, 0.1))], union, samples=3000)
    assert past.measured == pytest.approx(0.01, abs=1e-12)
    points = np.array([[0.12, 0.0, 0.0], [0.25, 0.0, 0.0], [-0.15, 0.0, 0.0]])
    assert list(union.inside(points)) == [True, False, False]
    assert union.signed_distance(points[:1]) == pytest.approx([0.02])  # (the nearest face alone is wrong)


def test_an_open_surface_counts_every_point_as_outside() -> None:
    # A square sheet at z = 0: a box from z = -0.004 to 0.006 over it stands 6 mm off it.
    sheet = trimesh.Trimesh(vertices=[[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0]],
                            faces=[[0, 1, 2], [0, 2, 3]])  # fmt: skip
    surface = SurfaceDistance(sheet)
    assert not surface.solid
    slab = bulge([box_points((-0.05, -0.05, -0.004), (0.05, 0.05, 0.006))], surface, samples=2000)
    assert slab.measured == pytest.approx(0.006, abs=1e-12)


def voxel_l_shape(path: Path) -> Path:
    """An L-shaped solid (two boxes of 0.1 × 0.04 × 0.04 m and 0.04 × 0.1 × 0.04 m meeting at a
    corner) as a voxel surface of 0.02 m voxels: non-convex, cheap to decompose."""
    from scenes.meshes.make_meshes import voxel_surface, write_obj

    solid = np.zeros((5, 5, 2), dtype=bool)
    solid[:, :2, :] = True
    solid[:2, :, :] = True
    write_obj(path, "l_shape", *voxel_surface(solid, 0.02, (0.0, 0.0, 0.0)))
    return path


def test_coacd_keeps_the_l_shape_exactly_and_the_cache_has_it(tmp_path, caplog) -> None:
    mesh = voxel_l_shape(tmp_path / "l.obj")
    first = decompose(mesh, CollisionSpec())
    assert first.method == "coacd" and first.pieces >= 2
    assert first.bulge < 1e-4  # two boxes: its convex pieces, to CoACD's rounding (7 µm here)
    assert first.volume_ratio == pytest.approx(1.0, abs=0.01)
    assert first.path.parent == cache_dir() and len(obj_objects(first.path)) == first.pieces
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="softfix"):
        again = decompose(mesh, CollisionSpec())
    assert again == first and "decomposing" not in caplog.text


@pytest.mark.parametrize("damage", ["truncate the pieces", "truncate the record", "drop pieces"])
def test_a_damaged_cache_entry_is_decomposed_again(tmp_path, caplog, damage) -> None:
    mesh = voxel_l_shape(tmp_path / "l.obj")
    good = decompose(mesh, CollisionSpec())
    info = good.path.with_suffix(".json")
    body = good.path.read_bytes()
    if damage == "truncate the pieces":  # a write cut short: half the file
        good.path.write_bytes(body[: len(body) // 2])
    elif damage == "truncate the record":
        info.write_text(info.read_text()[:40])
    else:  # a consistent-looking OBJ with a piece missing, and its digest updated to match
        text = body.decode()
        good.path.write_text(text[: text.rindex("\no ")] + "\n")
        record = json.loads(info.read_text())
        import hashlib

        record["obj_sha256"] = hashlib.sha256(good.path.read_bytes()).hexdigest()
        info.write_text(json.dumps(record))
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="softfix"):
        again = decompose(mesh, CollisionSpec())
    assert "is damaged" in caplog.text and "decomposing" in caplog.text
    assert again.path == good.path and again.pieces == good.pieces
    assert again.path.read_bytes() == body  # (CoACD is seeded: the same pieces again)
    assert len(obj_objects(again.path)) == again.pieces


def test_a_decomposition_bulging_past_the_limit_is_refused_naming_file_and_bulge(monkeypatch) -> None:
    # V-HACD at a coarse voxel count on the basket: its pieces bridge the notch.
    coarse = {"resolution": 100_000, "concavity": 0.001, "maxNumVerticesPerCH": 64}
    monkeypatch.setattr(decomposition, "attempts", lambda spec, method: [("vhacd", coarse)])
    spec = CollisionSpec(decomposer="vhacd", max_bulge=0.002)
    with pytest.raises(ConfigError, match=r"basket\.obj: its convex pieces \(vhacd, .* stand (\d+\.\d) mm "
                       r"outside the mesh .*limit 2\.0 mm.*mode: concave") as info:  # fmt: skip
        decompose(MESHES / "basket.obj", spec)
    stood = float(info.value.args[0].split(" stand ")[1].split(" mm")[0])
    # The same decomposition accepted with a larger limit reports that bulge, past the limit.
    accepted = decompose(MESHES / "basket.obj", CollisionSpec(decomposer="vhacd", max_bulge=1.0))
    assert stood == pytest.approx(1000 * accepted.bulge, abs=0.05) and stood > 2.0
    # The mesh scaled by 2: the bulge counts in the scaled units.
    assert decompose(MESHES / "basket.obj", CollisionSpec(decomposer="vhacd", max_bulge=1.0), 2.0) == accepted


def test_the_limit_follows_the_collision_tolerance() -> None:
    assert bulge_limit(0.001) == pytest.approx(0.002)
    assert bulge_limit(0.004) == pytest.approx(0.008)
    assert bulge_limit(0.0) == pytest.approx(decomposition.MIN_BULGE)


@pytest.mark.parametrize("name", ["duck_vhacd.obj", "teddy2_VHACD_CHs.obj"])
def test_convex_pieces_made_elsewhere_are_used_as_they_are(name, caplog) -> None:
    path = PYBULLET_DATA / name
    objects = sum(1 for line in path.read_text().splitlines() if line.startswith("o "))
    assert convex_pieces(path) and len(obj_objects(path)) == objects
    sphere = {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 5.0]}
    with caplog.at_level(logging.INFO, logger="softfix"):
        world = World(make_scene(sphere, [{"mesh": str(path)}]))
    assert "decomposing" not in caplog.text
    from softfix_cli.physics.bullet import pb

    shapes = pb.getCollisionShapeData(world.obstacles[0], -1, physicsClientId=world.client)
    assert shapes[0][4].decode() == str(path)  # the user's file itself, not a decomposition
    world.close()


def test_a_file_of_objects_is_not_convex_pieces_when_one_is_not_convex(tmp_path) -> None:
    assert not convex_pieces(MESHES / "torus.obj")  # one object
    torus = (MESHES / "torus.obj").read_text().splitlines()
    vertices = sum(1 for line in torus if line.startswith("v "))
    cube = ["o cube"] + [f"v {x} {y} {z}" for x, y, z in box_points((1, 1, 1), (2, 2, 2))]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    cube += [
        f"f {a + vertices + 1} {b + vertices + 1} {c + vertices + 1} {d + vertices + 1}"
        for a, b, c, d in quads
    ]
    both = tmp_path / "both.obj"
    both.write_text("\n".join(torus + cube) + "\n")
    assert len(obj_objects(both)) == 2 and not convex_pieces(both)


def test_auto_decomposes_a_mesh_too_large_for_coacd_with_vhacd(tmp_path, caplog, monkeypatch) -> None:
    mesh = voxel_l_shape(tmp_path / "l.obj")
    assert decomposition.decomposer(mesh, CollisionSpec()) == "coacd"
    monkeypatch.setattr(decomposition, "COACD_MAX_TRIANGLES", 100)  # the L has 144
    with caplog.at_level(logging.INFO, logger="softfix"):
        assert decomposition.decomposer(mesh, CollisionSpec()) == "vhacd"
        assert decomposition.decomposer(mesh, CollisionSpec(decomposer="coacd")) == "coacd"
    assert caplog.text.count("has 144 triangles: CoACD would take") == 1


def test_a_large_mesh_is_announced_before_it_is_read(tmp_path, caplog, monkeypatch) -> None:
    mesh = voxel_l_shape(tmp_path / "l.obj")
    count = sum(1 for line in mesh.read_text().splitlines() if line.startswith("f "))
    assert triangle_count(mesh) == count
    stl = tmp_path / "l.stl"
    trimesh.load(str(mesh), force="mesh").export(str(stl))  # (not read_mesh: that would announce it now)
    assert triangle_count(stl) == count
    monkeypatch.setattr(meshes, "LARGE_MESH_TRIANGLES", count - 1)
    with caplog.at_level(logging.INFO, logger="softfix"):
        read_mesh(mesh)
        read_mesh(mesh)
    assert caplog.text.count(f"l.obj has {count:,} triangles") == 1


@pytest.fixture(scope="module")
def basket_world():
    """The cube (0.06 m, 0.1 kg) in the voxel basket of scenes/meshes/basket.yaml, decomposed by
    default: escape energy m g h_s = 0.1 · 9.81 · 0.05 J over the notch's sill."""
    from softfix_cli.scene.config import load_scene

    world = World(load_scene(MESHES / "basket.yaml"), tolerance=0.001)
    yield world
    world.close()


def test_the_default_decomposition_keeps_the_basket_notch(basket_world) -> None:
    world = basket_world
    # The cube over the sill (its bottom 1.5 mm above it) is free; 1.5 mm into it is not.
    over = make_configuration([0.11, 0.0, 0.05 + 0.03 + 0.0015], [0, 0, 0, 1])
    into = make_configuration([0.11, 0.0, 0.05 + 0.03 - 0.0015], [0, 0, 0, 1])
    assert not world.in_collision(over) and world.in_collision(into)
    problem = build_problem(world, world.start_configuration())
    result = run_planner(problem, "incremental", seed=1, time_limit=4.0)
    truth = 0.1 * G * 0.05
    assert truth - 0.1 * G * 0.001 - 1e-9 <= result.escape_energy <= 1.03 * truth


def test_merging_flat_regions_keeps_the_exact_surface() -> None:
    mesh = read_mesh(MESHES / "basket.obj")
    vertices, faces = merge_flat_regions(mesh.vertices, mesh.faces)
    merged = trimesh.Trimesh(vertices, faces, process=False)
    assert len(faces) < len(mesh.faces) / 50
    # The basket's volume by hand: outer block, less the inside, less the notch (m³).
    volume = 0.24 * 0.24 * 0.14 - 0.2 * 0.2 * 0.12 - 0.02 * 0.08 * 0.07
    assert merged.is_watertight and merged.volume == pytest.approx(volume, abs=1e-15)
    assert merged.area == pytest.approx(mesh.area, abs=1e-15)
    # Every vertex of the voxel surface lies on the merged one, whose vertices are some of them.
    on = SurfaceDistance(merged).signed_distance(mesh.vertices)
    assert np.abs(on).max() < 1e-12
    assert {tuple(v) for v in vertices.tolist()} <= {tuple(v) for v in mesh.vertices.tolist()}
    # A curved surface has nothing to merge.
    torus = read_mesh(MESHES / "torus.obj")
    assert len(merge_flat_regions(torus.vertices, torus.faces)[1]) == len(torus.faces)


def test_a_concave_obstacle_checks_its_merged_surface_with_the_same_answers(monkeypatch) -> None:
    from softfix_cli.scene import bodies

    cube = {"asset": "box", "params": {"size_x": 0.06, "size_y": 0.06, "size_z": 0.06, "mass": 0.1}}
    obstacle = {"mesh": str(MESHES / "basket.obj"), "collision": {"mode": "concave"}}
    merged = World(make_scene({**cube, "position": [0, 0, 0.03]}, [obstacle]))
    monkeypatch.setattr(bodies, "flat_merged", lambda path: path)
    voxels = World(make_scene({**cube, "position": [0, 0, 0.03]}, [obstacle]))
    from softfix_cli.physics.bullet import pb

    files = [pb.getCollisionShapeData(w.obstacles[0], -1, physicsClientId=w.client)[0][4].decode()
             for w in (merged, voxels)]  # fmt: skip
    assert files[1] == str(MESHES / "basket.obj") and files[0] != files[1]
    rng = np.random.default_rng(5)
    quaternions = rng.normal(size=(400, 4))
    quaternions /= np.linalg.norm(quaternions, axis=1, keepdims=True)
    positions = rng.uniform([-0.13, -0.13, -0.01], [0.13, 0.13, 0.14], size=(400, 3))
    answers = [[w.in_collision(make_configuration(p, q)) for p, q in zip(positions, quaternions)]
               for w in (merged, voxels)]  # fmt: skip
    assert answers[0] == answers[1] and 50 < sum(answers[0]) < 350
    merged.close()
    voxels.close()


@pytest.mark.parametrize(
    ("collision", "message"),
    [
        (
            {"decomposer": "vhcad"},
            "obstacles[0].collision.decomposer = 'vhcad': choose from auto, coacd, vhacd",
        ),
        ({"max_bulge": 0}, "obstacles[0].collision.max_bulge = 0: must be > 0"),
        ({"threshold": 2}, "obstacles[0].collision.threshold = 2: must be"),
    ],
)
def test_bad_decomposition_settings_are_one_line_errors(collision, message) -> None:
    sphere = {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}}
    with pytest.raises(ConfigError, match=re.escape(message)):
        make_scene(sphere, [{"mesh": str(MESHES / "basket.obj"), "collision": collision}])


def test_a_scene_with_the_default_bulge_limit_round_trips() -> None:
    from softfix_cli.scene.config import scene_from_dict

    sphere = {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}}
    scene = make_scene(sphere, [{"mesh": str(MESHES / "basket.obj"), "collision": {"decomposer": "vhacd"}}])
    assert scene.obstacles[0].collision.max_bulge is None
    assert scene_from_dict(scene.to_dict()) == scene


# ---- surfaces as exported: texture seams, open surfaces -----------------------------------------


def test_a_textured_export_reads_as_the_closed_convex_surface_it_is() -> None:
    # pybullet_data's cube.obj repeats each corner once per face (its texture coordinates differ):
    # read by position it is a closed cube of volume 1 (its hull's), so it is used as it is.
    shape = meshes.mesh_shape(PYBULLET_DATA / "cube.obj")
    assert shape.closed and shape.convex and shape.hull_ratio == pytest.approx(1.0)


def test_an_open_surface_that_is_not_convex_is_taken_as_its_hull_with_the_gap_said(tmp_path) -> None:
    # A V-shaped sheet: two 0.1 m × 0.2 m rectangles folded at 90° (α = 45° either side of z). It
    # bounds no solid; its hull is the prism across the V, whose farthest point from the sheet is
    # the middle of the open side: w sin α cos α = 0.05 m off.
    w, length = 0.1, 0.2
    tip = w * math.sin(math.pi / 4), w * math.cos(math.pi / 4)
    verts = [(0, 0, 0), (0, length, 0), (-tip[0], 0, tip[1]), (-tip[0], length, tip[1]),
             (tip[0], 0, tip[1]), (tip[0], length, tip[1])]  # fmt: skip
    faces = [(0, 2, 1), (1, 2, 3), (0, 1, 4), (1, 5, 4)]
    path = tmp_path / "vee.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in verts)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))  # fmt: skip
    assert hull_gap(path) == pytest.approx(w * math.sin(math.pi / 4) * math.cos(math.pi / 4), rel=2e-3)
    scene = make_scene({"asset": "sphere", "position": [0, 0, 1]}, [{"mesh": str(path)}])
    with pytest.warns(Warning, match=r"vee.obj is an open surface and not convex, .* up to 50.0 mm off"):
        World(scene).close()
