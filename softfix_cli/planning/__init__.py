"""Escape-energy planning: OMPL adapters (space, validity, goal, objective) and the planners.

`run.run_planner(problem, planner, seed, time_limit)` is the single entry point; it takes an
`EscapeProblem` (`problem.build_problem`) and returns a `RunResult` (`result`). The planner
registry (`planners`) and the escape table's statistics (`escape`) live here too; importing them
imports no OMPL (this file imports nothing). Only this package imports OMPL.
"""
