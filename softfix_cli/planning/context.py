"""The OMPL objects of one planner run, built fresh per run and dropped when it ends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ompl import base as ob

from ..physics.energy import peak_along_path
from .goal import EscapeGoal
from .objective import MaxEnergyObjective
from .problem import EscapeProblem
from .space import EscapeSpace
from .validity import Checks, ValidityChecker


@dataclass
class PlanningContext:
    """Space, validity checker, goal region, objective and start state for one run, and the run's
    count of collision checks. Building it places the frame's obstacles in the world.
    `queried`: the world's count of collision queries when the run started (see `work`)."""

    problem: EscapeProblem
    space: EscapeSpace
    checker: ValidityChecker
    checks: Checks
    goal: EscapeGoal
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
    def build(problem: EscapeProblem) -> PlanningContext:
        problem.place()
        space = EscapeSpace(problem)
        energy = problem.world.energy
        checks = Checks()
        checker = ValidityChecker(problem.world, space, energy, checks)
        space.si.setStateValidityChecker(checker)
        space.si.setup()
        return PlanningContext(
            problem=problem,
            space=space,
            checker=checker,
            checks=checks,
            goal=EscapeGoal(problem, space, space.si),
            objective=MaxEnergyObjective(space, energy, problem.start_energy),
            start=space.state(problem.start),
            queried=problem.world.queries,
        )

    def sublevel(self, ceiling: float) -> tuple[ob.SpaceInformation, EscapeGoal]:
        """A SpaceInformation whose valid states are collision-free and below `ceiling` (J), with
        the goal region on it (the incremental baseline's round)."""
        checker = ValidityChecker(self.problem.world, self.space, self.problem.world.energy, self.checks,
                                  ceiling)  # fmt: skip
        si = self.space.information(checker)
        return si, EscapeGoal(self.problem, self.space, si)

    def problem_definition(
        self,
        si: ob.SpaceInformation | None = None,
        goal: EscapeGoal | None = None,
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
        """Escape bound (J, ≥ 0) and critical configuration of a path of configurations, its
        edges checked as OMPL checks them."""
        peak, critical = peak_along_path(
            self.problem.world.energy, waypoints, self.space.segment_counts(waypoints)
        )
        return max(peak - self.problem.start_energy, 0.0), critical

    def solution_path(self, pdef: ob.ProblemDefinition) -> np.ndarray | None:
        """The waypoints (K, 7 + nj) of the exact solution path in `pdef`, or None."""
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        return np.array([self.space.read(path.getState(i)) for i in range(path.getStateCount())])
