"""The OMPL objects of one planner run, built fresh per run and dropped when it ends.

The context is built from any kind of escape problem (`kinds.Problem`: a rigid or articulated
object's `EscapeProblem`, a band's `BandProblem`): its state space, goal region and collision
check come from the problem, so the planners, the objective and certification are the same for
every kind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob

from .dispatch import space_of
from .kinds import Problem, Space
from .objective import MaxEnergyObjective
from .validity import Checks, ValidityChecker


@dataclass
class PlanningContext:
    """Space, validity checker, goal region, objective and start state for one run, and the run's
    count of collision checks. Building it places the frame's obstacles in the world.
    `queried`: the world's count of collision queries when the run started (see `work`)."""

    problem: Problem
    space: Space
    checker: ValidityChecker
    checks: Checks
    goal: Any  # (an ob.GoalSampleableRegion of the problem's kind: `Space.goal`)
    objective: MaxEnergyObjective
    start: ob.State
    queried: int = 0

    def work(self) -> int:
        """The states this run has checked so far: every collision query (by any part of the run:
        planners, probe, peak descent, certification, warm start — `World.queries`), and every
        state a sublevel set refused by its energy alone (`Checks.above`). A run's work budget
        counts these; they follow from the seed and the scene alone, not from the machine's
        speed."""
        return self.problem.world.queries - self.queried + self.checks.above

    @staticmethod
    def build(problem: Problem) -> PlanningContext:
        problem.place()
        space = space_of(problem)
        checks = Checks()
        checker = ValidityChecker(problem, space, checks)
        space.check_with(checker)
        return PlanningContext(
            problem=problem,
            space=space,
            checker=checker,
            checks=checks,
            goal=space.goal(space.si),
            objective=MaxEnergyObjective(space, problem.world.energy, problem.start_energy),
            start=space.state(problem.start),
            queried=problem.world.queries,
        )

    def sublevel(self, ceiling: float = math.inf) -> tuple[ob.SpaceInformation, Any]:
        """A SpaceInformation whose valid states are collision-free and below `ceiling` (J), with
        the goal region on it (the incremental baseline's round)."""
        si = self.space.information(ValidityChecker(self.problem, self.space, self.checks, ceiling))
        return si, self.space.goal(si)

    def problem_definition(
        self,
        si: ob.SpaceInformation | None = None,
        goal: Any = None,
        with_objective: bool = False,
    ) -> ob.ProblemDefinition:
        """A fresh ProblemDefinition on `si` (default: the run's): start state, goal region and
        (optionally) the objective."""
        pdef = ob.ProblemDefinition(si or self.space.si)
        pdef.addStartState(self.start)
        pdef.setGoal(goal or self.goal)
        if with_objective:
            pdef.setOptimizationObjective(self.objective)
        return pdef

    def evaluate(self, waypoints: np.ndarray) -> tuple[float, np.ndarray]:
        """Escape bound (J, ≥ 0) and critical configuration of a path of configurations: V(p), the
        peak energy over its edges' checked states (each edge at its segment count, as the
        validity checker sees it), minus E(ξ_s)."""
        waypoints = np.asarray(waypoints, dtype=float)
        states = self.space.interpolate_path(waypoints, self.space.segment_counts(waypoints))
        energies = self.problem.world.energy.total(states)
        k = int(np.argmax(energies))
        return max(float(energies[k]) - self.problem.start_energy, 0.0), states[k]

    def solution_path(self, pdef: ob.ProblemDefinition) -> np.ndarray | None:
        """The waypoints (K, d) of the exact solution path in `pdef`, or None."""
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        return np.array([self.space.read(path.getState(i)) for i in range(path.getStateCount())])
