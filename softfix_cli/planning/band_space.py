"""OMPL's state space for a band, R³ᴺ, and the band side of the planning seam (`kinds.Space`).

A band's state is its N free control points, x ∈ R³ᴺ (m), each coordinate bounded by the
problem's bounds (`band_problem`). Edges are straight lines in R³ᴺ: every point of the band moves
on a straight line at a constant speed, and every point of a segment (a convex combination of
its two vertices) moves no further than the vertex that moves most — `BandModel.largest_move`.
So an edge is checked at n = ⌈largest move / (resolution × the bounds' diagonal)⌉ segments: a
check's step bounds every point's motion by the resolution times the box, as a rigid object's
position step does. OMPL's own count (the Euclidean length in R³ᴺ over the longest valid
segment) is not that, so every SpaceInformation of this space gets a motion validator of ours
(`BandMotionValidator`): OMPL's planners check an edge at the same states softfix's BIT* and
the objective evaluate. Nearest neighbours are Euclidean in R³ᴺ itself. The band's energy is not
affine along an edge (its springs), so the objective evaluates an edge at its checked states.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from ompl import base as ob

from ..physics import configuration
from .band_problem import BandProblem
from .goal import GOAL_SAMPLES, SeededGoal
from .space import real_vector_bounds
from .validity import ValidityChecker, check_order

#: Share of peak descent's detours that step down the energy's gradient (the rest: Gaussian).
GRADIENT_SHARE = 0.5


def straight(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The states (N, d) at fractions t (N,) along the straight edge a → b, its ends exact."""
    t = np.asarray(t, dtype=float)[:, None]
    out: np.ndarray = a[None, :] + t * (b - a)[None, :]
    out[t[:, 0] == 0.0] = a
    out[t[:, 0] == 1.0] = b
    return out


