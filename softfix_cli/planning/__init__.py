"""Escape-energy planning: OMPL adapters (space, validity, goal, objective) and the planners.

`run.run_planner(problem, planner, seed, time_limit)` is the single entry point; it takes an
escape problem — an `EscapeProblem` (`problem.build_problem`) for a rigid or articulated object,
a `BandProblem` (`band_problem.build_band_problem`) for a band: both `kinds.Problem` — and
returns a `RunResult` (`result`). The planner
registry (`planners`) and the escape table's statistics (`escape`) live here too; importing them
imports no OMPL (this file imports nothing). Only this package imports OMPL.
"""
