"""The paper's baseline: RRT restricted to shrinking energy sublevel sets.

Round i runs OMPL's RRT inside U(ξ_s, uᵢ) = {E < E(ξ_s) + uᵢ} (collision-free), in the same
search bounds as every planner; a path found there has peak energy V(pᵢ) and sets
u_{i+1} = V(pᵢ) − E(ξ_s) (or the lower bound kept after peak descent), shrunk by a hair so the
next round must do strictly better. The loop ends when u ≈ 0 or when a round finds nothing before
the budget ends.
"""

from __future__ import annotations

import math

from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .planner import Incumbent, Propose

SHRINK = 1e-3
# RRT's default step (0.2 × the space's extent, about 1 m + rad here) is too long for the narrow
# passages of a threaded ring: on the ring-on-peg validation scene 20 s runs ended 9 % above the
# truth with it and 0.2–1.8 % above with steps of 0.1–0.3 (2 seeds each). 5 % of the extent is
# about 0.25 there.
RANGE_FRACTION = 0.05


class IncrementalRRT:
    """Successive RRT searches in ever smaller sublevel sets."""

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, incumbent: Incumbent) -> None:
        e_start = ctx.problem.start_energy
        epsilon = ctx.problem.energy_epsilon
        u = incumbent.bound
        while budget.remaining() > 0 and u > epsilon:
            si, goal = ctx.sublevel(e_start + u * (1.0 - SHRINK) if math.isfinite(u) else math.inf)
            pdef = ctx.problem_definition(si, goal)
            planner = og.RRT(si)
            planner.setRange(RANGE_FRACTION * si.getMaximumExtent())
            planner.setProblemDefinition(pdef)
            planner.setup()
            planner.solve(budget.condition())
            path = ctx.solution_path(pdef)
            if path is None:
                break
            u = propose(path).bound