class BandSpace:
    """The band's RealVectorStateSpace(3N), its SpaceInformation, and the seam's operations."""

    def __init__(self, problem: BandProblem) -> None:
        self.problem = problem
        self.model = problem.model
        self.dimension = self.model.dimension
        self.space = ob.RealVectorStateSpace(self.dimension)
        n = self.model.point_count
        self.space.setBounds(real_vector_bounds(np.tile(problem.lower, n), np.tile(problem.upper, n)))
        self.resolution = problem.resolution
        #: The longest a checking segment lets any point of the band move (m).
        self.step = problem.resolution * float(np.linalg.norm(problem.upper - problem.lower))
        self.si = ob.SpaceInformation(self.space)
        self.si.setStateValidityCheckingResolution(problem.resolution)
        self._validators: list[BandMotionValidator] = []  # (kept alive while OMPL holds them)

    # ---- OMPL ----------------------------------------------------------------------------------
    def check_with(self, checker: ValidityChecker) -> None:
        """Give `si` the run's validity checker and this space's motion validator; set it up."""
        self._equip(self.si, checker)

    def information(self, checker: ValidityChecker) -> ob.SpaceInformation:
        """Another SpaceInformation on this space with its own validity checker, set up."""
        si = ob.SpaceInformation(self.space)
        si.setStateValidityCheckingResolution(self.resolution)
        self._equip(si, checker)
        return si

    def _equip(self, si: ob.SpaceInformation, checker: ValidityChecker) -> None:
        si.setStateValidityChecker(checker)
        validator = BandMotionValidator(si, self, checker)
        self._validators.append(validator)
        si.setMotionValidator(validator)
        si.setup()

    def read(self, state: ob.State) -> np.ndarray:
        """The configuration (3N,) m of an OMPL state."""
        return np.array([state[i] for i in range(self.dimension)])

    def write(self, state: ob.State, config: np.ndarray) -> None:
        """Set an OMPL state to a configuration."""
        for i, value in enumerate(np.asarray(config, dtype=float).tolist()):
            state[i] = value

    def state(self, config: np.ndarray) -> ob.State:
        """A new OMPL state holding `config` (freed by the garbage collector)."""
        s = self.si.allocState()
        self.write(s, config)
        return s

    # ---- the configuration-kind operations (`kinds.Space`) ----------------------------------
    @staticmethod
    def interpolate(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The states at fractions t along the straight edge a → b (`straight`)."""
        return straight(a, b, t)

    @staticmethod
    def interpolate_path(waypoints: np.ndarray, counts: list[int] | np.ndarray) -> np.ndarray:
        """All states of a path of straight edges, edge i split into counts[i] segments."""
        return configuration.interpolate_path(waypoints, counts, along=straight)

    def segment_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """The checking segments (≥ 1) of the edge a → b: its largest point move over `step`."""
        return max(1, math.ceil(float(self.model.largest_move(a, b)) / self.step))

    def check_count(self, a: np.ndarray, b: np.ndarray) -> int:
        """The segments BIT* checks on the edge a → b: `segment_count` (already by the largest
        point move)."""
        return self.segment_count(a, b)

    def segment_counts(self, waypoints: np.ndarray) -> np.ndarray:
        """`segment_count` of each edge of a path (K, 3N)."""
        moves = self.model.largest_move(waypoints[:-1], waypoints[1:])
        counts: np.ndarray = np.maximum(np.ceil(moves / self.step), 1).astype(int)
        return counts

    @staticmethod
    def embed(configs: np.ndarray) -> np.ndarray:
        """R³ᴺ is its own embedding: the configurations (B, 3N), as floats."""
        embedded: np.ndarray = np.array(np.atleast_2d(configs), dtype=float)
        return embedded

    @staticmethod
    def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """OMPL's distance in R³ᴺ (Euclidean, m), batched."""
        d: np.ndarray = np.linalg.norm(np.asarray(b) - np.asarray(a), axis=-1)
        return d

    def step_bounds(self, a: np.ndarray, b: np.ndarray, n: int, steps: np.ndarray) -> np.ndarray:
        """How far (m) any point of the band moves between states `steps` apart in k / n along
        a → b: exactly that share of its largest point move (every point moves linearly)."""
        bounds: np.ndarray = float(self.model.largest_move(a, b)) * np.asarray(steps, dtype=float) / n
        return bounds

    def speed(self, a: np.ndarray, b: np.ndarray) -> float:
        """How far (m) any point of the band moves per unit of t along a → b."""
        return float(self.model.largest_move(a, b))

    def perturb(self, config: np.ndarray, step: float, rng: np.random.Generator) -> np.ndarray:
        """A random band state about `step` m from `config` (peak descent's detours), inside the
        bounds: for a `GRADIENT_SHARE` a step down the energy's gradient (its points moved so
        that the one moving most moves `step`: a stretched band contracts, a heavy one sinks),
        with a tenth of that as Gaussian noise; otherwise every point moved by a Gaussian step."""
        p = self.problem
        n = self.model.point_count
        if rng.random() < GRADIENT_SHARE:
            gradient = self.model.gradient(config)[0]
            largest = float(np.max(np.linalg.norm(gradient.reshape(n, 3), axis=1)))
            down = -gradient * (step / largest) if largest > 0 else np.zeros_like(config)
            moved = config + down + rng.normal(0.0, 0.1 * step / math.sqrt(3), config.shape)
        else:
            moved = config + rng.normal(0.0, step / math.sqrt(3), config.shape)
        out: np.ndarray = np.clip(moved.reshape(n, 3), p.lower, p.upper).reshape(-1)
        return out

    def goal(self, si: ob.SpaceInformation) -> BandGoal:
        """The goal region (clear of the obstacles' box beyond a face: `band_problem`) on `si`."""
        return BandGoal(self.problem, self, si)


class BandMotionValidator(ob.MotionValidator):  # type: ignore[misc]  # (OMPL is untyped: Any)
    """OMPL's edge check for a band: the end state, then the `BandSpace.segment_count` − 1
    states between in bisection order (`validity.check_order`), as OMPL's discrete validator
    checks — but at the band's own segment count."""

    def __init__(self, si: ob.SpaceInformation, space: BandSpace, checker: ValidityChecker) -> None:
        super().__init__(si)
        self.space = space
        self.checker = checker

    def checkMotion(self, s1: Any, s2: Any) -> bool:  # noqa: N802 (OMPL's name)
        a, b = self.space.read(s1), self.space.read(s2)
        if not self.checker.valid(b):
            return False
        n = self.space.segment_count(a, b)
        if n > 1:
            for state in straight(a, b, check_order(n) / n):
                if not self.checker.valid(state):
                    return False
        return True


class BandGoal(SeededGoal):
    """The band's goal region as an OMPL sampleable goal: distance `BandProblem.goal_distance`
    (m, 0 in the goal); goal samples the problem's goal configurations (the start relaxed and
    moved beyond a face: `band_problem.goal_configuration`), drawn with OMPL's seeded generator."""

    problem: BandProblem
    space: BandSpace

    def distanceGoal(self, state: Any) -> float:  # noqa: N802 (OMPL's name)
        return self.problem.goal_distance(self.space.read(state))

    def sampleGoal(self, state: Any) -> None:  # noqa: N802
        goals = self.problem.goals
        self.space.write(state, goals[self.rng.uniformInt(0, len(goals) - 1)])

    def maxSampleCount(self) -> int:  # noqa: N802
        return min(GOAL_SAMPLES, len(self.problem.goals))
