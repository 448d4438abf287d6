"""Energy of known configurations, and our forward kinematics against PyBullet's link states."""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from softfix_cli.physics.configuration import make_configuration, quat_from_axis_angle, quat_multiply
from softfix_cli.physics.energy import EnergyModel
from softfix_cli.physics.kinematics import (
    Chain,
    highest_link,
    hold_link,
    link_com_frames,
    link_com_positions,
    tree_link_frames,
    turn_about_vertical,
)
from softfix_cli.physics.world import World
from tests.conftest import make_scene

G = 9.81


@pytest.fixture(scope="module")
def chain_world():
    # 4 links of 0.1 m, 0.05 kg each, springs k = 0.3 N·m/rad; no obstacles.
    scene = make_scene(
        {"asset": "chain", "params": {"links": 4, "link_length": 0.1, "mass": 0.2}, "stiffness": 0.3}, []
    )
    world = World(scene)
    yield world
    world.close()


@pytest.mark.parametrize("asset", ["fish", "chain"])
def test_energy_matches_pybullet_link_states(asset) -> None:
    # The energy model (a planar-chain shortcut for these) against PyBullet's own link centres,
    # and the generic tree walk of kinematics.py against both.
    world = World(make_scene({"asset": asset, "stiffness": 0.02}, []))
    rng = np.random.default_rng(11)
    masses = [
        pb.getDynamicsInfo(world.body, j, physicsClientId=world.client)[0]
        for j in range(-1, len(world.dof_joints))
    ]
    lo, hi = world.chain.lower, world.chain.upper
    for _ in range(20):
        config = make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(lo, hi))
        world.set_configuration(config)
        coms = [pb.getBasePositionAndOrientation(world.body, physicsClientId=world.client)[0]]
        coms += [
            pb.getLinkState(world.body, j, computeForwardKinematics=True, physicsClientId=world.client)[0]
            for j in world.dof_joints
        ]
        reference = G * sum(m * c[2] for m, c in zip(masses, coms)) + 0.5 * 0.02 * float(
            config[7:] @ config[7:]
        )
        assert world.energy.total(config[None])[0] == pytest.approx(reference, abs=1e-9)
        assert world.energy.total_one(config) == pytest.approx(reference, abs=1e-9)
        assert np.allclose(link_com_positions(world.chain, config)[0], coms, atol=1e-12)
        turns = [pb.getBasePositionAndOrientation(world.body, physicsClientId=world.client)[1]]
        turns += [
            pb.getLinkState(world.body, j, computeForwardKinematics=True, physicsClientId=world.client)[1]
            for j in world.dof_joints
        ]
        for walk in (link_com_frames, tree_link_frames):  # the planar shortcut and the tree walk
            positions, orientations = walk(world.chain, config[None])
            assert np.allclose(positions[0], coms, atol=1e-12)
            # the same rotation: |q · q'| = 1 (q and −q are one rotation)
            assert np.allclose(np.abs(np.sum(orientations[0] * turns, axis=1)), 1.0, atol=1e-9)
    assert world.energy.planar is not None
    assert world.chain.planar is not None
    world.close()


def test_rigid_energy_is_m_g_z() -> None:
    scene = make_scene({"asset": "sphere", "params": {"mass": 0.2}}, [])
    world = World(scene)
    config = make_configuration([0.3, -0.2, 1.5], [0, 0, 0, 1])
    assert world.energy.total(config[None])[0] == pytest.approx(0.2 * G * 1.5, rel=1e-12)
    world.close()


def test_forward_kinematics_matches_pybullet(chain_world) -> None:
    rng = np.random.default_rng(7)
    w = chain_world
    for _ in range(25):
        q = rng.normal(size=4)
        config = make_configuration(rng.uniform(-1, 1, 3), q, rng.uniform(-0.5, 0.5, 3))
        w.set_configuration(config)
        coms = [pb.getBasePositionAndOrientation(w.body, physicsClientId=w.client)[0]]
        coms += [
            pb.getLinkState(w.body, j, computeForwardKinematics=True, physicsClientId=w.client)[0]
            for j in range(3)
        ]
        masses = [pb.getDynamicsInfo(w.body, j, physicsClientId=w.client)[0] for j in range(-1, 3)]
        reference = G * sum(m * c[2] for m, c in zip(masses, coms)) + 0.5 * 0.3 * float(
            config[7:] @ config[7:]
        )
        assert w.energy.total(config[None])[0] == pytest.approx(reference, abs=1e-9)


def test_straight_chain_energy_is_total_mass_at_base_height(chain_world) -> None:
    config = make_configuration([0, 0, 0.7], [0, 0, 0, 1], [0, 0, 0])
    parts = chain_world.energy.parts(config[None])
    assert parts["energy_gravitational"][0] == pytest.approx(0.2 * G * 0.7, rel=1e-12)
    assert parts["energy_elastic"][0] == 0.0


