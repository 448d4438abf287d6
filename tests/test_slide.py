"""Contact slides (`planning.slide`): the cone projection against its optimality conditions, the
contact Jacobians against the analytic energy gradient, and a slide of a two-link chain pressed on
a thin wall (the trap: the plain steepest descent goes into the wall)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.energy import EnergyModel
from softfix_cli.physics.kinematics import link_com_positions
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.saddle import configuration_move, descent_steps
from softfix_cli.planning.slide import (
    ContactSlide,
    cone_projection,
    point_jacobians,
    slide_direction,
    tangent_between,
)
from tests.test_energy import G, _tilted_tree
from tests.wall_scene import ALPHA, TOLERANCE, H, R, W, straddle, straddle_saddle


def test_cone_projection_by_hand() -> None:
    # A half-plane y ≥ 0 and the quadrant x, y ≥ 0: the projections of (−1, −1) are (−1, 0) and 0;
    # a point inside the cone stays.
    x = np.array([-1.0, -1.0])
    assert np.allclose(cone_projection(x, np.array([[0.0, 1.0]])), [-1.0, 0.0])
    assert np.allclose(cone_projection(x, np.eye(2)), [0.0, 0.0])
    assert np.allclose(cone_projection(np.array([2.0, 3.0]), np.eye(2)), [2.0, 3.0])
    # A wedge of half-angle 30° about +y: (1, 0) projects onto its edge (cos 60°, sin 60°) by
    # |(1, 0)| cos 60° = 1/2.
    edge = np.array([math.cos(math.pi / 3), math.sin(math.pi / 3)])
    rows = np.array([[-edge[1], edge[0]], [edge[1], edge[0]]])  # (normals pointing inside)
    assert np.allclose(cone_projection(np.array([1.0, 0.0]), rows), 0.5 * edge)


def test_cone_projection_meets_the_optimality_conditions() -> None:
    # Projection onto C = {u : A u ≥ 0} is characterised by: u ∈ C, x − u in the polar cone
    # (−Aᵀλ, λ ≥ 0, i.e. (x − u)·v ≤ 0 for every v ∈ C) and (x − u) ⊥ u. Checked on random cones
    # with random members of C.
    rng = np.random.default_rng(2)
    for _ in range(50):
        a = rng.normal(size=(rng.integers(1, 6), 7))
        x = rng.normal(size=7)
        u = cone_projection(x, a)
        assert np.all(a @ u >= -1e-9)
        assert abs((x - u) @ u) < 1e-9
        members = [v for v in rng.normal(size=(400, 7)) if np.all(a @ v >= 0)]
        assert all((x - u) @ v <= 1e-9 for v in members)


def test_slide_direction_is_orthogonal_to_the_path_and_descends() -> None:
    rng = np.random.default_rng(4)
    weights = rng.uniform(0.5, 2.0, 6)
    gradient, along = rng.normal(size=6), rng.normal(size=6)
    rows = rng.normal(size=(2, 6))
    d = slide_direction(gradient, weights, rows, along)
    assert abs(np.sum(weights**2 * along * d)) < 1e-9
    assert np.all(rows @ d >= -1e-9)
    assert gradient @ d <= 0


def test_tangent_between_is_undone_by_the_move() -> None:
    rng = np.random.default_rng(6)
    move = configuration_move(np.full(3, -5.0), np.full(3, 5.0), np.full(2, -2.0), np.full(2, 2.0))
    for _ in range(20):
        a = make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(-1, 1, 2))
        b = make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(-1, 1, 2))
        moved = move(a[None], tangent_between(a, b)[None])[0]
        assert np.allclose(moved[:3], b[:3]) and np.allclose(moved[7:], b[7:])
        assert abs(abs(moved[3:7] @ b[3:7]) - 1.0) < 1e-9  # (q and −q are one rotation)


def test_point_jacobians_give_the_gravity_gradient() -> None:
    # The Jacobians of the links' centres of mass, weighted by m g ẑ, are the gradient of the
    # gravitational energy; `EnergyModel.gradient` computes it analytically, by joint levers.
    chain = _tilted_tree()
    energy = EnergyModel.build(chain, G, 0.0)
    move = configuration_move(np.full(3, -5.0), np.full(3, 5.0), chain.lower, chain.upper)
    rng = np.random.default_rng(8)
    for _ in range(5):
        config = make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(-0.8, 0.8, 3))
        links = np.arange(chain.link_count)
        jac = point_jacobians(chain, move, config, links, link_com_positions(chain, config[None])[0])
        from_jacobians = G * np.einsum("k,kt->t", chain.masses, jac[:, 2, :])
        assert np.allclose(from_jacobians, energy.gradient(config[None])[0], rtol=1e-4, atol=1e-6)


def test_a_slide_on_the_wall_keeps_contact_and_descends(wall_world) -> None:
    # The chain straddling the wall 0.3 mm above its tight height (closed form, test_saddle), on a
    # path that crosses it in x. Steepest descent drops it straight into the wall's corners (the
    # trap); the slide's direction keeps both corner contacts, lowers the energy, and — orthogonal
    # to the path — does not slide it along x: it bends the chain over the wall.
    world = wall_world
    problem = build_problem(world, world.start_configuration())
    beta, _ = straddle_saddle(R)
    tight = H + (R + 0.5 * W * math.sin(beta)) / math.cos(beta)
    state = straddle(0.6 * beta, tight)  # a straddle less bent than the saddle's, held by the corners
    state[2] += (R + 0.5 * W * math.sin(0.6 * beta)) / math.cos(0.6 * beta) - (tight - H)
    state[2] += 3e-4
    before, after = state.copy(), state.copy()
    before[0] -= 0.01
    after[0] += 0.01
    slide = ContactSlide(problem)
    slide.step = 0.002
    assert not world.in_collision(state)
    rows = slide.constraints(state)
    assert len(rows) >= 2  # both corners are near
    gradient = world.energy.gradient(state[None])[0]
    plain = slide.move(state[None], descent_steps(gradient[None], slide.weights, 0.002))[0]
    assert world.in_collision(plain)
    moved = slide.propose(np.array([before, state, after]), 1)
    assert moved is not None
    assert world.energy.total_one(moved) < world.energy.total_one(state)
    assert not world.in_collision(moved)
    assert moved[7] > state[7]  # (bent further over the wall)
    assert abs(moved[0] - state[0]) < 1e-3


def test_slides_find_the_straddle_over_the_wall(wall_world) -> None:
    # The saddle by hand (test_saddle): crossing the wall in x, the lowest posture is the symmetric
    # straddle bent to the joint limit (β = α/2), as low as the corners allow. The collision check
    # lets the capsules sink up to the tolerance τ, so the checked problem's saddle is the straddle
    # of radius R − τ. Slides of the straight chain lying on the wall (accepted when free and lower,
    # the path's direction x) reach it: joint at the limit, the chain about τ deep, the energy
    # within 2 % of the closed form — far below the tight straddle of radius R.
    world = wall_world
    problem = build_problem(world, world.start_configuration())
    slide = ContactSlide(problem)
    state = straddle(0.0, H + R + 3e-4)
    energy = world.energy.total_one
    for _ in range(SLIDES):
        before, after = state.copy(), state.copy()
        before[0] -= 0.01
        after[0] += 0.01
        moved = slide.propose(np.array([before, state, after]), 1)
        if moved is not None and not world.in_collision(moved) and energy(moved) < energy(state):
            state = moved
            slide.accepted()
        else:
            slide.refused()
    beta, tight = straddle_saddle(R)
    _, sunk = straddle_saddle(R - TOLERANCE)
    assert beta == pytest.approx(ALPHA / 2)
    assert state[7] == pytest.approx(ALPHA)
    assert energy(state) == pytest.approx(sunk, rel=0.02)
    assert energy(state) < 0.5 * tight
    assert 0.9 * TOLERANCE < world.deepest(state)[0] <= TOLERANCE
    assert state[0] == pytest.approx(straddle(0.0, 0.0)[0])  # (the joint stays over the wall's middle)


#: Slide proposals the wall test makes (each one contact query; about 80 are accepted).
SLIDES = 120


def test_contacts_within_by_hand(sphere_in_cup) -> None:
    # The sphere (r = 0.05 m) 3 mm above the cup's floor (z = 0), away from its walls: one contact
    # within 5 mm, 3 mm away, its point on the sphere's bottom and its normal straight up; none
    # within 2 mm. Then 0.5 mm into the floor: the distance is −0.5 mm.
    world = World(sphere_in_cup)
    try:
        config = make_configuration([0.01, -0.02, 0.053], [0, 0, 0, 1], [])
        links, points, normals, distances = world.contacts_within(config, 0.005)
        assert links.tolist() == [0]
        assert distances[0] == pytest.approx(0.003, abs=1e-5)
        assert np.allclose(points[0], [0.01, -0.02, 0.003], atol=1e-5)
        assert np.allclose(normals[0], [0.0, 0.0, 1.0], atol=1e-6)
        assert len(world.contacts_within(config, 0.002)[0]) == 0
        config[2] = 0.0495
        assert world.contacts_within(config, 0.005)[3][0] == pytest.approx(-0.0005, abs=1e-5)
    finally:
        world.close()
