"""OMPL's SE(3) × Rⁿ state space for an escape problem, and state ⇄ array conversion.

A rigid object plans in SE(3); an articulated one in the compound SE(3) × Rⁿ with the joint
bounds. `EscapeSpace.read` / `write` convert between OMPL states and configuration arrays
(see `softfix_cli.physics.configuration`); `read_height` reads just the base height, the cheapest
thing a callback can ask for. The space is the SE(3) × Rⁿ side of the planning seam
(`kinds.Space`): its interpolation, segment counts, embedding, metric, motion bounds, peak
descent's perturbation and goal region are those of `physics.configuration`, `neighbours`,
`kinematics.Reach` and `goal`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from ompl import base as ob

from ..physics import configuration
from ..physics.configuration import JOINTS, POSITION, QUATERNION, quat_from_axis_angle, quat_multiply
from .goal import EscapeGoal
from .neighbours import embed
from .problem import EscapeProblem


def real_vector_bounds(lower: np.ndarray, upper: np.ndarray) -> ob.RealVectorBounds:
    """OMPL's RealVectorBounds with coordinate i in [lower[i], upper[i]] (m or rad)."""
    bounds = ob.RealVectorBounds(len(lower))
    for i, (low, high) in enumerate(zip(lower, upper, strict=True)):
        bounds.setLow(i, float(low))
        bounds.setHigh(i, float(high))
    return bounds


