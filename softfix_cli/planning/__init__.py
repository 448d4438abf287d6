"""Escape-energy planning: OMPL adapters (space, validity, goal, objective) and the planners.

`run_planner(problem, planner, seed, time_limit)` is the single entry point; it returns a
`RunResult`. Only this package imports OMPL.
"""

from .problem import EscapeProblem, build_problem
from .result import RunResult
from .run import run_planner

__all__ = ["EscapeProblem", "build_problem", "RunResult", "run_planner"]
