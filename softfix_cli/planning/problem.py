"""The escape problem of one frame: start, search bounds and goal region, without OMPL.

Following the paper, B is a ball containing the obstacles; an object whose base reaches the
lowest point of B inflated by the object's own radius, with α = 0, is below every obstacle and
has escaped. The search bounds are that inflated ball's bounding box (plus a margin), grown to
hold the start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..configuration import JOINTS, POSITION
from ..errors import StartInCollisionError
from ..world import World

#: How far (rad) a recorded joint angle may overshoot its limit (PyBullet's limits are soft).
JOINT_OVERSHOOT = 0.01

#: Energy below which a bound counts as zero: lifting the object by 0.1 mm (J per kg·m/s²·m).
ZERO_LIFT = 1e-4


@dataclass
class EscapeProblem:
    """Everything a planner run needs about one frame.

    `start` is the (resolved) start configuration, `start_shift` the distance (m) it was moved to
    clear penetrations, `start_energy` E(ξ_s) in J. `lower`/`upper` bound the base position (m);
    `goal_position` (m) and `goal_radius` (m) define the goal region; `ball_center`/`ball_radius`
    the inflated ball B (m). `resolution` is the edge-checking resolution as a fraction of the
    space's extent; `energy_epsilon` (J) the bound treated as zero.
    """

    world: World
    start: np.ndarray
    start_shift: float
    start_energy: float
    lower: np.ndarray
    upper: np.ndarray
    ball_center: np.ndarray
    ball_radius: float
    goal_position: np.ndarray
    goal_radius: float
    resolution: float
    energy_epsilon: float

    @property
    def joint_lower(self) -> np.ndarray:
        return self.world.chain.lower

    @property
    def joint_upper(self) -> np.ndarray:
        return self.world.chain.upper


def resolve_start(world: World, config: np.ndarray, max_correction: float) -> tuple[np.ndarray, float]:
    """Move a start that penetrates obstacles by the smallest translation that frees it.

    Recorded frames rest in contact with small solver penetrations. While some contact is deeper
    than the collision tolerance, the base is pushed along the deepest contact's normal until
    that contact is half the tolerance deep. Joint angles that PyBullet's soft joint limits let
    overshoot by up to `JOINT_OVERSHOOT` rad are clamped to the limits first. Returns the freed
    configuration and the length (m) of the total move; raises StartInCollisionError when more
    than `max_correction` m is needed.
    """
    config = np.array(config, dtype=float)
    lo, hi = world.chain.lower, world.chain.upper
    joints = config[JOINTS]
    if np.any(joints < lo - JOINT_OVERSHOOT) or np.any(joints > hi + JOINT_OVERSHOOT):
        j = int(np.argmax(np.maximum(lo - joints, joints - hi)))
        raise StartInCollisionError(
            f"start joint {j} = {joints[j]:.4g} rad is outside its limits [{lo[j]:.4g}, {hi[j]:.4g}] rad"
        )
    config[JOINTS] = np.clip(joints, lo, hi)
    origin = config[POSITION].copy()
    config, contacts = push_out(world, config, max_correction)
    shift = float(np.linalg.norm(config[POSITION] - origin))
    if contacts or shift > max_correction:
        unmoved = config.copy()
        unmoved[POSITION] = origin
        worst = max((c.depth for c in world.penetrations(unmoved)), default=0.0)
        raise StartInCollisionError(
            f"start configuration penetrates the obstacles by {worst:.4g} m; freeing it needs more than "
            f"max_start_correction = {max_correction:g} m (more than a simulation's contact explains)"
        )
    return config, shift


def push_out(world: World, config: np.ndarray, max_move: float) -> tuple[np.ndarray, list]:
    """Translate a configuration's base out of the obstacles: while some contact is deeper than
    the collision tolerance, push along the deepest contact's normal until it is half the
    tolerance deep, moving at most about `max_move` m in all. Returns the moved configuration and
    the contacts still deeper than the tolerance (empty: freed)."""
    config = np.array(config, dtype=float)
    origin = config[POSITION].copy()
    target = 0.5 * world.tolerance
    contacts = world.penetrations(config)
    for _ in range(200):
        if not contacts or np.linalg.norm(config[POSITION] - origin) > max_move:
            break
        deepest = max(contacts, key=lambda c: c.depth)
        config[POSITION] += deepest.normal * (deepest.depth - target)
        contacts = world.penetrations(config)
    return config, contacts


def build_problem(
    world: World,
    start: np.ndarray,
    resolution: float = 0.005,
    max_correction: float = 0.02,
) -> EscapeProblem:
    """The escape problem for start configuration `start` in `world` (obstacles already placed)."""
    start, shift = resolve_start(world, start, max_correction)
    lo, hi = world.obstacle_aabb()
    if world.obstacles:
        center = 0.5 * (lo + hi)
        radius = 0.5 * float(np.linalg.norm(hi - lo))
    else:
        center, radius = start[POSITION].copy(), 0.0
    clear = radius + world.object_radius()
    margin = 0.1 * clear + 0.01
    goal = center - np.array([0.0, 0.0, clear])
    reach = start[POSITION]
    lower = np.minimum(center - clear - margin, reach - margin)
    upper = np.maximum(center + clear + margin, reach + margin)
    energy = world.energy
    return EscapeProblem(
        world=world,
        start=start,
        start_shift=shift,
        start_energy=float(energy.total(start[None])[0]),
        lower=lower,
        upper=upper,
        ball_center=center,
        ball_radius=clear,
        goal_position=goal,
        goal_radius=0.02 * clear + 1e-3,
        resolution=resolution,
        energy_epsilon=ZERO_LIFT * energy.chain.total_mass * energy.gravity,
    )


def goal_configuration(problem: EscapeProblem, quaternion: np.ndarray) -> np.ndarray:
    """A configuration in the goal region: base at the goal point, given orientation, α = 0."""
    return np.concatenate([problem.goal_position, quaternion, np.zeros(problem.world.chain.dof_count)])
