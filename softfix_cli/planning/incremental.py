"""The paper's baseline: RRT restricted to shrinking energy sublevel sets.

Round i runs RRT inside U(ξ_s, uᵢ) = {E < E(ξ_s) + uᵢ} (collision-free); a path found there has
peak energy V(pᵢ) and sets u_{i+1} = V(pᵢ) − E(ξ_s), shrunk by a hair so the next round must do
strictly better. The loop ends when u ≈ 0 or when a round finds nothing before the budget ends.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .result import RunResult

SHRINK = 1e-3
# RRT's default step (0.2 × the space's extent, about 1 m + rad here) is too long for the narrow
# passages of a threaded ring: on the ring-on-peg validation scene 20 s runs ended 9 % above the
# truth with it and 0.2–1.8 % above with steps of 0.1–0.3 (2 seeds each). 5 % of the extent is
# about 0.25 there.
RANGE_FRACTION = 0.05


def run_incremental(
    ctx: PlanningContext, result: RunResult, budget: Budget, found: Callable[[np.ndarray], None]
) -> None:
    """Improve `result` by successive RRT searches in ever smaller sublevel sets; each path
    found goes to `found`, which sets the next round's level through `result`."""
    e_start = ctx.problem.start_energy
    epsilon = ctx.problem.energy_epsilon
    try:
        while budget.remaining() > 0 and result.escape_energy > epsilon:
            u = result.escape_energy
            ctx.checker.ceiling = e_start + u * (1.0 - SHRINK) if math.isfinite(u) else math.inf
            pdef = ctx.problem_definition(with_objective=False)
            planner = og.RRT(ctx.space.si)
            planner.setRange(RANGE_FRACTION * ctx.space.si.getMaximumExtent())
            planner.setProblemDefinition(pdef)
            planner.setup()
            planner.solve(budget.condition())
            path = ctx.solution_path(pdef)
            if path is None:
                break
            found(path)
    finally:
        ctx.checker.ceiling = math.inf
