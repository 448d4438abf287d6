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

    def evaluate(self, states: list[ob.State]) -> tuple[float, np.ndarray, np.ndarray]:
        """Escape bound (J, ≥ 0), waypoints and critical configuration of a path of OMPL states."""
        waypoints = np.array([self.space.read(s) for s in states])
        peak, critical = peak_along_path(
            self.problem.world.energy, waypoints, self.space.segment_counts(states)
        )
        return max(peak - self.problem.start_energy, 0.0), waypoints, critical

    def solution_states(self, pdef: ob.ProblemDefinition) -> list[ob.State] | None:
        """The states of the exact solution path in `pdef`, or None."""
        if not pdef.hasExactSolution():
            return None
        path = pdef.getSolutionPath()
        return [path.getState(i) for i in range(path.getStateCount())]
