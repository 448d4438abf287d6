"""softfix's BIT* on closed-form scenes, bounded by samples (not by time) and seeded; and its parts:
the informed sampler, the SE(3) embedding, OMPL's segment counts and the edge check order."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ompl import util as ou

from softfix_cli.physics.configuration import (
    interpolate_path,
    make_configuration,
    quat_multiply,
    rotation_angle,
    segment_count,
    segment_counts,
)
from softfix_cli.physics.kinematics import link_com_positions
from softfix_cli.physics.world import World
from softfix_cli.planning.bitstar import MaxEnergyBITstar, _Graph, _Search, check_order
from softfix_cli.planning.clock import Budget
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.neighbours import embed
from softfix_cli.planning.planner import Incumbent
from softfix_cli.planning.probe import trivial_escape
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import CERTIFICATE_REFINE
from softfix_cli.planning.result import RunResult
from softfix_cli.planning.run import PathFound
from softfix_cli.planning.sampler import drape, random_quaternions
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.validation import CASES
from tests.conftest import ROOT, make_scene, sphere_cup_sampler

G = 9.81


def solve(scene_name: str, samples: int, seed: int, probe: bool) -> tuple[float, list, PlanningContext]:
    """BIT* alone on a validation scene for `samples` samples; (best bound, proposed paths, ctx)."""
    case = next(c for c in CASES if c.name == scene_name)
    scene = load_scene(case.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    problem = build_problem(world, world.start_configuration())
    ou.RNG.setSeed(seed)
    ctx = PlanningContext.build(problem)
    kept = Incumbent(math.inf, None)
    if probe:
        bound, path = trivial_escape(ctx)
        kept = Incumbent(bound, path)
    proposed = []

    def propose(path: np.ndarray) -> Incumbent:
        nonlocal kept
        bound, _ = ctx.evaluate(path)
        proposed.append((bound, path))
        if bound < kept.bound:
            kept = Incumbent(bound, path)
        return kept

    MaxEnergyBITstar(max_samples=samples).solve(ctx, Budget(600.0), propose, kept)
    return kept.bound, proposed, ctx


def test_sphere_in_a_cup_without_probe_reaches_m_g_h() -> None:
    bound, proposed, ctx = solve("sphere_cup", samples=6000, seed=3, probe=False)
    truth = 0.2 * G * 0.15
    assert truth - 0.2 * G * 0.001 - 1e-9 <= bound <= 1.02 * truth
    # Every proposal is an escape: it starts at the start, ends out of the obstacles' reach,
    # and each is better than the one before.
    bounds = [b for b, _ in proposed]
    assert bounds == sorted(bounds, reverse=True) and len(set(bounds)) == len(bounds)
    for _, path in proposed:
        assert (path[0] == ctx.problem.start).all()
        assert np.any(np.abs(path[-1][:3] - 0.5 * (ctx.problem.reach_lower + ctx.problem.reach_upper))
                      > 0.5 * (ctx.problem.reach_upper - ctx.problem.reach_lower))  # fmt: skip
        for a, b in zip(path, path[1:]):
            assert ctx.space.si.checkMotion(ctx.space.state(a), ctx.space.state(b))


def test_ring_on_a_peg_within_two_percent_and_reproducible() -> None:
    # The ring must slide along the peg with its plane upright and be lifted over the knob.
    case = next(c for c in CASES if c.name == "ring_peg")
    scene = load_scene(case.config)
    truth = case.truth(scene)
    tolerance = World(scene, tolerance=scene.analyze.collision_tolerance).tolerance  # (automatic: 1 mm)
    floor = truth - scene.object.params["mass"] * G * tolerance * case.sink(scene)
    first, _, _ = solve("ring_peg", samples=8000, seed=5, probe=True)
    again, _, _ = solve("ring_peg", samples=8000, seed=5, probe=True)
    assert first == again  # seeded, and bounded by samples: the same search
    assert floor - 1e-6 <= first <= 1.02 * truth


def test_caged_sphere_finds_nothing() -> None:
    bound, proposed, _ = solve("sphere_box", samples=3000, seed=1, probe=True)
    assert bound == math.inf and proposed == []


def test_informed_samples_stay_below_the_bound_and_the_height_cap() -> None:
    # Rigid: E = m g z, so the cap is exactly (E(ξ_s) + u) / (m g).
    world, problem, sampler = sphere_cup_sampler(0)
    u = 0.05
    assert sampler.height_cap(u) == pytest.approx((problem.start_energy + u) / (0.2 * G))
    samples = sampler.sample(2000, u)
    rise = world.energy.total(samples) - problem.start_energy
    assert len(samples) == 2000 and np.all(rise < u)
    assert np.all(samples[:, 2] <= sampler.height_cap(u)) and np.all(samples[:, :3] >= problem.lower)
    # (Articulated objects' caps: tests/test_informed.py.)
    world.close()


@pytest.mark.parametrize("held", [0, 3])
def test_draping_a_level_chain_bends_it_down_about_the_held_link(held: int) -> None:
    # Four 0.1 m links of 0.05 kg lying level along x, joints about +y (bending by α tilts the
    # links beyond a joint down by α, with the base held). At α = 0 the springs pull nothing.
    # Base held: ∂E/∂α_j = −m g Σ (distance of each link beyond joint j from it) = −m g (0.05 +
    # 0.15 + 0.25), −m g (0.05 + 0.15), −m g 0.05, so draping by s moves α by s along
    # (0.45, 0.2, 0.05) / |…|. Last link held: a bend is the same Λ, so the links before joint j
    # tilt down by α: ∂E/∂α_j = −m g (0.05), −m g (0.05 + 0.15), −m g (0.05 + 0.15 + 0.25) and α
    # moves by s along (0.05, 0.2, 0.45) / |…|. Either way the held link's centre of mass stays.
    world = World(make_scene({"asset": "chain", "params": {"links": 4, "link_length": 0.1, "mass": 0.2},
                              "stiffness": 0.3}, []))  # fmt: skip
    level = make_configuration([0.0, 0.0, 0.5], [0, 0, 0, 1], [0.0, 0.0, 0.0])
    s = np.array([0.01, 0.3])
    draped = drape(world.energy, np.array([level, level]), s, world.chain.lower, world.chain.upper,
                   np.array([held, held]))  # fmt: skip
    direction = np.array([0.45, 0.2, 0.05]) if held == 0 else np.array([0.05, 0.2, 0.45])
    assert np.allclose(draped[:, 7:], s[:, None] * direction / np.linalg.norm(direction), atol=1e-6)
    if held == 0:
        assert np.allclose(draped[:, :7], level[:7], atol=1e-12)
    before = link_com_positions(world.chain, level[None])[0, held]
    assert np.allclose(link_com_positions(world.chain, draped)[:, held], before, atol=1e-9)
    assert np.all(world.energy.total(draped) < world.energy.total(level[None])[0])
    world.close()


def test_embedding_is_near_ompls_rotation_distance_and_has_no_double_cover() -> None:
    rng = np.random.default_rng(4)
    q = random_quaternions(rng, 500)
    base = np.concatenate([np.zeros((500, 3)), q], axis=1)
    assert np.allclose(embed(base), embed(np.concatenate([np.zeros((500, 3)), -q], axis=1)))
    axes = rng.normal(size=(500, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angle = 0.01  # rad of rotation: OMPL's SO(3) distance is half of it
    turn = np.concatenate([axes * math.sin(angle / 2), np.full((500, 1), math.cos(angle / 2))], axis=1)
    turned = base.copy()
    turned[:, 3:7] = quat_multiply(turn, q)
    embedded = np.linalg.norm(embed(turned) - embed(base), axis=1)
    ompl = rotation_angle(base[:, 3:7], turned[:, 3:7])
    assert ompl == pytest.approx(np.full(500, angle / 2), abs=1e-9)
    assert np.all((embedded > 0.8 * ompl) & (embedded < 1.2 * ompl))


def test_segment_counts_are_ompls(sphere_in_cup) -> None:
    world = World(load_scene(ROOT / "configs" / "fish_bowl.yaml"))
    problem = build_problem(world, world.start_configuration())
    ctx = PlanningContext.build(problem)
    rng = np.random.default_rng(5)
    for _ in range(300):
        a, b = (make_configuration(rng.uniform(problem.lower, problem.upper), rng.normal(size=4),
                                   rng.uniform(-0.5, 0.5, 11)) for _ in range(2))  # fmt: skip
        ompl = ctx.space.ompl_segment_count(a, b)
        assert segment_count(a, b, *ctx.space.steps) == ompl == int(segment_counts(a, b, *ctx.space.steps))
    world.close()


@pytest.mark.parametrize("n", [2, 3, 7, 16, 33])
def test_check_order_visits_every_interior_state_once(n) -> None:
    order = check_order(n)
    assert sorted(order.tolist()) == list(range(1, n))
    if n > 2:
        assert order[0] == n // 2  # the middle first


def test_the_lifted_probe_skips_lifts_no_better_than_a_known_bound() -> None:
    """Sphere (0.2 kg) in the cup: the lowest lifted probe clears the 0.15 m wall, so its bound is
    m g h for the first listed lift h above 0.15 m (+ tolerance); told of a bound at or below that,
    the probe tries no lift that high and finds nothing."""
    from softfix_cli.planning.probe import lift_heights

    case = next(c for c in CASES if c.name == "sphere_cup")
    scene = load_scene(case.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    ctx = PlanningContext.build(build_problem(world, world.start_configuration()))
    heights = lift_heights(ctx)
    bound, path = trivial_escape(ctx)
    assert path is not None
    lift = heights[np.searchsorted(heights, 0.15 - 0.001)]  # the first lift that clears the wall
    assert math.isclose(bound, 0.2 * G * lift, rel_tol=1e-6)
    assert trivial_escape(ctx, below=0.2 * G * lift) == (math.inf, None)
    assert trivial_escape(ctx, below=0.2 * G * lift * 1.001)[0] == bound


def _lift_out_of_the_cup(ctx: PlanningContext, lift: float, drop: float) -> np.ndarray:
    """An escape of the cup's sphere: straight up by `lift` (m), sideways out of the obstacles'
    reach, then down by `drop` (m); densified as the planners check it."""
    problem = ctx.problem
    start = problem.start
    up, out, down = start.copy(), start.copy(), start.copy()
    up[2] += lift
    out[2] = up[2]
    out[0] = problem.reach_upper[0] + 0.05
    down[:] = out
    down[2] -= drop
    path = np.array([start, up, out, down])
    return interpolate_path(path, segment_counts(path[:-1], path[1:], *ctx.space.steps))


def _cup() -> PlanningContext:
    case = next(c for c in CASES if c.name == "sphere_cup")
    scene = load_scene(case.config)
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    ou.RNG.setSeed(2)
    return PlanningContext.build(build_problem(world, world.start_configuration()))


def test_a_kept_path_enters_the_graph_reached_at_its_rise_so_far() -> None:
    """A kept escape found outside the graph (a probe's lift, a warm start, a descended path) is
    added as vertices reached at the path's rise so far — m g Δz, the running maximum, computed
    here by hand — each the parent of the next, its edges known, and none of it checked again."""
    ctx = _cup()
    dense = _lift_out_of_the_cup(ctx, lift=0.4, drop=0.2)
    graph = _Graph(ctx)
    search = _Search(graph)
    checks = ctx.checks.count
    chain = graph.add_path(dense)
    search.seed(chain)
    assert ctx.checks.count == checks
    rise = 0.2 * G * (dense[:, 2] - dense[0, 2])
    np.testing.assert_allclose(graph.rise[chain], rise[1:], atol=1e-9)
    np.testing.assert_allclose([search.g[v] for v in chain], np.maximum.accumulate(rise)[1:], atol=1e-9)
    vertices = [0, *chain.tolist()]  # the start, then the path's states in order
    assert [search.parent[v] for v in vertices[1:]] == vertices[:-1]
    for i in range(1, len(vertices)):
        edge = graph.edges[(vertices[i - 1], vertices[i])]
        assert edge == pytest.approx(max(rise[i - 1], rise[i]), abs=1e-9)
    assert search.g[int(chain[-1])] == pytest.approx(0.2 * G * 0.4)  # the peak, not the end
    # Only vertices reached below a bound can lead to a better escape: the start and the states
    # of the path's rise below 0.1234 m.
    u = 0.2 * G * 0.1234
    assert sorted(search.below(u).tolist()) == [0, *chain[np.maximum.accumulate(rise)[1:] < u].tolist()]


@pytest.mark.parametrize("carried", [False, True])
def test_bitstar_leaves_a_high_kept_path_for_the_cups_rim(carried: bool, monkeypatch) -> None:
    """Told of an escape 0.4 m up (0.78 J, 2.7 × the truth m g h = 0.294 J), BIT* searches from
    it and from the start and ends within 2 % of m g h in 3,000 samples. The path joins BIT*'s
    graph, as its states, unless it is a warm start carried from another frame."""
    ctx = _cup()
    dense = _lift_out_of_the_cup(ctx, lift=0.4, drop=0.0)
    high = ctx.evaluate(dense)[0]
    assert high == pytest.approx(0.2 * G * 0.4, rel=1e-3)
    kept = Incumbent(high, dense, carried=carried)
    taken: list[int] = []
    add_path = _Graph.add_path

    def spy(self: _Graph, states: np.ndarray) -> np.ndarray:
        taken.append(len(states))
        return add_path(self, states)

    monkeypatch.setattr(_Graph, "add_path", spy)

    def propose(path: np.ndarray) -> Incumbent:
        nonlocal kept
        bound, _ = ctx.evaluate(path)
        if bound < kept.bound:
            kept = Incumbent(bound, path)
        return kept

    MaxEnergyBITstar(max_samples=3000).solve(ctx, Budget(600.0), propose, kept)
    truth = 0.2 * G * 0.15
    assert truth - 0.2 * G * 0.001 - 1e-9 <= kept.bound <= 1.02 * truth
    if carried:
        assert taken == []
    else:
        assert taken[:1] == [len(dense)]


def _thin_cup() -> tuple[PlanningContext, float]:
    """A 5 mm sphere (0.2 kg) on the floor of a cup 0.1 m wide whose walls are 1 mm thin and
    0.04 m high, planned at a coarse resolution (edges checked every 11 mm of travel or 0.08 rad
    of turn): the sphere's centre is in collision with a wall only within about 10 mm of it, so
    an edge through a wall can pass its checks — a tunnel below the rim, which certification (ten
    times finer) refuses. Truth: m g H."""
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.005, "mass": 0.2}, "position": [0.0, 0.0, 0.005]},
        [{"asset": "cup", "params": {"inner_width": 0.1, "wall_height": 0.04, "wall_thickness": 0.001,
                                     "floor_thickness": 0.01}}],
    )  # fmt: skip
    world = World(scene, tolerance=0.0005)
    return PlanningContext.build(build_problem(world, world.start_configuration(), resolution=0.05)), 0.04


@pytest.mark.parametrize("seed", [1, 3])
def test_an_escape_refused_by_its_certificate_neither_prunes_nor_stays_in_the_graph(seed: int) -> None:
    """BIT* alone in the thin-walled cup, its proposals certified as a run certifies them. Its
    first escapes tunnel through a wall (their own bound is below m g H, which no escape can
    beat); certification refuses them. The run must still reach m g H: the bound it keeps
    pruning with is only ever a certified one, the refused edges leave the graph, and edges are
    checked finer.
    (softfix ≤ 0.3.12 kept pruning with the tunnel's cost: both seeds ended with no escape.)"""
    ou.RNG.setSeed(seed)
    ctx, wall = _thin_cup()
    result = RunResult(planner="bitstar", seed=seed, start_energy=ctx.problem.start_energy)
    budget = Budget(600.0)
    found = PathFound(ctx, result, budget, descent=None)
    MaxEnergyBITstar(max_samples=3000).solve(ctx, budget, found, found.incumbent())
    truth = 0.2 * G * wall
    floor = truth - 0.2 * G * ctx.problem.world.tolerance
    assert result.uncertified >= 1 and result.planner_energy < floor  # a tunnel was proposed, refused
    assert result.certified and floor - 1e-9 <= result.escape_energy <= 1.02 * truth
    ctx.problem.world.close()


def test_a_refused_edge_is_invalid_and_the_graph_then_checks_edges_finer() -> None:
    """After a refusal every edge is checked at twice the resolution, up to certification's:
    an edge of n segments met again checks only its states not checked before — n new ones at
    2n segments, then 2n at 4n, 4n at 8n, and at 10n the 10n − 1 states but those also at 8n
    (k / 10n = j / 8n for k = 5, 10, …, 35: 7 of them for n = 4)."""
    ctx = _cup()
    graph = _Graph(ctx)
    top = ctx.problem.start.copy()
    top[2] = 0.5  # above the cup: every state of these edges is free
    a, b, c = top.copy(), top.copy(), top.copy()
    b[0] += 3.5 * ctx.space.steps[0]  # 4 segments of position
    c[1] -= 0.05
    graph.add_unchecked(np.array([a, b, c]))
    n = ctx.space.segment_count(a, b)
    calls = [0]
    valid = ctx.checker.valid

    def counted(config: np.ndarray) -> bool:
        calls[0] += 1
        return valid(config)

    ctx.checker.valid = counted  # type: ignore[method-assign]
    assert graph.edge(1, 2, math.inf) < math.inf and calls[0] == n - 1
    assert graph.edge(1, 2, math.inf) < math.inf and calls[0] == n - 1  # (cached)
    news = []
    for fine in (2, 4, 8, 10):
        graph.refuse(1, 3)
        assert graph.fine == fine and graph.edge(1, 3, math.inf) == math.inf
        before = calls[0]
        assert graph.edge(2, 1, math.inf) < math.inf
        news.append(calls[0] - before)
    assert n == 4 and news == [4, 8, 16, 40 - 1 - 7]
    graph.refuse(1, 3)
    assert graph.fine == CERTIFICATE_REFINE  # (no finer than certification)
    ctx.problem.world.close()
