"""Meshes as collision geometry: PyBullet's convex margin, decomposition, hull and concave modes."""

from __future__ import annotations

import logging
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from softfix_cli.errors import ConfigError, GeometryWarning
from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from softfix_cli.scene.decomposition import cache_dir, decompose
from softfix_cli.scene.meshes import mesh_shape, solid_mass_properties
from tests.conftest import MESHES, make_scene

G = 9.81
SPHERE = {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.05]}
#: The round cup's wall top is H = 0.15 m above its floor: escape energy m g H for the sphere.
TRUTH_CUP = 0.2 * G * 0.15


def cube_obj(path: Path, half: float = 0.1) -> Path:
    """A closed cube mesh of half-width `half` m centred on the origin, outward-facing."""
    v = [(x, y, z) for x in (-half, half) for y in (-half, half) for z in (-half, half)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [f for a, b, c, d in quads for f in ((a, b, c), (a, c, d))]
    lines = ["o cube"] + [f"v {x} {y} {z}" for x, y, z in v]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_convex_mesh_distances_have_the_margin_taken_off(tmp_path) -> None:
    # A sphere (r = 0.05 m) beside a convex cube mesh (faces at x = ±0.1 m): its true distance to the
    # face is x − 0.15. PyBullet reports 1 mm less; the world must report the true depth.
    cube = cube_obj(tmp_path / "cube.obj")
    world = World(make_scene(SPHERE, [{"mesh": str(cube)}]), tolerance=0.001)
    assert world.margins[world.obstacles[0]] == {-1: pytest.approx(0.001)}
    for gap in (0.002, 0.0, -0.0005, -0.0009):
        assert not world.in_collision(make_configuration([0.15 + gap, 0.01, 0.02], [0, 0, 0, 1])), gap
    for gap in (-0.0012, -0.002, -0.004):
        config = make_configuration([0.15 + gap, 0.01, 0.02], [0, 0, 0, 1])
        assert world.in_collision(config), gap
        (contact,) = world.penetrations(config)
        assert contact.depth == pytest.approx(-gap, abs=2e-5)
        assert contact.normal == pytest.approx([1.0, 0.0, 0.0], abs=1e-6)
    world.close()


def test_mesh_volumes_and_solid_mass_properties(tmp_path) -> None:
    cube = cube_obj(tmp_path / "cube.obj")
    shape = mesh_shape(cube, (1.0, 2.0, 1.0))
    assert shape.volume == pytest.approx(0.2 * 0.4 * 0.2) and shape.convex and shape.parts == 1
    # A solid box a × b × c of mass m: I_xx = m (b² + c²) / 12.
    com, inertia = solid_mass_properties(cube, (1.0, 2.0, 1.0), 3.0)
    assert com == pytest.approx([0, 0, 0], abs=1e-12)
    assert np.diag(inertia) == pytest.approx([3.0 * (0.16 + 0.04) / 12, 3.0 * 0.08 / 12, 3.0 * 0.2 / 12])
    cup = mesh_shape(MESHES / "round_cup.obj")
    # π (R² h − r² h') of the revolved profile, faceted with 48 sides: within 1 %.
    assert cup.volume == pytest.approx(math.pi * (0.17**2 * 0.17 - 0.15**2 * 0.15), rel=0.01)
    assert not cup.convex and cup.hull_ratio > 3


def test_mesh_short_form_object_gets_mass_and_centre_of_mass(tmp_path) -> None:
    cube = cube_obj(tmp_path / "cube.obj", half=0.05)
    scene = make_scene({"mesh": str(cube), "mass": 0.5, "position": [0, 0, 1]}, [])
    world = World(scene)
    assert world.chain.total_mass == pytest.approx(0.5)
    assert world.energy.total_one(world.start_configuration()) == pytest.approx(0.5 * G * 1.0)
    world.close()


@pytest.fixture(scope="module")
def decomposed_cup():
    """The sphere on the floor of a round cup given as one closed non-convex OBJ surface."""
    world = World(make_scene(SPHERE, [{"mesh": str(MESHES / "round_cup.obj")}]), tolerance=0.001)
    yield world
    world.close()


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_sphere_in_a_mesh_cup_escapes_at_m_g_h(decomposed_cup, planner) -> None:
    world = decomposed_cup
    assert world.margins[world.obstacles[0]], "decomposed into convex pieces"
    problem = build_problem(world, world.start_configuration())
    result = run_planner(problem, planner, seed=1, time_limit=5.0)
    assert result.found
    # The pieces stand at most the bulge limit (2 mm) outside the cup: within 3 %.
    assert result.escape_energy == pytest.approx(TRUTH_CUP, rel=0.03)
    # Its critical state is the sphere over the wall top (z = 0.15 + r), not over a filled cup.
    assert result.critical[2] == pytest.approx(0.20, abs=0.006)


def test_decomposition_is_cached_by_content_and_settings(decomposed_cup, caplog) -> None:
    from softfix_cli.scene.specs import CollisionSpec

    mesh = MESHES / "round_cup.obj"
    first = decompose(mesh, CollisionSpec())  # decomposed by the fixture's world
    assert first.path.parent == cache_dir() and first.pieces > 3
    with caplog.at_level(logging.INFO, logger="softfix"):
        again = decompose(mesh, CollisionSpec())
        assert again == first and "decomposing" not in caplog.text
        coarse = decompose(mesh, CollisionSpec(threshold=0.05, max_bulge=1.0))
    assert coarse.path != first.path and "decomposing" in caplog.text
    assert 1.0 < first.volume_ratio < 1.5


def test_hull_mode_warns_with_the_volume_ratio() -> None:
    obstacle = {"mesh": str(MESHES / "round_cup.obj"), "collision": {"mode": "hull"}}
    scene = make_scene({**SPHERE, "position": [0.0, 0.0, 0.5]}, [obstacle])
    with pytest.warns(GeometryWarning, match=r"round_cup\.obj .* is 3\.\d\d x the mesh's volume"):
        world = World(scene)
    # The hull is a solid dome: the floor of the cup is inside it.
    assert world.in_collision(make_configuration([0, 0, 0.05], [0, 0, 0, 1]))
    world.close()


def test_a_convex_mesh_gets_no_warning_and_no_decomposition(tmp_path, caplog) -> None:
    cube = cube_obj(tmp_path / "cube.obj")
    with warnings.catch_warnings(), caplog.at_level(logging.INFO, logger="softfix"):
        warnings.simplefilter("error")
        World(make_scene(SPHERE, [{"mesh": str(cube), "collision": {"mode": "hull"}}])).close()
        World(make_scene(SPHERE, [{"mesh": str(cube)}])).close()
    assert "decomposing" not in caplog.text


def test_concave_mode_keeps_the_exact_surface() -> None:
    obstacle = {"mesh": str(MESHES / "round_cup.obj"), "collision": {"mode": "concave"}}
    world = World(make_scene(SPHERE, [obstacle]), tolerance=0.001)
    assert world.margins[world.obstacles[0]] == {}  # triangle meshes carry no margin
    # The floor's top face is exactly z = 0: 0.5 mm in is free, 2 mm is not.
    assert not world.in_collision(make_configuration([0.08, 0.03, 0.0495], [0, 0, 0, 1]))
    contacts = world.penetrations(make_configuration([0.08, 0.03, 0.048], [0, 0, 0, 1]))
    assert max(c.depth for c in contacts) == pytest.approx(0.002, abs=1e-5)
    problem = build_problem(world, world.start_configuration())
    result = run_planner(problem, "incremental", seed=2, time_limit=3.0)
    assert TRUTH_CUP - 0.2 * G * 0.001 - 1e-9 <= result.escape_energy <= 1.03 * TRUTH_CUP
    world.close()


def test_concave_urdf_attribute_on_the_link_is_honoured(tmp_path) -> None:
    urdf = tmp_path / "cup.urdf"
    urdf.write_text(
        f'<robot name="cup"><link name="cup" concave="yes"><collision><geometry>'
        f'<mesh filename="{MESHES / "round_cup.obj"}"/></geometry></collision></link></robot>'
    )
    world = World(make_scene(SPHERE, [{"urdf": str(urdf)}]))
    assert not world.in_collision(world.start_configuration())  # not a solid dome
    world.close()


def test_concave_object_is_refused(tmp_path) -> None:
    obj = {"mesh": str(MESHES / "torus.obj"), "mass": 0.1, "collision": {"mode": "concave"}}
    with pytest.raises(ConfigError, match="object.collision.mode"):
        make_scene(obj, [])
