"""Planning for bands (`planning.band_problem`, `band_space`, `band_sampler`) and the analysis
of a band scene, against answers derived by hand.

The closed form: a closed band of N points, zero mass, stiffness k and rest length ℓ₀ around a
thin post under a cylindrical cap of radius R (band radius r, ρ = R + r, cap height h) must, to
get off, at some moment either lie wholly within the cap's height — and then its horizontal
projection is a closed N-gon enclosing the disc of radius ρ, at least as long as the regular one
circumscribing it, 2Nρ tan(π/N) — or span the cap's whole height twice (length ≥ 2h). With
h ≥ Nρ tan(π/N) the first is the cheaper, and by convexity of ½k max(0, L − ℓ₀)² its energy is at
least E* = N ½ k max(0, 2ρ tan(π/N) − ℓ₀)², which the horizontal passage over the cap attains
(the base is wide and tall enough that going round it costs more; see `capped_post`). PyBullet
makes the cap a 32-gon prism: the least cap a bound may pass is R cos(π/32) (`lowest`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.errors import SoftfixError, StartInCollisionError
from softfix_cli.physics.band_world import BandWorld
from softfix_cli.planning.band_problem import BandProblem, build_band_problem
from softfix_cli.planning.band_sampler import BandSampler
from softfix_cli.planning.band_space import BandSpace
from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.refine import certify
from softfix_cli.planning.run import run_planner
from softfix_cli.planning.warm_start import Hint, carried_path
from softfix_cli.runs.rundir import RunDir, read_table, write_frames
from softfix_cli.scene.frames import band_columns, frames_table
from softfix_cli.stages.analyze import analyze_run, check_stored_results
from softfix_cli.stages.bound import BAND_NOTE
from softfix_cli.stages.verify import path_certificate, verify_run
from tests.conftest import make_scene

R_BAND = 0.002
CAP_R, CAP_H, CAP_BOTTOM = 0.01, 0.05, 0.08  # the cap: radius, height, bottom (m)
POST_R = 0.003
STIFFNESS, REST = 100.0, 0.008  # N/m, m
POST_URDF = f"""<?xml version="1.0"?>
<robot name="capped_post"><link name="base">
 <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
 <collision><origin xyz="0 0 0.025"/><geometry><box size="0.1 0.1 0.05"/></geometry></collision>
 <collision><origin xyz="0 0 {(0.05 + CAP_BOTTOM) / 2}"/>
  <geometry><cylinder radius="{POST_R}" length="{CAP_BOTTOM - 0.05}"/></geometry></collision>
 <collision><origin xyz="0 0 {CAP_BOTTOM + CAP_H / 2}"/>
  <geometry><cylinder radius="{CAP_R}" length="{CAP_H}"/></geometry></collision>
</link></robot>
"""


def hexagon(circumradius: float, z: float, n: int = 6, centre=(0.0, 0.0)) -> list[list[float]]:
    """A regular n-gon's vertices (m) about the vertical through `centre` at height z."""
    return [[centre[0] + circumradius * math.cos(2 * math.pi * i / n),
             centre[1] + circumradius * math.sin(2 * math.pi * i / n), z] for i in range(n)]  # fmt: skip


def closed_form(n: int, rho: float) -> float:
    """E* = N ½ k max(0, 2ρ tan(π/N) − ℓ₀)² (J)."""
    return n * 0.5 * STIFFNESS * max(0.0, 2 * rho * math.tan(math.pi / n) - REST) ** 2


def lowest(problem: BandProblem) -> float:
    """The closed form for the least cap a reported bound can have passed (J): PyBullet makes a
    URDF cylinder a 32-gon prism (its faces R cos(π/32) from the axis), and ρ loses the collision
    tolerance and the motion between two of certification's states (10 a checking segment), which
    a path may sink between them."""
    step = BandSpace(problem).step
    return closed_form(6, CAP_R * math.cos(math.pi / 32) + R_BAND - problem.world.tolerance - step / 10)


