"""OMPL's asymptotically optimal planners under the max-energy objective (`planning.ompl_optimal`):
upper bounds on a shipped validation scene with a closed-form truth, and their place in the
registry (selectable by name, never in the defaults or in `--planner all`)."""

from __future__ import annotations

import math

import pytest

from softfix_cli.physics.world import World
from softfix_cli.planning.ompl_optimal import _bottleneck
from softfix_cli.planning.planners import COMPARED, DEFAULT, REGISTRY, make_planner, planner_names
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.run import run_planner
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.planner_names import PLANNER_NAMES
from softfix_cli.stages.validation import CASES
from softfix_cli.stages.verify import path_certificate

OMPL_PLANNERS = ("bitstar-ompl", "rrtstar", "informed-rrtstar", "sorrtstar", "prmstar")
#: A work budget (states checked): the same bounds on any machine, whatever its load; ~1-2 s each
#: here. The time limit is only a cap.
STATES = 25_000
CAP_S = 60.0


@pytest.fixture(scope="module")
def cup():
    """The shipped sphere_cup validation scene (truth m g H, from its parameters)."""
    case = next(c for c in CASES if c.name == "sphere_cup")
    scene = load_scene(case.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    problem = build_problem(world, world.start_configuration())
    weight = scene.object.params["mass"] * scene.gravity
    yield problem, case.truth(scene), weight * world.tolerance
    world.close()


@pytest.mark.parametrize("planner", OMPL_PLANNERS)
def test_ompl_planner_bounds_the_cup_from_above(cup, planner) -> None:
    problem, truth, sink = cup
    result = run_planner(problem, planner, seed=5, time_limit=CAP_S, probe=False, descent=False,
                         budget_states=STATES)  # fmt: skip
    assert result.found and math.isfinite(result.escape_energy)
    # An upper bound: never below m g H, less the m g τ a τ-deep contact at the rim may save.
    assert truth - sink - 1e-9 <= result.escape_energy
    # Planner alone, no probe: 0.2943 J; uniform sampling over a 0.6 m box passes over the wall
    # well below twice that in this budget (a loose check that the search got somewhere).
    assert result.escape_energy <= 2 * truth
    # The kept path is an escape path, swept edge by edge and re-evaluated independently.
    reason, _, rise = path_certificate(problem, result.path)
    assert reason == "" and rise == pytest.approx(result.escape_energy, rel=1e-3, abs=1e-6)
    assert (result.path[0] == problem.start).all() and result.uncertified == 0
    bounds = [b for _, b in result.trace]
    assert bounds == sorted(bounds, reverse=True) and bounds[-1] == result.escape_energy


def test_the_bottleneck_query_takes_the_path_of_least_peak() -> None:
    # source 0; goal 3. Through 1: peak 5 (edges 5, 1); through 2: peak 4 (edges 2, 4); the
    # direct edge costs 6. Least peak: 0 → 2 → 3 at 4, though 0 → 1 → 3 has the smaller sum.
    edges = {(0, 1): 5.0, (1, 3): 1.0, (0, 2): 2.0, (2, 3): 4.0, (0, 3): 6.0}
    neighbours: list[list[tuple[int, float]]] = [[] for _ in range(4)]
    for (a, b), cost in edges.items():
        neighbours[a].append((b, cost))
        neighbours[b].append((a, cost))
    found, parent, peak = _bottleneck(neighbours, 0, {3})
    assert (found, parent[3], parent[2], peak) == (3, 2, 0, 4.0)


def test_an_unreachable_goal_has_no_bottleneck_path() -> None:
    neighbours: list[list[tuple[int, float]]] = [[(1, 1.0)], [(0, 1.0)], []]
    found, _, peak = _bottleneck(neighbours, 0, {2})
    assert found is None and peak == math.inf


def test_the_comparison_planners_run_only_when_named() -> None:
    assert tuple(REGISTRY) == PLANNER_NAMES
    assert set(OMPL_PLANNERS) <= set(PLANNER_NAMES)
    assert COMPARED == ("bitstar", "incremental") == planner_names("all")
    assert DEFAULT == ("bitstar",)
    for name in OMPL_PLANNERS:
        info = REGISTRY[name]
        assert not info.compared and planner_names(name) == (name,)
        assert 0 < info.validation_target < 1
        assert hasattr(make_planner(name), "solve")
    colours = [info.colour for info in REGISTRY.values()]
    assert len(set(colours)) == len(colours)
