"""OMPL's BIT* under the max-energy path cost (`objective.MaxEnergyObjective`), for comparison.

OMPL 2.0.1's Python bindings cannot hand BIT* a sampler, so it samples uniformly in the whole
search box and rejects by its heuristic; `softfix_cli.planning.bitstar` is softfix's own BIT*
that samples the informed set directly. Selectable as `--planner bitstar-ompl`.
"""

from __future__ import annotations

import math

from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .planner import Incumbent, Propose

SAMPLES_PER_BATCH = 1000
REWIRE_FACTOR = 1.2
# BIT*'s pruning removes samples one by one from its GNAT nearest-neighbour structure, which
# rebuilds itself on removals: measured here, a single prune stalled a run for 5–120 s past
# its budget. Without pruning BIT* keeps to the budget and converged lower on the ring-hook.
PRUNING = False


class OmplBITstar:
    """OMPL's BIT*; every solution it improves to is proposed as soon as BIT* has it."""

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, incumbent: Incumbent) -> None:
        pdef = ctx.problem_definition(with_objective=True)
        planner = og.BITstar(ctx.space.si)
        planner.setSamplesPerBatch(SAMPLES_PER_BATCH)
        planner.setRewireFactor(REWIRE_FACTOR)
        planner.setPruning(PRUNING)
        planner.setConsiderApproximateSolutions(False)
        planner.setProblemDefinition(pdef)
        planner.setup()
        # BIT* publishes its solution to the problem definition only when `solve` returns, so each
        # solve stops as soon as the best cost improves; the next solve resumes the same search.
        best_cost = planner.bestCost
        seen = math.inf
        while budget.remaining() > 0:

            def improved(seen: float = seen) -> bool:
                cost: float = best_cost().value()
                return cost < seen

            planner.solve(budget.condition(stop_when=improved))
            path = ctx.solution_path(pdef)
            if path is None or best_cost().value() >= seen:
                break
            seen = best_cost().value()
            propose(path)
