"""The two-link chain over a thin wall, whose saddle is known in closed form: the scene and the
formulas that `test_saddle` and `test_slide` share (the `wall_world` fixture is in conftest)."""

from __future__ import annotations

import math

import numpy as np

from softfix_cli.physics.world import World
from tests.conftest import make_scene

G = 9.81

# The two-link chain over a thin wall. Links of length L (the capsules' full length, end caps
# included: each link's capsule axis runs from r to L − r from its joint end), radius R, mass M/2
# each, bend limit ±ALPHA about y, no spring. The wall: a box W thick in x, its top at z = H.
L, R, M, ALPHA, W, H = 0.1, 0.01, 0.2, 0.6, 0.04, 0.0
TOLERANCE = 0.001


def straddle_energy(beta: float, radius: float) -> float:
    """E (J) of the symmetric straddle: the joint above the wall's middle, both links tilted down by
    β (rad), the joint as low as the wall's top corners (±W/2, H) allow for capsules of `radius`:
    the corner's distance to a link's axis, ((z_j − H) cos β − (W/2) sin β), must be at least the
    radius, so z_j = H + (radius + (W/2) sin β) / cos β; the links' centres hang (L/2) sin β below
    the joint. (The corners project onto the cylinders, beyond the end caps, as W/2 > R here; the
    top face between them lies below the caps; so the corners are the only contacts.)"""
    joint = H + (radius + 0.5 * W * math.sin(beta)) / math.cos(beta)
    return M * G * (joint - 0.5 * L * math.sin(beta))


def straddle_saddle(radius: float) -> tuple[float, float]:
    """(β, E) of the lowest straddle over β in [0, ALPHA / 2] (grid search, 10⁴ steps)."""
    betas = np.linspace(0.0, ALPHA / 2, 10_001)
    energies = [straddle_energy(float(b), radius) for b in betas]
    k = int(np.argmin(energies))
    return float(betas[k]), float(energies[k])


def make_wall_world() -> World:
    """The chain (resting far from the wall) and the wall, loaded."""
    scene = make_scene(
        {
            "asset": "chain",
            "params": {"links": 2, "link_length": L, "radius": R, "mass": M, "joint_limit": ALPHA},
            "position": [-0.3, 0.0, -0.1],
        },  # fmt: skip
        [
            {
                "asset": "box",
                "params": {"size_x": W, "size_y": 3.0, "size_z": 2.0},
                "position": [0.0, 0.0, H - 1.0],
                "name": "wall",
            }
        ],  # fmt: skip
    )
    return World(scene, tolerance=TOLERANCE)


def straddle(beta: float, joint: float) -> np.ndarray:
    """The chain with its joint at (0, 0, `joint`) and both links tilted down by β (rad)."""
    # The base (link 0, centred on its centre of mass) rises to the joint at +x: turned by −β
    # about y; the joint bends by 2β.
    base = np.array([-0.5 * L * math.cos(beta), 0.0, joint - 0.5 * L * math.sin(beta)])
    q = [0.0, math.sin(-beta / 2), 0.0, math.cos(-beta / 2)]
    return np.array([*base, *q, 2 * beta])