@pytest.fixture(scope="module")
def capped_post(tmp_path_factory):
    """A massless closed hexagonal band (unstretched: side 7.5 mm < ℓ₀ = 8 mm) round a 3 mm post
    under a cap of radius 1 cm and height 5 cm (≥ 6 ρ tan 30° = 4.2 cm), on a 10 × 10 × 5 cm
    base (round it: ≥ 40 cm of band; under it: ≥ 2 × 5 cm > 2Nρ tan(π/N) = 8.3 cm)."""
    urdf = tmp_path_factory.mktemp("post") / "capped_post.urdf"
    urdf.write_text(POST_URDF)
    band = {"points": hexagon(0.0075, 0.065), "radius": R_BAND, "mass": 0.0, "stiffness": STIFFNESS,
            "rest_length": REST}  # fmt: skip
    scene = make_scene({"band": band}, [{"urdf": str(urdf), "name": "post"}])
    world = BandWorld(scene)
    yield scene, world
    world.close()


def test_a_free_band_escapes_at_exactly_zero() -> None:
    # No obstacles: every state is clear of them, the start too.
    scene = make_scene({"band": {"points": hexagon(0.02, 0.1), "radius": R_BAND, "mass": 0.01}}, [])
    world = BandWorld(scene)
    problem = build_band_problem(world, world.start_configuration())
    assert problem.in_goal(problem.start) and problem.start_shift == 0.0
    for planner in ("bitstar", "incremental"):
        result = run_planner(problem, planner, seed=1, time_limit=60.0, budget_states=1000)
        assert result.escape_energy == 0.0 and result.path is not None
        np.testing.assert_array_equal(result.path[0], problem.start)
    world.close()


def test_the_band_over_the_cap_costs_at_least_the_closed_form(capped_post) -> None:
    scene, world = capped_post
    problem = build_band_problem(world, world.start_configuration())
    assert problem.start_energy == 0.0 and not problem.in_goal(problem.start)
    truth = closed_form(6, CAP_R + R_BAND)
    assert truth == pytest.approx(0.010289, rel=1e-4)
    result = run_planner(problem, "bitstar", seed=1, time_limit=600.0, budget_states=15_000)
    assert result.certified and result.states_used <= 15_000 * 1.05
    assert lowest(problem) <= result.escape_energy <= 1.5 * truth, (result.escape_energy, truth)
    # The path is an escape path `softfix verify` accepts (swept as a continuum), at its bound.
    reason, _, rise = path_certificate(problem, result.path)
    assert reason == "" and rise == pytest.approx(result.escape_energy, rel=1e-3, abs=1e-6)
    # The paper's baseline runs on bands too (OMPL's RRT, uniform samples: a bound or none).
    baseline = run_planner(problem, "incremental", seed=1, time_limit=600.0, budget_states=3000)
    assert baseline.escape_energy >= lowest(problem)


def test_the_goal_region_is_beyond_one_face(capped_post) -> None:
    scene, world = capped_post
    problem = build_band_problem(world, world.start_configuration())
    lo, hi = problem.goal_lower, problem.goal_upper  # the post's box (PyBullet's) grown by r + τ
    box_lo, box_hi = world.obstacle_aabb()
    grow = R_BAND + world.tolerance
    np.testing.assert_allclose([lo, hi], [box_lo - grow, box_hi + grow])
    assert np.all(box_lo <= [-0.05, -0.05, 0.0]) and np.all(box_hi >= [0.05, 0.05, CAP_BOTTOM + CAP_H])
    beyond = np.array(hexagon(0.0075, 0.065, centre=(hi[0] + 0.0076, 0.0))).reshape(-1)
    assert problem.in_goal(beyond) and not world.in_collision(beyond)
    above = np.array(hexagon(0.0075, hi[2] + 0.001)).reshape(-1)
    assert problem.in_goal(above)  # (a closed band above the box moves away level)
    # Straddling the +x face by 5 mm: 5 mm short of it, and farther from every other face.
    straddling = np.array(hexagon(0.0075, 0.065, centre=(hi[0] + 0.0025, 0.0))).reshape(-1)
    assert problem.goal_distance(straddling) == pytest.approx(0.005, abs=1e-9)
    # An open band whose ends lie beyond +x and above the box: the top is no goal for it.
    ends = [[hi[0] + 0.01, -0.02, hi[2] + 0.01], [hi[0] + 0.01, 0.02, hi[2] + 0.01]]
    band = {"points": [[0.0, 0.0, hi[2] + 0.01]], "ends": ends, "closed": False, "radius": R_BAND,
            "rest_length": 0.05}  # fmt: skip
    open_world = BandWorld(make_scene({"band": band}, list(scene.to_dict()["obstacles"])))
    open_problem = build_band_problem(open_world, open_world.start_configuration())
    assert open_problem.faces == (1,)  # +x only
    assert not open_problem.in_goal(open_problem.start)  # above the box, but not beyond +x
    assert open_problem.goal_distance(open_problem.start) == pytest.approx(hi[0], abs=1e-9)
    assert open_problem.in_goal(np.array([hi[0] + 0.001, 0.0, 0.0]))
    # Its trivial escape (projection beyond +x) does not raise its energy; lifting it is no escape.
    paths = open_problem.probe_paths()
    assert len(paths) == 1 and open_problem.probe_paths(lift=0.01) == []
    e = open_world.model.total(paths[0])
    assert e[1] <= e[0] and open_problem.in_goal(paths[0][-1])
    open_world.close()
    # Ends beyond no side and not under the box: no goal region, said.
    inside = [[0.0, -0.02, hi[2] + 0.01], [0.0, 0.02, hi[2] + 0.01]]
    stuck = BandWorld(make_scene({"band": {**band, "ends": inside}}, list(scene.to_dict()["obstacles"])))
    with pytest.raises(SoftfixError, match="fixed ends .* do not both lie beyond one side"):
        build_band_problem(stuck, stuck.start_configuration())
    stuck.close()


