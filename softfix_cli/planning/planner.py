"""What a planner is: something that proposes escape paths for one frame within a budget.

A planner searches; the driver (`run.run_planner`) keeps score. Every escape path the planner
finds goes to `propose(waypoints)`, which certifies it, polishes it (peak descent), keeps it if it
is the best so far and returns the bound kept so far (J, +inf before any): the planner uses that
to prune, and never writes results itself. The registry of planners is `softfix_cli.planners`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np

from .clock import Budget
from .context import PlanningContext

#: waypoints (K, 7 + nj) of an escape path → the escape-energy bound kept so far (J).
Propose = Callable[[np.ndarray], float]


class EscapePlanner(Protocol):
    """Searches escape paths for `ctx.problem` until `budget` ends, proposing each one it finds;
    `bound` is the bound kept when the search starts (J; the trivial escapes', or +inf)."""

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, bound: float) -> None: ...
