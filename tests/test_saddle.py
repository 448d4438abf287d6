"""Saddle refinement (`planning.saddle`): the string method on an analytic potential, and on a
two-link chain straddling a thin wall, whose saddle is known in closed form."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from softfix_cli.planning.context import PlanningContext
from softfix_cli.planning.problem import build_problem
from softfix_cli.planning.refine import PeakDescent
from softfix_cli.planning.saddle import StringOps, relax
from tests.wall_scene import TOLERANCE, G, H, M, R, W, straddle, straddle_saddle


def _curved_valley(points: np.ndarray) -> np.ndarray:
    """V(x, y) = (x² − 1)² + 4 (y − 1 + x²)²: minima 0 at (±1, 0), saddle 1 at (0, 1) (J)."""
    x, y = points[:, 0], points[:, 1]
    return (x * x - 1) ** 2 + 4 * (y - 1 + x * x) ** 2


def _curved_valley_gradient(points: np.ndarray) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    u = y - 1 + x * x
    return np.stack([4 * x * (x * x - 1) + 16 * u * x, 8 * u], axis=1)


def _plane_ops(admit=lambda old, new: new) -> StringOps:
    return StringOps(
        energy=_curved_valley,
        gradient=_curved_valley_gradient,
        move=lambda configs, deltas: configs + deltas,
        interpolate=lambda a, b, t: a + (b - a) * t[:, None],
        length=lambda a, b: float(np.linalg.norm(b - a)),
        weights=np.ones(2),
        admit=admit,
    )


def _densified_peak(images: np.ndarray, energy) -> float:
    fine = np.concatenate([a + (b - a) * np.linspace(0, 1, 50)[:, None] for a, b in zip(images, images[1:])])
    return float(np.max(energy(fine)))


def test_string_method_finds_the_saddle_of_a_curved_valley() -> None:
    # From the straight path y = 0 between the minima (peak 5 at the origin) to the curved minimum
    # energy path y = 1 − x², whose highest point is the saddle, V = 1. Every path between the
    # minima rises to at least 1 (the mountain pass), so the polyline's peak lies in [1, 1 + small].
    x = np.linspace(-1.0, 1.0, 21)
    straight = np.stack([x, np.zeros_like(x)], axis=1)
    assert _densified_peak(straight, _curved_valley) == pytest.approx(5.0)
    relaxed = relax(straight, _plane_ops(), step=0.05, iterations=300)
    assert 1.0 - 1e-9 <= _densified_peak(relaxed, _curved_valley) <= 1.01
    assert np.allclose(relaxed[[0, -1]], straight[[0, -1]])  # (the ends stay)
    middle = relaxed[np.argmax(_curved_valley(relaxed))]
    assert np.allclose(middle, [0.0, 1.0], atol=0.05)


def test_string_method_keeps_out_of_a_forbidden_region() -> None:
    # A disc about the saddle that `admit` refuses: the string must pass around it, higher.
    def admit(old: np.ndarray, new: np.ndarray) -> np.ndarray | None:
        return None if np.hypot(new[0], new[1] - 1.0) < 0.3 else new

    x = np.linspace(-1.0, 1.0, 21)
    relaxed = relax(np.stack([x, np.zeros_like(x)], axis=1), _plane_ops(admit), step=0.05, iterations=300)
    assert np.all(np.hypot(relaxed[:, 0], relaxed[:, 1] - 1.0) >= 0.3)
    assert _densified_peak(relaxed, _curved_valley) > 1.05


def test_closed_form_straddle_is_free_and_tight(wall_world) -> None:
    # The formula against the collision check itself: the straddle at its height is free, a
    # little lower (more than the tolerance) it is not.
    beta, _ = straddle_saddle(R)
    for lower, free in ((0.0, True), (2 * TOLERANCE, False)):
        joint = H + (R + 0.5 * W * math.sin(beta)) / math.cos(beta) - lower
        assert wall_world.in_collision(straddle(beta, joint)) != free


def test_saddle_refinement_lowers_the_crossing_but_not_below_the_straddle(wall_world) -> None:
    # The straight chain lifted over the wall 1 cm above its top: a few saddle proposals lower the
    # crossing, every accepted path checked like any other, and never below the floor — the
    # closed-form straddle with the capsules thinned by the tolerance, the lowest any crossing can
    # get. The trap: the same string with its collision checks left out goes below the floor (through
    # the wall), so staying above it is the checks' doing.
    world = wall_world
    problem = build_problem(world, world.start_configuration())
    ctx = PlanningContext.build(problem)
    start = problem.start
    up, over, down = start.copy(), start.copy(), start.copy()
    up[2] = over[2] = H + R + 0.01
    over[0] = down[0] = 0.3
    descent = PeakDescent(ctx, seed=1)
    states = descent.densify(np.array([start, up, over, down]))
    energies = world.energy.total(states)
    high = float(np.max(energies))
    assert high == pytest.approx(M * G * (H + R + 0.01))
    _, closed = straddle_saddle(R)
    _, floor = straddle_saddle(R - TOLERANCE)
    assert floor < closed < high
    assert descent.saddle is not None
    careless = replace(descent.saddle.ops, admit=lambda old, new: new, connected=lambda a, b: True)
    assert careless is not None
    window = states[np.unique(np.linspace(0, len(states) - 1, 41).astype(int))]
    assert float(np.max(careless.energy(relax(window, careless, 0.002, 40)))) < floor
    for _ in range(PROPOSALS):
        step = descent.saddle.step(states, energies)
        if step is not None:
            states, energies = step
    peak = float(np.max(energies))
    assert descent.saddle.accepted >= 1
    assert floor <= peak < high - 0.3 * (high - closed)
    assert ctx.evaluate(states)[0] == pytest.approx(peak - problem.start_energy)


#: Saddle proposals the wall test makes (each a few hundred collision checks).
PROPOSALS = 4
