"""The escape problem of one frame: start, goal region and search bounds, without OMPL.

The **goal region** is every configuration from which the object leaves without raising its
energy. The object can touch an obstacle only while its base is inside the *reach box*: the
obstacles' axis-aligned bounds inflated on every side by the object's reach (the farthest any of
its points gets from its base centre of mass, over its joint range). From a base position
outside that box the object moves horizontally away from the box — above it, beside it or below
it nothing can be in the way, and the energy stays what it is — and then falls as far as it
likes. So the goal region is {ξ : base outside the reach box}, any orientation, any joint
angles; a start already there has escape energy exactly 0 (an object falling past the
obstacles, or far away from them).

The planners' goal samples are states just under the reach box (its lowest point, like the
paper's bottom of the ball B), any orientation, α = 0. The search bounds are the bounding box of
the ball B around the obstacles inflated by the reach (plus a margin), grown to hold the start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..configuration import POSITION
from ..start import resolve_start
from ..world import World

#: Energy below which a bound counts as zero: lifting the object by 0.1 mm (J per kg·m/s²·m).
ZERO_LIFT = 1e-4


@dataclass
class EscapeProblem:
    """Everything a planner run needs about one frame.

    `start` is the (resolved) start configuration, `start_shift` the distance (m) it was moved to
    clear penetrations, `start_energy` E(ξ_s) in J. `reach_lower`/`reach_upper` (m) are the
    corners of the reach box (the goal region is outside it; an empty box when there are no
    obstacles); `goal_position` (m) is where goal states are sampled. `lower`/`upper` bound the
    base position (m); `ball_center`/`ball_radius` (m) are the inflated ball B. `resolution` is
    the edge-checking resolution as a fraction of the space's extent; `energy_epsilon` (J) the
    bound treated as zero.
    """

    world: World
    start: np.ndarray
    start_shift: float
    start_energy: float
    lower: np.ndarray
    upper: np.ndarray
    ball_center: np.ndarray
    ball_radius: float
    reach_lower: np.ndarray
    reach_upper: np.ndarray
    goal_position: np.ndarray
    resolution: float
    energy_epsilon: float

    @property
    def joint_lower(self) -> np.ndarray:
        return self.world.chain.lower

    @property
    def joint_upper(self) -> np.ndarray:
        return self.world.chain.upper


def goal_distance(reach_lower: np.ndarray, reach_upper: np.ndarray, config: np.ndarray) -> float:
    """How far (m) the base of `config` is inside the reach box: 0 when it is in the goal region,
    else the distance to the box's nearest face."""
    position = np.asarray(config[POSITION], dtype=float)
    inside = np.minimum(position - reach_lower, reach_upper - position)
    return max(float(np.min(inside)), 0.0)


def in_goal(problem: EscapeProblem, config: np.ndarray) -> bool:
    """True when ξ is in the goal region (its base outside the reach box)."""
    return goal_distance(problem.reach_lower, problem.reach_upper, config) == 0.0


def reach_box(world: World) -> tuple[np.ndarray, np.ndarray]:
    """The reach box's corners (m): the obstacles' bounds inflated by the object's reach; an empty
    box (lower > upper) when there are no obstacles."""
    if not world.obstacles:
        return np.full(3, np.inf), np.full(3, -np.inf)
    lo, hi = world.obstacle_aabb()
    reach = world.object_radius()
    return lo - reach, hi + reach


def build_problem(
    world: World,
    start: np.ndarray,
    resolution: float = 0.005,
    max_correction: float = 0.02,
) -> EscapeProblem:
    """The escape problem for start configuration `start` in `world` (obstacles already placed)."""
    reach_lower, reach_upper = reach_box(world)
    if goal_distance(reach_lower, reach_upper, start) == 0.0:
        # Out of the obstacles' reach: nothing to push it out of (and no need to ask PyBullet
        # about a body that may be placed absurdly far away).
        start, shift = np.array(start, dtype=float), 0.0
    else:
        start, shift = resolve_start(world, start, max_correction)
    if world.obstacles:
        lo, hi = world.obstacle_aabb()
        center = 0.5 * (lo + hi)
        radius = 0.5 * float(np.linalg.norm(hi - lo))
        goal = np.array([center[0], center[1], reach_lower[2] - 0.01 * (reach_upper[2] - reach_lower[2])])
    else:
        center, radius, goal = start[POSITION].copy(), 0.0, start[POSITION].copy()
    clear = radius + world.object_radius()
    margin = 0.1 * clear + 0.01
    reach = start[POSITION]
    lower = np.minimum(np.minimum(center - clear - margin, reach - margin), goal - margin)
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
        reach_lower=reach_lower,
        reach_upper=reach_upper,
        goal_position=goal,
        resolution=resolution,
        energy_epsilon=ZERO_LIFT * energy.chain.total_mass * energy.gravity,
    )


def goal_configuration(problem: EscapeProblem, quaternion: np.ndarray) -> np.ndarray:
    """A goal state: base at the goal point under the reach box, given orientation, α = 0."""
    return np.concatenate([problem.goal_position, quaternion, np.zeros(problem.world.chain.dof_count)])
