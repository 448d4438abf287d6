"""The BIT*-based escape-energy estimate: OMPL's BIT* under the max-energy path cost."""

from __future__ import annotations

from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .result import RunResult

SAMPLES_PER_BATCH = 1000
REWIRE_FACTOR = 1.2
# BIT*'s pruning removes samples one by one from its GNAT nearest-neighbour structure, which
# rebuilds itself on removals: measured here, a single prune stalled a run for 5–120 s past
# its budget. Without pruning BIT* keeps to the budget and converged lower on the ring-hook.
PRUNING = False


def run_bitstar(ctx: PlanningContext, result: RunResult, budget: Budget) -> None:
    """Improve `result` with BIT* until the budget ends; the best solution's cost is the bound."""
    pdef = ctx.problem_definition(with_objective=True)
    planner = og.BITstar(ctx.space.si)
    planner.setSamplesPerBatch(SAMPLES_PER_BATCH)
    planner.setRewireFactor(REWIRE_FACTOR)
    planner.setPruning(PRUNING)
    planner.setConsiderApproximateSolutions(False)
    planner.setProblemDefinition(pdef)
    planner.setup()
    best_cost = planner.bestCost

    def watch(elapsed: float) -> None:
        result.improve(elapsed, best_cost().value())

    planner.solve(budget.condition(watch))
    states = ctx.solution_states(pdef)
    if states is not None:
        bound, path, critical = ctx.evaluate(states)
        result.accept_path(budget.elapsed(), bound, path, critical)