def test_bent_chain_by_hand(chain_world) -> None:
    # Base link along x with its centre at the origin; joint 0 at x = 0.05 m. Bending joint 0 by
    # α about +y tilts the remaining three links down by α (x → (cos α, 0, −sin α)). Their
    # centres sit 0.05, 0.15, 0.25 m along the tilted line from the joint.
    alpha = 0.4
    config = make_configuration([0, 0, 0], [0, 0, 0, 1], [alpha, 0, 0])
    m = 0.05
    z = [-(d * math.sin(alpha)) for d in (0.05, 0.15, 0.25)]
    expected_grav = G * m * sum(z)
    parts = chain_world.energy.parts(config[None])
    assert parts["energy_gravitational"][0] == pytest.approx(expected_grav, rel=1e-9)
    assert parts["energy_elastic"][0] == pytest.approx(0.5 * 0.3 * alpha**2, rel=1e-12)


def test_batched_energy_equals_one_by_one(chain_world) -> None:
    rng = np.random.default_rng(1)
    configs = np.array(
        [
            make_configuration(
                rng.uniform(-1, 1, 3),
                quat_from_axis_angle(np.array([1.0, 0, 0]), rng.uniform()),
                rng.uniform(-0.5, 0.5, 3),
            )
            for _ in range(10)
        ]
    )
    batch = chain_world.energy.total(configs)
    single = [chain_world.energy.total_one(c) for c in configs]
    assert np.allclose(batch, single, atol=1e-12)


def _tilted_configs(rng: np.random.Generator, n: int) -> np.ndarray:
    """n configurations of the 4-link chain: random positions (m), orientations and joints (rad)."""
    return np.array(
        [
            make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(-0.5, 0.5, 3))
            for _ in range(n)
        ]
    )


def test_holding_a_link_moves_only_the_base(chain_world) -> None:
    # New joint angles with link k held: link k's centre-of-mass frame is where it was, the joints
    # are the new ones, and with unchanged joints nothing moves.
    rng = np.random.default_rng(3)
    chain = chain_world.chain
    n = 20
    configs = _tilted_configs(rng, n)
    link = rng.integers(0, chain.link_count, n)
    positions, orientations = link_com_frames(chain, configs)
    at, turned = positions[np.arange(n), link], orientations[np.arange(n), link]
    assert np.allclose(hold_link(chain, configs, link, at, turned), configs, atol=1e-12)
    bent = configs.copy()
    bent[:, 7:] = rng.uniform(-0.5, 0.5, (n, 3))
    held = hold_link(chain, bent, link, at, turned)
    assert np.array_equal(held[:, 7:], bent[:, 7:])
    new_positions, new_orientations = link_com_frames(chain, held)
    assert np.allclose(new_positions[np.arange(n), link], at, atol=1e-12)
    same = np.abs(np.sum(new_orientations[np.arange(n), link] * turned, axis=1))  # |q·q'| = 1
    assert np.allclose(same, 1.0, atol=1e-12)


def test_turning_about_a_links_vertical_moves_every_link_round_it_at_its_height(chain_world) -> None:
    # Expected by hand from the original link centres: link k stays, every link's (x, y) turns by θ
    # about link k's, every z stays, so E (gravity and springs) is unchanged. The bodies are tilted,
    # so a turn about the body's own z axis (q ⊗ turn instead of turn ⊗ q) would change heights, and a
    # turn about the base's vertical would move link k: both fail here.
    rng = np.random.default_rng(5)
    chain = chain_world.chain
    n = 20
    configs = _tilted_configs(rng, n)
    link = rng.integers(1, chain.link_count, n)
    angle = rng.uniform(-np.pi, np.pi, n)
    turned = turn_about_vertical(chain, configs, link, angle)
    before, after = link_com_positions(chain, configs), link_com_positions(chain, turned)
    pivot = before[np.arange(n), link]
    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
    dx, dy = before[..., 0] - pivot[:, None, 0], before[..., 1] - pivot[:, None, 1]
    assert np.allclose(after[..., 0], pivot[:, None, 0] + cos * dx - sin * dy, atol=1e-12)
    assert np.allclose(after[..., 1], pivot[:, None, 1] + sin * dx + cos * dy, atol=1e-12)
    assert np.allclose(after[..., 2], before[..., 2], atol=1e-12)
    energy = chain_world.energy
    assert np.allclose(energy.total(turned), energy.total(configs), rtol=0, atol=1e-12)
    assert np.array_equal(turned[:, 7:], configs[:, 7:])


