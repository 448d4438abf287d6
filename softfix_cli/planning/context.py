"""The OMPL objects of one planner run, built fresh per run and dropped when it ends."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ompl import base as ob

from ..energy import peak_along_path
from .goal import EscapeGoal
from .objective import MaxEnergyObjective
from .problem import EscapeProblem
from .space import EscapeSpace
from .validity import ValidityChecker


@dataclass
class PlanningContext:
    """Space, validity checker, goal region, objective and start state for one run."""

    problem: EscapeProblem
    space: EscapeSpace
    checker: ValidityChecker
    goal: EscapeGoal
    objective: MaxEnergyObjective
    start: ob.State

    @staticmethod
    def build(problem: EscapeProblem) -> PlanningContext:
        space = EscapeSpace(problem)
        energy = problem.world.energy
        checker = ValidityChecker(problem.world, space, energy)
        space.si.setStateValidityChecker(checker)
        space.si.setup()
        return PlanningContext(
            problem=problem,
            space=space,
            checker=checker,
            goal=EscapeGoal(problem, space),
            objective=MaxEnergyObjective(space, energy, problem.start_energy),
            start=space.state(problem.start),
        )

    def problem_definition(self, with_objective: bool) -> ob.ProblemDefinition:
        """A fresh ProblemDefinition: start state, goal region and (optionally) the objective."""
        pdef = ob.ProblemDefinition(self.space.si)
        pdef.addStartState(self.start)
        pdef.setGoal(self.goal)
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
