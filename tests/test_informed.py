"""The informed set's height cap for articulated objects: z < (E(ξ_s) + u) / (M g) + D with D the
largest distance the centre of mass can hang below the base over the joint box. D is checked against
the largest mass moment found by sampling and local optimisation (not the bound's own algebra), and
the cap against the highest states of energy below the bound that those postures make — a check a
cap 5 % too low fails."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from softfix_cli.physics.configuration import quat_from_axis_angle, quat_multiply
from softfix_cli.physics.kinematics import Chain, moment_bound, planar_weighted_offset, tree_link_frames
from softfix_cli.physics.world import World
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.sampler import InformedSampler
from softfix_cli.scene.config import load_scene
from tests.conftest import ROOT, make_scene


def moment(chain: Chain, angles: np.ndarray) -> np.ndarray:
    """|Σ mₗ (cₗ − c₀)| (kg·m) of postures (N, nj): by the energy's planar-chain sum (tested against
    PyBullet in test_energy.py) or by walking the tree link by link."""
    angles = np.atleast_2d(angles)
    if chain.planar is not None:
        return np.linalg.norm(planar_weighted_offset(chain.planar, angles), axis=1)
    base = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (len(angles), 1))
    positions = tree_link_frames(chain, np.concatenate([base, angles], axis=1))[0]
    return np.linalg.norm(np.einsum("l,nlk->nk", chain.masses, positions - positions[:, :1]), axis=1)


def largest_moments(chain: Chain, lower: np.ndarray, upper: np.ndarray, seed: int,
                    starts: int = 4) -> tuple[float, np.ndarray]:  # fmt: skip
    """The largest moment found over the box, and its posture: the best of 4,000 uniform postures,
    the limits' corners and α = 0 (clipped), each polished by L-BFGS-B."""
    rng = np.random.default_rng(seed)
    nj = len(lower)
    odd = np.arange(nj) % 2 == 1
    limits = [lower, upper, np.where(odd, lower, upper), np.clip(0.0, lower, upper)]
    candidates = np.concatenate([rng.uniform(lower, upper, (4000, nj)), limits])
    values = moment(chain, candidates)
    best, posture = -math.inf, candidates[0]
    for x0 in candidates[np.argsort(values)[::-1][:starts]].tolist() + [candidates[-1]]:
        found = minimize(
            lambda x: -moment(chain, x)[0], x0, bounds=list(zip(lower, upper)), method="L-BFGS-B"
        )
        for value, x in ((-float(found.fun), found.x), (float(moment(chain, np.asarray(x0))[0]), x0)):
            if value > best:
                best, posture = value, np.asarray(x)
    return best, posture


def highest_states(world: World, posture: np.ndarray, energy: float) -> np.ndarray:
    """States (3, 7 + nj) of energy `energy` − 1 µJ with the joints at `posture` and the base as high
    as the energy allows: turned so the mass moment w points straight down (then E = M g z − g |w| +
    elastic), in three headings about the vertical."""
    chain, g = world.chain, world.energy.gravity
    positions = tree_link_frames(chain, np.concatenate([[0, 0, 0, 0, 0, 0, 1.0], posture])[None])[0][0]
    w = chain.masses @ (positions - positions[0])
    down = np.array([0.0, 0.0, -1.0])
    axis = np.cross(w, down)
    angle = math.atan2(float(np.linalg.norm(axis)), float(w @ down))
    axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-12 else np.array([1.0, 0.0, 0.0])
    states = []
    for heading in (0.0, 1.0, 2.5):
        q = quat_from_axis_angle(axis, angle)
        yaw = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), heading)
        state = np.concatenate([[0.0, 0.0, 0.0], quat_multiply(yaw, q), posture])
        # E is affine in the base height: place it where E = energy − 1 µJ.
        state[2] = (energy - 1e-6 - world.energy.total(state[None])[0]) / (g * chain.total_mass)
        states.append(state)
    out = np.array(states)
    assert np.allclose(world.energy.total(out), energy - 1e-6, atol=1e-12)
    return out


def chain_scene(links: int, joint_limit: float):
    """`links` links of 0.02 m and 0.2 kg in all, joints within ±`joint_limit` rad; no obstacles."""
    params = {"links": links, "link_length": 0.02, "mass": 0.2}
    return make_scene({"asset": "chain", "params": params, "joint_limit": joint_limit, "stiffness": 0.01,
                       "position": [0.0, 0.0, 1.0]}, [])  # fmt: skip


def fish_offset() -> float:
    """The fish's D by hand: straight, link i's centre is i · L from the head's (L = 0.3 m / 12),
    its mass ∝ rᵢ², the radii linear from 12 mm to 4 mm (`assets.shapes.fish`)."""
    radii = [0.012 + (0.004 - 0.012) * i / 11 for i in range(12)]
    weights = [r * r for r in radii]
    return sum(w * i * 0.3 / 12 for i, w in enumerate(weights)) / sum(weights)


