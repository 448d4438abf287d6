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

`EscapeProblem` is the SE(3) × Rⁿ side of the planning seam (`kinds.Problem`): its goal
distances, collision check, push-out and trivial escape paths are the ones every planner asks for
(its state space and sampler: `dispatch`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from ..physics.configuration import POSITION
from ..physics.start import push_out, resolve_start
from ..physics.world import Contact, World

#: Energy below which a bound counts as zero: lifting the object by 0.1 mm (J per kg·m/s²·m).
ZERO_LIFT = 1e-4


class FrameProblem:
    """What every kind's escape problem (`EscapeProblem`, `band_problem.BandProblem`) does alike:
    put its frame's `obstacles` back into its `world` (`place`), and tell whether a configuration
    is in the goal region from its `goal_distance` (m, 0 there)."""

    world: Any
    obstacles: list[np.ndarray] | None

    def goal_distance(self, config: np.ndarray) -> float:
        raise NotImplementedError

    def place(self) -> None:
        """Put the frame's obstacles where they were (the world is shared by a process's runs)."""
        if self.obstacles is not None:
            self.world.set_obstacles(self.obstacles)

    def in_goal(self, config: np.ndarray) -> bool:
        """True when the configuration is in the goal region (its goal distance is 0)."""
        return self.goal_distance(config) == 0.0


WorldT = TypeVar("WorldT")


def frame_start(
    world: WorldT,
    start: np.ndarray,
    escaped: bool,
    resolve: Callable[[WorldT, np.ndarray, float], tuple[np.ndarray, float]],
    max_correction: float,
) -> tuple[np.ndarray, float]:
    """A problem's start (m, rad) and how far (m) it was moved: `start` unmoved when it is
    `escaped` already (out of the obstacles' reach: nothing to push it out of, and no need to ask
    PyBullet about a body that may be placed absurdly far away), else `resolve(world, start,
    max_correction)` (`physics.start.resolve_start`, `band_problem.resolve_band_start`)."""
    if escaped:
        return np.array(start, dtype=float), 0.0
    return resolve(world, start, max_correction)


@dataclass
class EscapeProblem(FrameProblem):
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

    # ---- the configuration-kind operations (`kinds.Problem`) --------------------------------
    def goal_distance(self, config: np.ndarray | Sequence[float]) -> float:
        """How deep (m) the base of `config` is inside the reach box (0: in the goal region)."""
        return goal_distance(self.reach_lower, self.reach_upper, config)

    def goal_distances(self, configs: np.ndarray) -> np.ndarray:
        """`goal_distance` of each of configs (N, 7 + nj), m."""
        return goal_distances(self.reach_lower, self.reach_upper, configs)

    def collides(self, config: np.ndarray, tolerance: float | None = None) -> bool:
        """Whether ξ penetrates an obstacle or the object itself deeper than the tolerance (m; the
        world's own unless given): `World.in_collision`."""
        return self.world.in_collision(config, tolerance)

    def push_out(self, config: np.ndarray, max_move: float) -> tuple[np.ndarray, list[Contact]]:
        """ξ with its base translated out of the obstacles (`start.push_out`), and the contacts
        still deeper than the tolerance."""
        return push_out(self.world, config, max_move)

    def room_above(self) -> float:
        """How far (m) the base can be lifted from the start inside the search bounds."""
        return float(self.upper[2] - self.start[2])

    def probe_paths(self, lift: float = 0.0) -> list[np.ndarray]:
        """The trivial escape paths (`probe`) after lifting by `lift` m, as waypoint arrays: from
        the start horizontally in `PROBE_DIRECTIONS` directions until the base is outside the reach
        box's footprint (up, across and down again with a lift), or (unlifted) straight down
        under the box; only those inside the search bounds."""
        start = self.start
        raised = start.copy()
        raised[2] += lift
        lo, hi = self.reach_lower[:2], self.reach_upper[:2]
        paths = []
        for k in range(PROBE_DIRECTIONS):
            angle = 2 * math.pi * k / PROBE_DIRECTIONS
            d = np.array([math.cos(angle), math.sin(angle)])
            # Smallest t >= 0 that takes the base out of the box's footprint along d.
            with np.errstate(divide="ignore", invalid="ignore"):
                exits = np.where(d > 0, (hi - start[:2]) / d, np.where(d < 0, (lo - start[:2]) / d, np.inf))
            side = start.copy()
            side[:2] = start[:2] + (max(float(np.min(exits)), 0.0) + PROBE_BEYOND) * d
            if lift > 0:  # up, across at the lifted height, and down again outside the footprint
                over = side.copy()
                over[2] = raised[2]
                paths.append(np.array([start, raised, over, side]))
            else:
                paths.append(np.array([start, side]))
        if lift == 0:
            below = start.copy()
            below[2] = self.reach_lower[2] - PROBE_BEYOND
            paths.append(np.array([start, below]))
        return [w for w in paths if np.all(w[:, :3] >= self.lower) and np.all(w[:, :3] <= self.upper)]


#: The horizontal directions a trivial escape is tried in (`EscapeProblem.probe_paths`).
PROBE_DIRECTIONS = 8
#: How far (m) past the goal region's boundary a probe path ends, so its end is surely in the goal.
PROBE_BEYOND = 1e-4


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
    return problem.in_goal(config)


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
    escaped = goal_distance(reach_lower, reach_upper, start) == 0.0
    start, shift = frame_start(world, start, escaped, resolve_start, max_correction)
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
