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

The **search bounds** are the reach box inflated by a quarter of the object's reach (so the
planners sample a shell of goal states around it), grown to hold the start: derived from the
scene alone, the region where anything can happen, and nothing a user has to tune. The OMPL
planners' goal samples are states under the reach box (the paper's bottom of the ball B), α = 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..physics.configuration import POSITION
from ..physics.start import resolve_start
from ..physics.world import World

#: Energy below which a bound counts as zero: lifting the object by 0.1 mm (J per kg·m/s²·m).
ZERO_LIFT = 1e-4


@dataclass
class EscapeProblem:
    """Everything a planner run needs about one frame.

    `start` is the (resolved) start configuration, `start_shift` the distance (m) it was moved to
    clear penetrations, `start_energy` E(ξ_s) in J. `obstacles` are the obstacles' configurations
    of the frame (None: as the scene config places them), put into the world by `place`.
    `reach_lower`/`reach_upper` (m) are the corners of the reach box (the goal region is outside
    it; an empty box when there are no obstacles); `goal_position` (m) is where OMPL's planners
    sample goal states. `lower`/`upper` bound the base position (m). `resolution` is the
    edge-checking resolution as a fraction of the space's extent; `energy_epsilon` (J) the bound
    treated as zero.
    """

    world: World
    start: np.ndarray
    start_shift: float
    start_energy: float
    obstacles: list[np.ndarray] | None
    lower: np.ndarray
    upper: np.ndarray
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

    def place(self) -> None:
        """Put the frame's obstacles where they were (the world is shared by a process's runs)."""
        if self.obstacles is not None:
            self.world.set_obstacles(self.obstacles)


def goal_distance(
    reach_lower: np.ndarray, reach_upper: np.ndarray, config: np.ndarray | Sequence[float]
) -> float:
    """How far (m) the base of `config` (a configuration, or just its base position) is inside the
    reach box: 0 when it is in the goal region, else the distance to the box's nearest face."""
    position = np.asarray(config[POSITION], dtype=float)
    inside = np.minimum(position - reach_lower, reach_upper - position)
    return max(float(np.min(inside)), 0.0)


def goal_distances(reach_lower: np.ndarray, reach_upper: np.ndarray, configs: np.ndarray) -> np.ndarray:
    """`goal_distance` of each of configs (N, 7 + nj), m."""
    position = np.asarray(configs, dtype=float)[:, POSITION]
    inside = np.minimum(position - reach_lower, reach_upper - position)
    distances: np.ndarray = np.maximum(np.min(inside, axis=1), 0.0)
    return distances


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


#: The search bounds reach this fraction of the object's reach beyond the reach box.
SEARCH_MARGIN = 0.25


def build_problem(
    world: World,
    start: np.ndarray,
    resolution: float = 0.005,
    max_correction: float = 0.02,
    obstacles: list[np.ndarray] | None = None,
) -> EscapeProblem:
    """The escape problem for start configuration `start` in `world`, with the obstacles at
    `obstacles` (None: where the world has them)."""
    if obstacles is not None:
        world.set_obstacles(obstacles)
    reach_lower, reach_upper = reach_box(world)
    if goal_distance(reach_lower, reach_upper, start) == 0.0:
        # Out of the obstacles' reach: nothing to push it out of (and no need to ask PyBullet
        # about a body that may be placed absurdly far away).
        start, shift = np.array(start, dtype=float), 0.0
    else:
        start, shift = resolve_start(world, start, max_correction)
    margin = SEARCH_MARGIN * world.object_radius() + 0.01
    position = start[POSITION]
    if world.obstacles:
        lower = np.minimum(reach_lower - margin, position - margin)
        upper = np.maximum(reach_upper + margin, position + margin)
        goal = np.array([*(0.5 * (reach_lower + reach_upper))[:2], reach_lower[2] - 0.5 * margin])
    else:
        lower, upper, goal = position - margin, position + margin, position.copy()
    energy = world.energy
    return EscapeProblem(
        world=world,
        start=start,
        start_shift=shift,
        start_energy=float(energy.total(start[None])[0]),
        obstacles=obstacles,
        lower=lower,
        upper=upper,
        reach_lower=reach_lower,
        reach_upper=reach_upper,
        goal_position=goal,
        resolution=resolution,
        energy_epsilon=ZERO_LIFT * energy.weight,
    )


def goal_configuration(problem: EscapeProblem, quaternion: np.ndarray) -> np.ndarray:
    """A goal state: base at the goal point under the reach box, given orientation, α = 0."""
    return np.concatenate([problem.goal_position, quaternion, np.zeros(problem.world.chain.dof_count)])
