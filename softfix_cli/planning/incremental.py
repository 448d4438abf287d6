"""The paper's baseline: RRT restricted to shrinking energy sublevel sets.

Round i runs RRT inside U(ξ_s, uᵢ) = {E < E(ξ_s) + uᵢ} (collision-free); a path found there has
peak energy V(pᵢ) and sets u_{i+1} = V(pᵢ) − E(ξ_s), shrunk by a hair so the next round must do
strictly better. The loop ends when u ≈ 0 or when a round finds nothing before the budget ends.
"""

from __future__ import annotations

import math

from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .result import RunResult

SHRINK = 1e-3


def run_incremental(ctx: PlanningContext, result: RunResult, budget: Budget) -> None:
    """Improve `result` by successive RRT searches in ever smaller sublevel sets."""
    e_start = ctx.problem.start_energy
    epsilon = ctx.problem.energy_epsilon
    try:
        while budget.remaining() > 0 and result.escape_energy > epsilon:
            u = result.escape_energy
            ctx.checker.ceiling = e_start + u * (1.0 - SHRINK) if math.isfinite(u) else math.inf
            pdef = ctx.problem_definition(with_objective=False)
            planner = og.RRT(ctx.space.si)
            planner.setProblemDefinition(pdef)
            planner.setup()
            planner.solve(budget.condition())
            states = ctx.solution_states(pdef)
            if states is None:
                break
            bound, path, critical = ctx.evaluate(states)
            result.accept_path(budget.elapsed(), bound, path, critical)
    finally:
        ctx.checker.ceiling = math.inf
