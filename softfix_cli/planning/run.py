"""One planner run on one frame: seed, trivial escape probe, then the planner, within a budget."""

from __future__ import annotations

from collections.abc import Callable

from ompl import util as ou

from .bitstar import run_bitstar
from .clock import Budget
from .context import PlanningContext
from .incremental import run_incremental
from .probe import trivial_escape
from .problem import EscapeProblem
from .result import RunResult

ou.setLogLevel(ou.LOG_NONE)

PLANNER_RUNNERS: dict[str, Callable[[PlanningContext, RunResult, Budget], None]] = {
    "bitstar": run_bitstar,
    "incremental": run_incremental,
}


def run_planner(
    problem: EscapeProblem,
    planner: str,
    seed: int,
    time_limit: float,
    probe: bool = True,
) -> RunResult:
    """Estimate an escape-energy upper bound for `problem` with `planner` ('bitstar' or
    'incremental') in at most `time_limit` s.

    OMPL's generator is reseeded with `seed` (≥ 1) first, so a run is reproducible when it is
    stopped by the same number of iterations. With `probe`, the trivial escapes are tried first
    and their bound starts the trace; a bound of ≈ 0 is exact and ends the run there.
    """
    if planner not in PLANNER_RUNNERS:
        raise ValueError(f"unknown planner '{planner}' (choose from {', '.join(PLANNER_RUNNERS)})")
    ou.RNG.setSeed(max(int(seed), 1))
    budget = Budget(time_limit)
    ctx = PlanningContext.build(problem)
    result = RunResult(planner=planner, seed=seed, start_energy=problem.start_energy)
    if probe:
        bound, path, critical = trivial_escape(ctx)
        result.probe_energy = bound
        if path is not None:
            result.accept_path(budget.elapsed(), bound, path, critical)
    if result.escape_energy > problem.energy_epsilon:
        PLANNER_RUNNERS[planner](ctx, result, budget)
    result.time_used = budget.elapsed()
    result.iterations = budget.iterations
    result.validity_checks = ctx.checker.calls
    return result
