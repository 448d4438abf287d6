"""Both planners against closed-form escape energies on small static scenes (seeded)."""

from __future__ import annotations

import math

import pytest

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from tests.conftest import make_scene

G = 9.81
TRUTH_SPHERE_CUP = 0.2 * G * 0.15  # m g H: the centre must rise by the wall height H = 0.15 m


@pytest.fixture(scope="module")
def cup_problem():
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.05]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}],
    )
    world = World(scene, tolerance=0.001)
    problem = build_problem(world, world.start_configuration())
    yield problem
    world.close()


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_sphere_in_cup_escape_energy_is_m_g_h(cup_problem, planner) -> None:
    result = run_planner(cup_problem, planner, seed=1, time_limit=6.0)
    assert result.found
    # An upper bound, up to the collision tolerance: the sphere may sink 1 mm into the wall's
    # edge, so the bound can sit up to m g · 1 mm (0.7 %) below m g H.
    lowest = TRUTH_SPHERE_CUP - 0.2 * G * 0.001
    assert lowest - 1e-9 <= result.escape_energy <= 1.05 * TRUTH_SPHERE_CUP
    assert result.start_energy == pytest.approx(0.2 * G * 0.05)
    # The stored path starts at the start and its critical state carries the bound.
    assert (result.path[0] == cup_problem.start).all()
    assert cup_problem.world.energy.total_one(result.critical) - result.start_energy == pytest.approx(
        result.escape_energy, abs=1e-9
    )
    # No sideways move is free; lifting over the wall first is, at a bound no lower than m g H.
    assert lowest - 1e-9 <= result.escape_energy <= result.probe_energy
    times = [t for t, _ in result.trace]
    bounds = [b for _, b in result.trace]
    assert times == sorted(times) and bounds == sorted(bounds, reverse=True)


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_chain_on_a_plate_escapes_for_free(planner) -> None:
    # A chain lying on an open plate can slide off sideways and fall: escape energy 0, found
    # by the trivial escape before any sampling.
    scene = make_scene(
        {"asset": "chain", "params": {"links": 4, "radius": 0.015}, "position": [0.0, 0.0, 0.015]},
        [{"asset": "plate", "params": {"width": 0.6}}],
    )
    world = World(scene)
    problem = build_problem(world, world.start_configuration())
    result = run_planner(problem, planner, seed=2, time_limit=2.0)
    assert result.escape_energy == 0.0
    assert result.probe_energy == 0.0
    world.close()


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_bent_chain_in_free_space_escapes_for_free(planner) -> None:
    scene = make_scene(
        {"asset": "chain", "params": {"links": 3}, "joints": [0.3, -0.2], "stiffness": 0.5}, []
    )
    world = World(scene)
    start = world.start_configuration()
    problem = build_problem(world, start)
    result = run_planner(problem, planner, seed=3, time_limit=2.0)
    assert result.escape_energy == 0.0
    # The start energy includes the springs' ½ k α².
    grav = world.energy.gravitational(start[None])[0]
    assert result.start_energy == pytest.approx(grav + 0.5 * 0.5 * (0.3**2 + 0.2**2))
    world.close()


@pytest.mark.parametrize("planner", ["bitstar", "incremental"])
def test_sphere_in_a_closed_box_finds_no_escape(planner) -> None:
    # A cup with a lid is a cage: no escape path exists, the bound stays +inf.
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.05}, "position": [0.0, 0.0, 0.05]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}},
         {"asset": "plate", "params": {"width": 0.34, "thickness": 0.02}, "position": [0.0, 0.0, 0.17]}],
    )  # fmt: skip
    world = World(scene)
    problem = build_problem(world, make_configuration([0, 0, 0.05], [0, 0, 0, 1]))
    result = run_planner(problem, planner, seed=4, time_limit=1.0)
    assert not result.found and result.escape_energy == math.inf and result.path is None
    world.close()