def test_a_start_in_collision_is_pushed_out_or_refused(capped_post) -> None:
    scene, world = capped_post
    start = world.start_configuration()
    # One point 0.5 mm into the post (closer to its axis than r + R_post by that much).
    sunk = start.copy()
    sunk[0] = POST_R + R_BAND - 0.0005
    problem = build_band_problem(world, sunk, max_correction=0.002)
    assert 0.0 < problem.start_shift <= 0.002 and not world.in_collision(problem.start)
    with pytest.raises(StartInCollisionError, match="penetrates obstacle 'post'"):
        build_band_problem(world, sunk, max_correction=1e-5)


def test_the_informed_sampler_stays_below_the_ceiling_and_reaches_the_set(capped_post) -> None:
    scene, world = capped_post
    problem = build_band_problem(world, world.start_configuration())
    sampler = BandSampler(problem, np.random.default_rng(3))
    bound = 0.02  # J
    samples = np.concatenate([sampler.sample(500, bound) for _ in range(40)])
    energies = world.model.total(samples) - problem.start_energy
    assert len(samples) == 40 * 500 and np.all(energies < bound) and problem.inside(samples).all()
    # A low state away from the start, free of the post: the start's shape 1.5 times as large
    # (stretched 3.25 mm a segment: 3.2 mJ), 1 cm higher. Samples reach a 1.5 cm ball about it.
    shape = world.model.points(problem.start)
    low = (shape.mean(axis=0) + 1.5 * (shape - shape.mean(axis=0)) + [0.0, 0.0, 0.01]).reshape(-1)
    assert world.model.total_one(low) == pytest.approx(6 * 0.5 * STIFFNESS * (0.01125 - REST) ** 2)
    assert not world.in_collision(low)
    near = np.linalg.norm(samples - low, axis=1) < 0.015
    assert near.sum() > 0


def test_the_uniform_part_is_uniform_on_the_sublevel_set(capped_post) -> None:
    # A heavy band without springs: its sublevel set is the half-space of mean heights below the
    # ceiling's, and of draws uniform in the bounds the share kept is the probability that the
    # mean of N uniform heights lies below it (the Irwin–Hall distribution).
    scene, _ = capped_post
    band = {"points": hexagon(0.02, 0.06), "radius": R_BAND, "mass": 0.1, "stiffness": 0.0}
    world = BandWorld(make_scene({"band": band}, list(scene.to_dict()["obstacles"])))
    problem = build_band_problem(world, world.start_configuration())
    bound, n, draws = 0.01, 6, 20_000  # J, points, draws
    drawn = BandSampler(problem, np.random.default_rng(4)).uniform(draws, bound)
    cap = (problem.start_energy + bound) / (world.model.weight / n)  # Σ z below this (m)
    lo, hi = problem.lower[2], problem.upper[2]
    x = (cap - n * lo) / (hi - lo)  # the cap on a sum of n uniforms on [0, 1]
    share = sum((-1) ** k * math.comb(n, k) * (x - k) ** n for k in range(int(x) + 1)) / math.factorial(n)
    assert 0.05 < share < 0.95
    assert len(drawn) / draws == pytest.approx(share, abs=4 * math.sqrt(share * (1 - share) / draws))
    assert np.all(world.model.total(drawn) < problem.start_energy + bound)
    world.close()