class EscapeSpace:
    """The state space, its SpaceInformation, and fast accessors for states."""

    def __init__(self, problem: EscapeProblem) -> None:
        self.problem = problem
        self.dof = problem.world.chain.dof_count
        self.dimension = 6 + self.dof
        se3 = ob.SE3StateSpace()
        se3.setBounds(real_vector_bounds(problem.lower, problem.upper))
        if self.dof:
            joints = ob.RealVectorStateSpace(self.dof)
            joints.setBounds(real_vector_bounds(problem.joint_lower, problem.joint_upper))
            self.space = ob.CompoundStateSpace()
            self.space.addSubspace(se3, 1.0)
            self.space.addSubspace(joints, 1.0)
        else:
            self.space = se3
        # (OMPL's states are untyped: the SE(3) part of a state)
        self._se3: Callable[[Any], Any] = (lambda s: s[0]) if self.dof else (lambda s: s)
        self.resolution = problem.resolution
        # The longest valid segment (m, rad, rad) of the position, rotation and joint parts: OMPL
        # checks each part of a compound space at the resolution × that part's own extent.
        f = problem.resolution
        joints = float(np.linalg.norm(problem.joint_upper - problem.joint_lower)) if self.dof else 1.0
        self.steps = (f * float(np.linalg.norm(problem.upper - problem.lower)), f * math.pi / 2, f * joints)
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityCheckingResolution(problem.resolution)
        self._reach_terms: tuple[float, list[float]] | None = None  # (`reach_segment_count`'s)

    def check_with(self, checker: Callable[[ob.State], bool]) -> None:
        """Give the run's SpaceInformation `si` its validity checker, and set it up."""
        self.si.setStateValidityChecker(checker)
        self.si.setup()

    def information(self, checker: Callable[[ob.State], bool]) -> ob.SpaceInformation:
        """Another SpaceInformation on this space with its own validity checker, set up."""
        si = ob.SpaceInformation(self.space)
        si.setStateValidityCheckingResolution(self.resolution)
        si.setStateValidityChecker(checker)
        si.setup()
        return si

    def read(self, state: ob.State) -> np.ndarray:
        """The configuration array of an OMPL state."""
        base = self._se3(state)
        r = base.rotation()
        values = [base.getX(), base.getY(), base.getZ(), r.x, r.y, r.z, r.w]
        if self.dof:
            joints = state[1]
            values += [joints[i] for i in range(self.dof)]
        return np.array(values)

    def read_position(self, state: ob.State) -> tuple[float, float, float]:
        """The base position (m) of an OMPL state."""
        base = self._se3(state)
        return (base.getX(), base.getY(), base.getZ())

    def read_height(self, state: ob.State) -> float:
        """The base's z coordinate (m) of an OMPL state."""
        z: float = self._se3(state).getZ()
        return z

    def write(self, state: ob.State, config: np.ndarray) -> None:
        """Set an OMPL state to a configuration array."""
        base = self._se3(state)
        base.setXYZ(float(config[0]), float(config[1]), float(config[2]))
        r = base.rotation()
        r.x, r.y, r.z, r.w = (float(v) for v in config[3:7])
        if self.dof:
            joints = state[1]
            for i in range(self.dof):
                joints[i] = float(config[7 + i])

    def state(self, config: np.ndarray) -> ob.State:
        """A new OMPL state holding `config` (freed by the garbage collector)."""
        s = self.si.allocState()
        self.write(s, config)
        return s

    # ---- the configuration-kind operations (`kinds.Space`) ----------------------------------
    @staticmethod
    def interpolate(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The configurations at fractions t (N,) along the geodesic a → b
        (`configuration.interpolate`)."""
        return configuration.interpolate(a, b, t)

    @staticmethod
    def interpolate_path(waypoints: np.ndarray, counts: list[int] | np.ndarray) -> np.ndarray:
        """All states of a path, edge i split into counts[i] segments (`configuration.interpolate_path`)."""
        return configuration.interpolate_path(waypoints, counts)

    def segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """OMPL's number of checked segments (≥ 1) on the edge between configurations a and b,
        computed as OMPL does (`configuration.segment_count`; tested against `validSegmentCount`)
        without making OMPL states."""
        return configuration.segment_count(a, b, *self.steps)

    def reach_segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """A number of checked segments (≥ 1) on the edge a → b from the largest point displacement
        instead of OMPL's parts: `kinematics.Reach.speed` (an upper bound, m, on how far any point of
        the object moves along the edge) over the position part's longest valid segment (m), so
        that no point moves more than that between checked states — where OMPL's count spaces them
        by the base's motion and the joint distance, and a chain's tail sweeps further. Not OMPL's
        `validSegmentCount` (that is `segment_count`); an experiment for softfix's own BIT*."""
        if self._reach_terms is None:
            reach = self.problem.world.reach()
            self._reach_terms = (2.0 * reach.base, reach.joints.tolist())
        turn, joints = self._reach_terms
        ax, ay, az, aqx, aqy, aqz, aqw, *aj = a.tolist()
        bx, by, bz, bqx, bqy, bqz, bqw, *bj = b.tolist()
        move = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2)
        move += turn * math.acos(min(abs(aqx * bqx + aqy * bqy + aqz * bqz + aqw * bqw), 1.0))
        move += sum(r * abs(q - p) for r, p, q in zip(joints, aj, bj))
        return max(1, math.ceil(move / self.steps[0]))

    def check_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """The segments softfix's BIT* checks on the edge a → b: OMPL's count for a rigid object
        (`segment_count`); for an articulated one the larger of it and `reach_segment_count`, so
        that no link's point moves further between checked states than the position part's
        step. (Measured in issue 36, 85,000-state runs, seeds 100–104: the fish's mean gap to its
        reference 4.3 → 2.6 %, chain4's and chain2's lower, chain12's 1.0 → 2.0 %; see
        benchmarks/studies/issue36_checks.md.)"""
        count = self.segment_count(a, b)
        return count if self.dof == 0 else max(count, self.reach_segment_count(a, b))

    def segment_counts(self, waypoints: np.ndarray) -> np.ndarray:
        """OMPL's number of checked segments on each edge of a path of configurations."""
        return configuration.segment_counts(waypoints[:-1], waypoints[1:], *self.steps)

    @staticmethod
    def embed(configs: np.ndarray) -> np.ndarray:
        """The nearest-neighbour embedding of configurations (`neighbours.embed`)."""
        return embed(configs)

    @staticmethod
    def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """OMPL's distance between configurations (`configuration.distance`, m + rad)."""
        return configuration.distance(a, b)

    def step_bounds(self, a: np.ndarray, b: np.ndarray, n: int, steps: np.ndarray) -> np.ndarray:
        """How far (m) any point of the object moves between states `steps` apart in k / n along
        a → b (`kinematics.Reach.step_bounds`)."""
        return self.problem.world.reach().step_bounds(a, b, n, steps)

    def speed(self, a: np.ndarray, b: np.ndarray) -> float:
        """How far (m) any point moves per unit of t along a → b (`kinematics.Reach.speed`)."""
        return self.problem.world.reach().speed(a, b)

    def perturb(self, config: np.ndarray, step: float, rng: np.random.Generator) -> np.ndarray:
        """A random configuration about `step` (m + rad) away from `config`, inside the bounds:
        the base moved by a Gaussian step, turned about a random axis by a Gaussian angle, the
        joints moved by a Gaussian step clipped to their limits."""
        p = self.problem
        out = config.copy()
        out[POSITION] = np.clip(config[POSITION] + rng.normal(0.0, step / math.sqrt(3), 3), p.lower, p.upper)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        turn = quat_from_axis_angle(axis, rng.normal(0.0, step))
        q = quat_multiply(turn, config[QUATERNION])
        out[QUATERNION] = q / np.linalg.norm(q)
        joints = out[JOINTS]
        if joints.size:
            out[JOINTS] = np.clip(
                joints + rng.normal(0.0, step / math.sqrt(joints.size), joints.size),
                p.joint_lower,
                p.joint_upper,
            )
        return out

    def goal(self, si: ob.SpaceInformation) -> ob.GoalSampleableRegion:
        """The goal region (base outside the reach box, `goal.EscapeGoal`) on `si`."""
        return EscapeGoal(self.problem, self, si)

    def ompl_segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """OMPL's own count for the edge a → b (what `segment_count` reproduces)."""
        return max(1, int(self.space.validSegmentCount(self.state(a), self.state(b))))