def test_the_highest_link_of_an_arch_is_its_second_and_a_turn_about_it_keeps_it_in_place(chain_world) -> None:
    # The 4-link chain (links of 0.1 m along +x, joints about +y, +θ bending the next link down)
    # with its base pitched up by 0.4 rad and every joint at +0.4 rad: the links point at +0.4, 0,
    # −0.4 and −0.8 rad above the horizontal, so by hand the centres' heights are 0,
    # 0.05 sin 0.4 = 0.01947, 0.05 (sin 0.4 + sin(−0.4)) = 0 and 0.05 (sin(−0.4) + sin(−0.8)) < 0 m:
    # link 1 is highest — neither the base nor an end. Straight and pitched up or down, the last or
    # the first link is, so no fixed index passes all three. A turn about it leaves it in place.
    chain = chain_world.chain
    up = quat_from_axis_angle(np.array([[0.0, 1.0, 0.0]]), np.array([-0.4]))[0]  # +x rises
    arch = make_configuration(np.zeros(3), up, np.full(3, 0.4))
    heights = link_com_positions(chain, arch[None])[0, :, 2]
    assert np.allclose(heights[:3], [0.0, 0.05 * math.sin(0.4), 0.0], atol=1e-12)
    straight_up = make_configuration(np.zeros(3), up, np.zeros(3))
    down = quat_from_axis_angle(np.array([[0.0, 1.0, 0.0]]), np.array([0.4]))[0]
    straight_down = make_configuration(np.zeros(3), down, np.zeros(3))
    assert highest_link(chain, np.array([arch, straight_up, straight_down])).tolist() == [1, 3, 0]
    turned = turn_about_vertical(chain, arch[None], highest_link(chain, arch[None]), np.array([math.pi]))
    assert np.allclose(link_com_positions(chain, turned)[0, 1], link_com_positions(chain, arch[None])[0, 1],
                       atol=1e-12)  # fmt: skip


def _tangent_move(config: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """config moved by a tangent vector: translation, world rotation vector about the base, joints."""
    out = config.copy()
    out[:3] += delta[:3]
    angle = float(np.linalg.norm(delta[3:6]))
    if angle > 0:
        out[3:7] = quat_multiply(quat_from_axis_angle(delta[3:6] / angle, angle), config[3:7])
    out[7:] += delta[6:]
    return out


def _finite_difference_gradient(energy, config: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of `energy.total` along each tangent coordinate."""
    grad = np.zeros(len(config) - 1)
    for i in range(len(grad)):
        step = np.zeros(len(grad))
        step[i] = h
        plus = energy.total(_tangent_move(config, step)[None])[0]
        minus = energy.total(_tangent_move(config, -step)[None])[0]
        grad[i] = (plus - minus) / (2 * h)
    return grad


def _tilted_tree() -> Chain:
    """A non-planar tree (tilted joint frames, two children on the base, one fixed joint) that the
    energy walks with `tree_link_frames`."""
    rng = np.random.default_rng(3)
    unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
    return Chain(
        masses=np.array([0.3, 0.1, 0.2, 0.05, 0.15]),
        parent=np.array([0, 0, 1, 3]),
        origin_position=rng.normal(0, 0.1, (4, 3)),
        origin_orientation=unit(rng.normal(size=(4, 4))),
        axis=unit(rng.normal(size=(4, 3))),
        dof=np.array([0, 1, -1, 2]),
        com_position=rng.normal(0, 0.1, (4, 3)),
        com_orientation=unit(rng.normal(size=(4, 4))),
        lower=np.full(3, -1.0),
        upper=np.full(3, 1.0),
    )


@pytest.mark.parametrize("asset", ["fish", "chain", "tree", "rigid"])
def test_energy_gradient_matches_central_differences(asset) -> None:
    # The analytic gradient in tangent coordinates against central differences of E itself.
    world = None
    if asset in ("fish", "chain"):
        world = World(make_scene({"asset": asset, "stiffness": 0.02}, []))
        energy = world.energy
    elif asset == "tree":
        energy = EnergyModel.build(_tilted_tree(), G, (0.1, 0.0, 0.4))
    else:
        energy = EnergyModel.build(Chain.rigid(0.7), G, 0.0)
    rng = np.random.default_rng(5)
    lo, hi = energy.chain.lower, energy.chain.upper
    configs = np.array(
        [make_configuration(rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(lo, hi)) for _ in range(8)]
    )
    analytic = energy.gradient(configs)
    assert analytic.shape == (8, 6 + energy.chain.dof_count)
    for config, grad in zip(configs, analytic):
        numeric = _finite_difference_gradient(energy, config)
        assert np.allclose(grad, numeric, rtol=1e-6, atol=1e-7)
    if world is not None:
        world.close()