def test_certification_and_warm_start_go_through_the_band_space(capped_post) -> None:
    scene, world = capped_post
    problem = build_band_problem(world, world.start_configuration())
    ctx = PlanningContext.build(problem)
    # Straight up into the cap: refused; sideways out below the cap, the band widened first: fine.
    up = problem.start + np.tile([0.0, 0.0, 0.03], 6)
    assert certify(ctx, np.array([problem.start, up])) is None
    wide = (world.model.points(problem.start) * [8.0, 8.0, 1.0]).reshape(-1)
    assert certify(ctx, np.array([problem.start, wide])) is not None
    # A warm start: that band widened and lifted above the cap, carried to a start 0.5 mm over.
    above = wide + np.tile([0.0, 0.0, problem.goal_upper[2] + 0.001 - 0.065], 6)
    path = np.array([problem.start, wide, above])
    assert problem.in_goal(above) and certify(ctx, path) is not None
    moved = build_band_problem(world, problem.start + np.tile([0.0005, 0.0, 0.0], 6))
    carried = carried_path(PlanningContext.build(moved), Hint(path))
    assert carried is not None and moved.in_goal(carried[-1])
    np.testing.assert_array_equal(carried[0], moved.start)


def test_analyze_and_verify_a_band_run(capped_post, tmp_path) -> None:
    scene, world = capped_post
    # Frame 0: the band held 5 cm above the cap (in the goal: 0 J); frame 1: round the post.
    start = world.start_configuration()
    raised = start + np.tile([0.0, 0.0, 0.12], 6)
    configs = np.array([raised, start])
    frames = frames_table(np.array([0.0, 0.1]), configs, world.model.parts(configs), band=True)
    run = RunDir(tmp_path / "band")
    run.path.mkdir()
    write_frames(run, frames, scene, {}, {})
    escape = analyze_run(run, jobs=1, planners=("bitstar", "incremental"), runs=1, time_limit=600.0,
                         budget_states=3000)  # fmt: skip
    assert len(escape) == 4
    assert (escape.loc[escape["frame"] == 0, "escape_energy"] == 0.0).all()
    caught = escape[escape["frame"] == 1]
    floor = lowest(build_band_problem(world, start))
    assert (caught["escape_energy"] >= floor).all() and caught["found"].any()
    # Lower bounds: not made for bands, and said so.
    assert escape["lower_bound"].isna().all() and (escape["bound_note"] == BAND_NOTE).all()
    paths, _ = read_table(run.paths, "paths")
    assert set(band_columns(6)) <= set(paths.columns) and "qw" not in paths.columns
    check_stored_results(run, escape, world.model)
    verdicts = verify_run(run)
    assert len(verdicts) == int(escape["found"].sum()) and verdicts["ok"].all(), verdicts["reason"].tolist()


def test_an_inextensible_band_is_invalid_where_a_segment_is_too_long(capped_post) -> None:
    scene, _ = capped_post
    band = {"points": hexagon(0.0075, 0.065), "radius": R_BAND, "mass": 0.01, "rest_length": 0.0076,
            "inextensible": True}  # fmt: skip
    world = BandWorld(make_scene({"band": band}, list(scene.to_dict()["obstacles"])))
    problem = build_band_problem(world, world.start_configuration())
    start = problem.start
    assert not problem.collides(start)  # sides of 7.5 mm ≤ 7.6 mm
    wider = (world.model.points(start) * [1.02, 1.02, 1.0]).reshape(-1)  # sides of 7.65 mm
    assert problem.collides(wider) and not world.in_collision(wider)
    reason, _, _ = path_certificate(problem, np.array([start, wider]))
    assert "stretches segment" in reason
    # Its informed samples are never overstretched.
    samples = BandSampler(problem, np.random.default_rng(5)).sample(300, 0.05)
    assert len(samples) and not world.model.overstretched(samples).any()
    world.close()
