"""The paper's baseline: RRT restricted to shrinking energy sublevel sets.

Round i runs OMPL's RRT inside U(ξ_s, uᵢ) = {E < E(ξ_s) + uᵢ} (collision-free), in the same
search bounds as every planner; a path found there has peak energy V(pᵢ) and sets the bound
u = V(pᵢ) − E(ξ_s) (or the lower bound kept after peak descent). The next round searches the set
below u·(1 − s). The paper shrinks by a hair (s = `SHRINK`), so each round gains little; softfix
also tries bigger steps, as a bisection would (the paper's baseline is "in spirit similar to the
bisection method"): after a successful round s doubles (from `SHRINK_START` up to `SHRINK_MAX`),
and such a round gives up after `CAP_FACTOR` × the time the last successful round took
(`CAP_FLOOR` of the budget at least; under a work budget, times are the states checked), which
halves s; the paper's round by a hair may use the whole remaining budget. The loop ends when
u ≈ 0 or when a round by a hair finds nothing before the budget ends.

Measured (planner alone, 10 s; `softfix validate`, 3 seeds, and 5 seeds of the ring-hooks' last
frame), the paper's hair → this schedule: notched cup +20 % → +14 %, box_slot +41 % → +31 %,
ring_peg +2.9 % → +1.8 %, ring-hook 0.861 → 0.855 J, meshed ring-hook 0.932 → 0.910 J; the fish
with peak descent 0.1254 → 0.1265 J (10 seeds, spread 0.115–0.132 J); but the cups −0.1 % /
+0.8 % → +1.2 % / +1.1 %: a round near their truth takes 2–3 s, so one bigger step that gives up
costs most of what is left of the budget.
"""

from __future__ import annotations

import math

import numpy as np
from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .planner import Incumbent, Propose

#: The smallest shrink of the bound from one round to the next (the paper's "hair").
SHRINK = 1e-3
#: The shrink after a successful round by a hair (at least), and the largest.
SHRINK_START = 0.02
SHRINK_MAX = 0.25
#: A round with s > SHRINK gives up after this many times the last successful round's time …
CAP_FACTOR = 3.0
#: … but never before this share of the budget.
CAP_FLOOR = 0.02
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
        shrink, last_round = SHRINK, 0.0  # (the first round is the paper's: uncapped, by a hair)
        while budget.remaining() > 0 and u > epsilon:
            level = u * (1.0 - shrink)
            capped = shrink > SHRINK  # (only ever after a success at a finite bound)
            started = budget.now()
            cap = max(CAP_FACTOR * last_round, CAP_FLOOR * budget.limit)
            path = self._round(ctx, budget, e_start + level, started + cap if capped else None)
            if path is None:
                if not capped:
                    break
                shrink = max(SHRINK, shrink / 2)
                continue
            last_round = budget.now() - started
            if math.isfinite(u):
                shrink = min(SHRINK_MAX, max(SHRINK_START, 2 * shrink))
            u = propose(path).bound

    @staticmethod
    def _round(
        ctx: PlanningContext, budget: Budget, ceiling: float, deadline: float | None
    ) -> np.ndarray | None:
        """One RRT search in the sublevel set below `ceiling` (J) until the budget or `deadline`
        (a value of `Budget.now`: s, or states under a work budget) ends; the path's waypoints or
        None.

        (Its samples are drawn in the whole search bounds, not in the informed slab as BIT*'s:
        samples above the ceiling pull RRT's tree up against it, where the passages are. Measured
        on the cup, u 0.1 % above the truth: 3/3 seeds found the 2 mm gap over the wall in 2–3 s
        in the whole bounds, 0/3 in 5 s with the bounds cut at the slab's top.)"""
        si, goal = ctx.sublevel(ceiling)
        pdef = ctx.problem_definition(si, goal)
        planner = og.RRT(si)
        planner.setRange(RANGE_FRACTION * ctx.space.si.getMaximumExtent())
        planner.setProblemDefinition(pdef)
        planner.setup()
        clock = budget.clock
        planner.solve(budget.condition(None if deadline is None else lambda: clock() >= deadline))
        return ctx.solution_path(pdef)