@pytest.mark.parametrize(
    ("name", "scene", "by_hand"),
    [
        ("fish", lambda: load_scene(ROOT / "configs" / "fish_bowl.yaml"), fish_offset),
        # 40 links of 0.02 m, ±1 rad: straight, link i is 0.02 i from the base: D = 0.02 · 39 / 2.
        ("chain40", lambda: chain_scene(40, 1.0), lambda: 0.02 * 39 / 2),
    ],
)
def test_the_height_cap_holds_every_state_below_the_bound_and_no_more(name, scene, by_hand) -> None:
    world = World(scene())
    problem = build_problem(world, world.start_configuration())
    sampler = InformedSampler(problem, np.random.default_rng(0))
    mass = world.chain.total_mass
    # D is the straight posture's, by hand, and the largest moment sampling and optimisation find.
    assert sampler.offset == pytest.approx(by_hand(), rel=1e-8)  # (the URDF rounds the masses)
    largest, posture = largest_moments(world.chain, problem.joint_lower, problem.joint_upper, seed=3)
    assert largest / mass <= sampler.offset * (1 + 1e-12)
    assert largest / mass >= sampler.offset * (1 - 1e-6)  # exact: no slack above the true maximum
    assert moment_bound(world.chain, problem.joint_lower, problem.joint_upper).exact

    def holds(offset: float) -> bool:
        """Every state of energy below E(ξ_s) + u has its base under the cap with this offset."""
        for u in (0.01, 0.1, 1.0):
            cap = (problem.start_energy + u) / sampler.weight + offset
            below = highest_states(world, posture, problem.start_energy + u)
            if not np.all(below[:, 2] < cap):
                return False
        return True

    assert holds(sampler.offset)
    assert not holds(0.95 * sampler.offset)  # (the sampled bound of softfix ≤ 0.3.12 on the 40-link chain)
    u = 0.1
    top = highest_states(world, posture, problem.start_energy + u)[:, 2].max()
    assert sampler.height_cap(u) - top == pytest.approx(1e-6 / sampler.weight, rel=1e-3)  # tight
    world.close()


def test_a_box_without_the_straight_posture_is_bounded_conservatively() -> None:
    # The fish bent within [0.2, 0.5] rad at every joint: no posture aligns its links, so the bound is
    # not exact; it is above everything optimisation finds, by a stated factor.
    world = World(load_scene(ROOT / "configs" / "fish_bowl.yaml"))
    lower, upper = np.full(11, 0.2), np.full(11, 0.5)
    bound = moment_bound(world.chain, lower, upper)
    largest, _ = largest_moments(world.chain, lower, upper, seed=4)
    assert not bound.exact and largest <= bound.value
    assert bound.value / largest < 1.15  # (measured 1.122)
    world.close()


def tilted_tree() -> Chain:
    """A tree of 6 links, no planar form: joints about x, y, z and a tilted axis, a fixed joint, two
    branches from link 1, frames turned at the origins and centres of mass."""
    turn = quat_from_axis_angle(np.array([1.0, 1.0, 0.0]) / math.sqrt(2), 0.7)
    tilt = quat_from_axis_angle(np.array([0.0, 0.0, 1.0]), -0.4)
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    return Chain(
        masses=np.array([0.3, 0.1, 0.05, 0.08, 0.02, 0.04]),
        parent=np.array([0, 1, 1, 3, 2]),
        origin_position=np.array(
            [[0.1, 0.0, 0.02], [0.05, 0.03, 0.0], [0.0, -0.06, 0.01], [0.04, 0.0, 0.0], [0.03, 0.0, 0.02]]
        ),  # fmt: skip
        origin_orientation=np.array([turn, identity, tilt, identity, turn]),
        axis=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.0, 0.8]]),
        dof=np.array([0, 1, 2, -1, 3]),
        com_position=np.array(
            [[0.05, 0.0, 0.0], [0.02, 0.01, 0.0], [0.0, -0.03, 0.0], [0.02, 0.0, 0.01], [0.01, 0.01, 0.0]]
        ),  # fmt: skip
        com_orientation=np.array([identity, tilt, identity, turn, identity]),
        lower=np.array([-1.0, -0.5, -2.0, -0.3]),
        upper=np.array([1.0, 1.5, 0.5, 0.9]),
    )


def test_a_tree_is_bounded_conservatively() -> None:
    chain = tilted_tree()
    assert chain.planar is None
    bound = moment_bound(chain, chain.lower, chain.upper)
    largest, _ = largest_moments(chain, chain.lower, chain.upper, seed=5, starts=10)
    assert not bound.exact and largest <= bound.value
    assert bound.value / largest < 1.1  # (measured 1.039)
