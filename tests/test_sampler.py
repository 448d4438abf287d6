"""The informed sampler's draping (`sampler.drape`) against postures computed by hand, and the
uniform share of BIT*'s batches that keeps it asymptotically complete (`bitstar.batch_shares`)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.stats import kstest

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.kinematics import link_com_positions
from softfix_cli.physics.world import World
from softfix_cli.planning import bitstar
from softfix_cli.planning.bitstar import batch_shares
from softfix_cli.planning.sampler import drape
from tests.conftest import make_scene, sphere_cup_sampler

G = 9.81


def two_links(limit: float, stiffness: float) -> World:
    """Two 0.1 m links of 0.1 kg, level along x, joint about +y limited to ±`limit` rad."""
    params = {"links": 2, "link_length": 0.1, "mass": 0.2, "joint_limit": limit}
    return World(make_scene({"asset": "chain", "params": params, "stiffness": stiffness}, []))


def iterates(world: World, held: int, steps: int, angle: float = 0.5) -> np.ndarray:
    """The level chain draped about link `held` by 1 … `steps` steps (`steps`, 8)."""
    level = make_configuration([0.0, 0.0, 0.5], [0, 0, 0, 1], [0.0])
    j = np.arange(1, steps + 1)
    c = world.chain
    return drape(world.energy, np.repeat(level[None], steps, axis=0), np.full(steps, angle), c.lower, c.upper,
                 np.full(steps, held), j)  # fmt: skip


@pytest.mark.parametrize("held", [0, 1])
def test_a_limp_two_link_chain_draped_long_enough_hangs_at_its_joint_limit(held: int) -> None:
    # k = 0: with either link held level, the other's centre of mass sits (l/2) sin α below the
    # joint (bending by +α tilts the far link down), so E falls with α up to the limit α = 0.3 rad.
    world = two_links(0.3, 0.0)
    path = iterates(world, held, 12, angle=0.1)
    energy = world.energy.total(path)
    assert np.all(np.diff(energy) <= 0.0)
    assert path[-1, 7] == pytest.approx(0.3, abs=1e-12)
    # E − E(level) = −m g (l/2) sin α, m = 0.1 kg, l = 0.1 m:
    level = world.energy.total(make_configuration([0.0, 0.0, 0.5], [0, 0, 0, 1], [0.0])[None])[0]
    assert energy[-1] - level == pytest.approx(-0.1 * G * 0.05 * math.sin(0.3), rel=1e-9)
    before = link_com_positions(world.chain, make_configuration([0.0, 0.0, 0.5], [0, 0, 0, 1], [0.0])[None])
    assert np.allclose(link_com_positions(world.chain, path)[:, held], before[0, held], atol=1e-9)
    world.close()


@pytest.mark.parametrize("held", [0, 1])
def test_a_sprung_two_link_chain_draped_settles_where_gravity_balances_the_spring(held: int) -> None:
    # k = 0.3 N·m/rad, limit 1 rad: E(α) = −m g (l/2) sin α + ½ k α² (+ const), stationary where
    # m g (l/2) cos α = k α — about 0.161 rad, inside the limit.
    world = two_links(1.0, 0.3)
    equilibrium = brentq(lambda a: 0.1 * G * 0.05 * math.cos(a) - 0.3 * a, 0.0, 1.0)
    path = iterates(world, held, 80)
    energy = world.energy.total(path)
    assert np.all(np.diff(energy) <= 0.0) and energy[-1] < energy[0]
    assert path[-1, 7] == pytest.approx(equilibrium, abs=1e-5)
    assert abs(path[0, 7] - equilibrium) > 0.1  # (one step of 0.5 rad overshoots and is not taken)
    world.close()


def test_draping_a_four_link_chain_lowers_its_energy_step_by_step_to_the_limits() -> None:
    # Four links held at the second, k = 0: the posture draped over an edge is an arch, each link
    # turned down from the one before by +α whichever link is held (a bend α_j turns everything
    # beyond joint j down relative to what is before it), and with the arch's ends at 0.5 rad per
    # joint no bend lowers it further: every joint at its limit +0.5 rad, the held link unmoved.
    world = World(make_scene({"asset": "chain", "params": {"links": 4, "link_length": 0.1, "mass": 0.2}}, []))
    level = make_configuration([0.0, 0.0, 0.5], [0, 0, 0, 1], [0.0, 0.0, 0.0])
    c, n = world.chain, 30
    path = drape(world.energy, np.repeat(level[None], n, axis=0), np.full(n, 0.2), c.lower, c.upper,
                 np.full(n, 1), np.arange(1, n + 1))  # fmt: skip
    energy = world.energy.total(path)
    assert np.all(np.diff(energy) <= 0.0)
    assert np.allclose(path[-1, 7:], [0.5, 0.5, 0.5], atol=1e-9)
    held = link_com_positions(world.chain, path)[:, 1]
    assert np.allclose(held, link_com_positions(world.chain, level[None])[0, 1], atol=1e-9)
    world.close()


def test_every_batch_keeps_a_uniform_share_over_the_informed_set() -> None:
    # What keeps BIT* complete: at least UNIFORM_SHARE of every batch, in every phase (no escape
    # yet, growing finely, an escape known, stalled), is drawn uniformly over the informed set.
    least = math.ceil(0.1 * bitstar.SAMPLES_PER_BATCH)
    for batches in range(1, 3 * bitstar.FINE_AFTER):
        for known in (False, True):
            for stalled in range(0, 3 * bitstar.KNOWN_GROW_STALL):
                uniform, focus, grow = batch_shares(batches, known, stalled)
                assert uniform + focus + grow == bitstar.SAMPLES_PER_BATCH
                assert uniform >= least and focus >= 0 and grow >= 0
    # (and the focused and grown shares are still used where they were)
    assert batch_shares(1, True, 0)[1] == bitstar.SAMPLES_PER_BATCH // 2
    assert batch_shares(bitstar.FINE_AFTER + 1, False, 0)[2] == bitstar.SAMPLES_PER_BATCH - least


def test_uniform_samples_spread_over_the_whole_informed_slab() -> None:
    # A rigid sphere: the informed set is the search box cut at z < (E(ξ_s) + u) / (m g), every
    # orientation; uniform draws give each coordinate a uniform law over its range.
    world, problem, sampler = sphere_cup_sampler(3)
    u = 0.05
    samples = sampler.sample(4000, u)
    cap = min(problem.upper[2], sampler.height_cap(u))
    lows, highs = problem.lower, np.array([problem.upper[0], problem.upper[1], cap])
    for axis, (lo, hi) in enumerate(zip(lows, highs)):
        assert kstest(samples[:, axis], "uniform", args=(lo, hi - lo)).pvalue > 1e-3
    world.close()
