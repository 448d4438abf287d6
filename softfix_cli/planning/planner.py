"""What a planner is: something that proposes escape paths for one frame within a budget.

A planner searches; the driver (`run.run_planner`) keeps score. Every escape path the planner
finds goes to `propose(waypoints)`, which certifies it, polishes it (peak descent), keeps it if it
is the best so far and returns the escape kept so far (`Incumbent`): the planner uses its bound
to prune and its path to sample near, and never writes results itself. Only that bound is
certified: a planner must not prune with the cost of a path it proposed before the answer comes
back, since the path may fail its certificate — and then `Incumbent.refused` names the path's
edges that failed, which the planner must not use again. A planner that searches in batches
gives the driver a turn after each (`between_batches`: a stalled search's path polished). The
registry of planners is `softfix_cli.planning.planners`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .clock import Budget
from .context import PlanningContext


@dataclass(frozen=True)
class Incumbent:
    """The escape kept so far: its bound (J; +inf before any) and its waypoints (K, 7 + nj);
    `carried`: the path is a warm start carried over from another frame (or polished from one).
    `refused`: the edges (index i: waypoint i to i + 1) of the path just proposed that failed
    certification (empty when it passed, or was not certified because it was no better)."""

    bound: float
    path: np.ndarray | None
    carried: bool = False
    refused: tuple[int, ...] = ()


#: waypoints (K, 7 + nj) of an escape path → the escape kept after it (certified, polished).
Propose = Callable[[np.ndarray], Incumbent]


def between_batches(propose: Propose) -> Incumbent | None:
    """Give the driver its turn between two of a planner's batches, if `propose` takes one
    (`run.PathFound.between`: a stalled search's best path is polished); the escape kept after
    it, or None. A planner that searches in batches calls this after each."""
    between = getattr(propose, "between", None)
    return between() if callable(between) else None


class EscapePlanner(Protocol):
    """Searches escape paths for `ctx.problem` until `budget` ends, proposing each one it finds;
    `incumbent` is the escape kept when the search starts (the trivial escapes', or none)."""

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, incumbent: Incumbent) -> None: ...
