"""OMPL's asymptotically optimal planners under the max-energy path cost, for comparison.

One class, `OmplOptimal`, runs any of them: it is given a factory that makes the OMPL planner on
the run's SpaceInformation, and hands the planner the run's problem definition with the run's
objective (`PlanningContext.objective`: a path costs the peak of E − E(ξ_s) along it). It uses
only `ctx.space.si`, `ctx.problem_definition(with_objective=True)`, `ctx.solution_path`,
`ctx.objective` and (PRM*'s query) `ctx.start` and `ctx.goal`, so any object kind whose context
provides those can run it unchanged. (Not `pdef.getStartState`: in OMPL 2.0.1's bindings it
returns a wrapper that frees the problem definition's start state when collected — a segfault
later.)

Two ways to run a planner within the budget:

- **anytime** (RRT*, Informed RRT*, SORRT*, BIT*): the planner keeps its tree across `solve`
  calls and reports `bestCost()`; each `solve` stops (`Budget.condition(stop_when=...)`) as soon
  as the best cost has fallen, the path is proposed at once, and the next `solve` resumes the same
  search — OMPL's planners publish a solution to the problem definition only when `solve`
  returns. (`ProblemDefinition.setIntermediateSolutionCallback` raises TypeError in OMPL 2.0.1's
  bindings.)
- **roadmap** (PRM*): OMPL's `PRM::solve` cannot run under Python callbacks — it checks for
  solutions in a second thread that calls the Python objective while holding PRM's graph mutex,
  and the two threads deadlock on that mutex and the GIL (measured: 0.5 s of CPU in 60 s, no
  progress). So the roadmap is grown by PRM*'s own `growRoadmap` (uniform valid samples, each
  connected to its k_PRM* = ⌈(e + e/d) log n⌉ nearest milestones, every edge checked as it is
  added) in slices, and after each slice the roadmap is queried here as `PRM::solve` would: the
  start joins its k_PRM* nearest milestones (edges checked), every milestone in the goal region
  is a goal, and the path of least peak cost (each edge costing the objective's `motionCost`,
  combined by max: Dijkstra on the bottleneck cost, the answer A* gives on that graph) is
  proposed if it beats the last one. Slices start at `SLICE_FIRST` of the budget and double up to
  `SLICE_MAX`; the roadmap stops growing early enough to leave the last query's time for the
  final query. PRM's `constructRoadmap` would also spend a third of the time in `expandRoadmap`
  (random bounces from poorly connected milestones), switched by wall-clock timers — left out so
  that a work budget stays deterministic.

The planners cannot take the kept bound (`Incumbent`): they search from scratch, and a proposed
path that fails certification stays in their graph.

Not here, measured on OMPL 2.0.1's bindings: FMT* and BFMT* use the objective's `motionCost` as
their nearest-neighbour metric (`FMT::distanceFunction`); the max-energy cost is no metric
(cost(ξ, ξ) = E(ξ) − E(ξ_s) ≠ 0), their GNAT structure breaks, and freeing the planner after any
solve double-frees samples (segfault; valgrind: `FMT::freeMemory`). AORRTC runs but optimises
path length whatever the objective (its `bestCost` is the path's length). LBTRRT, SST, ABIT*,
AIT* and EIT* are not bound.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass

from ompl import base as ob
from ompl import geometric as og

from .clock import Budget
from .context import PlanningContext
from .planner import Incumbent, Propose

#: A roadmap planner's first slice of growth, and its largest, as shares of the budget.
SLICE_FIRST = 0.02
SLICE_MAX = 0.1
#: The roadmap stops growing this many times the last query's duration before the search ends,
#: so that the final query fits in the budget.
QUERY_MARGIN = 1.5

#: Makes a configured OMPL planner on a SpaceInformation.
PlannerFactory = Callable[[ob.SpaceInformation], ob.Planner]


@dataclass(frozen=True)
class OmplOptimal:
    """An OMPL planner (made by `make`) under the max-energy objective; `roadmap`: it is PRM*
    (grown in slices and queried here), else an anytime planner with `bestCost()`."""

    make: PlannerFactory
    roadmap: bool = False

    def solve(self, ctx: PlanningContext, budget: Budget, propose: Propose, incumbent: Incumbent) -> None:
        pdef = ctx.problem_definition(with_objective=True)
        planner = self.make(ctx.space.si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        if self.roadmap:
            _grow_and_query(ctx, planner, pdef, budget, propose)
        else:
            _resume_until_improved(ctx, planner, pdef, budget, propose)


def _resume_until_improved(
    ctx: PlanningContext, planner: ob.Planner, pdef: ob.ProblemDefinition, budget: Budget, propose: Propose
) -> None:
    """Anytime planners: each `solve` stops as soon as the best cost falls; its path is proposed
    and the next `solve` resumes the same search, until the budget ends."""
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


def _grow_and_query(
    ctx: PlanningContext, planner: og.PRM, pdef: ob.ProblemDefinition, budget: Budget, propose: Propose
) -> None:
    """PRM*: grow the roadmap in doubling slices, query it after each (`_query`) and propose its
    path when it beats the last one."""
    slice_length, seen, query_cost = SLICE_FIRST * budget.limit, math.inf, 0.0
    while budget.remaining() > QUERY_MARGIN * query_cost:  # (else the last query was the final one)
        end = budget.now() + slice_length
        margin = QUERY_MARGIN * query_cost

        def over(end: float = end, margin: float = margin) -> bool:
            now = budget.now()
            return now >= end or budget.remaining() <= margin

        planner.growRoadmapPtc(budget.condition(stop_when=over))
        queried = budget.now()
        cost = _query(ctx, planner, pdef)
        query_cost = budget.now() - queried
        slice_length = min(2 * slice_length, SLICE_MAX * budget.limit)
        if cost < seen:
            path = ctx.solution_path(pdef)
            if path is not None:
                seen = cost
                propose(path)


def _query(ctx: PlanningContext, planner: og.PRM, pdef: ob.ProblemDefinition) -> float:
    """The roadmap's path of least peak cost from the start to a milestone in the goal region, put
    in `pdef` as its only solution; its cost (+inf, and `pdef` left without a solution, if the
    roadmap holds none)."""
    si, objective, goal, start = ctx.space.si, ctx.objective, ctx.goal, ctx.start
    data = ob.PlannerData(si)
    planner.getPlannerData(data)
    n = data.numVertices()
    states = [data.getVertex(i).getState() for i in range(n)]
    neighbours: list[list[tuple[int, float]]] = [[] for _ in range(n + 1)]  # (index n: the start)
    for i in range(n):
        for j in data.getEdges(i):
            if j > i:
                cost = objective.motionCost(states[i], states[j]).value()
                neighbours[i].append((j, cost))
                neighbours[j].append((i, cost))
    if n:  # the start joins its k nearest milestones, as PRM* adds a milestone
        k = math.ceil((math.e + math.e / si.getStateDimension()) * math.log(n + 1))
        nearest = sorted(range(n), key=lambda i: si.distance(start, states[i]))[:k]
        for i in nearest:
            if si.checkMotion(start, states[i]):
                cost = objective.motionCost(start, states[i]).value()
                neighbours[n].append((i, cost))
    goals = {i for i in range(n) if goal.isSatisfied(states[i])}
    found, parent, peak = _bottleneck(neighbours, n, goals)
    pdef.clearSolutionPaths()
    if found is None:
        return math.inf
    chain = [found]
    while chain[-1] != n:
        chain.append(parent[chain[-1]])
    waypoints = [start] + [states[i] for i in reversed(chain[:-1])]
    pdef.addSolutionPath(og.PathGeometric(si, waypoints))
    return peak


def _bottleneck(
    neighbours: list[list[tuple[int, float]]], source: int, goals: set[int]
) -> tuple[int | None, dict[int, int], float]:
    """Dijkstra on the bottleneck cost (a path costs its costliest edge) from `source`: the first
    goal vertex settled (the one of least peak cost; None if none is reached), the search tree's
    parents and that goal's cost (+inf if none)."""
    best = {source: -math.inf}
    parent: dict[int, int] = {}
    queue = [(-math.inf, source)]
    while queue:
        cost, u = heapq.heappop(queue)
        if cost > best[u]:
            continue
        if u in goals:
            return u, parent, cost
        for v, edge in neighbours[u]:
            through = max(cost, edge)
            if through < best.get(v, math.inf):
                best[v], parent[v] = through, u
                heapq.heappush(queue, (through, v))
    return None, parent, math.inf


def rrtstar() -> OmplOptimal:
    """OMPL's RRT* with its defaults (k-nearest rewiring, samples uniform in the search bounds, a
    step of 0.2 × the space's extent: on the cup and the ring on the peg, 10 s, one seed, it ended
    0.8 % and 187 % above the truth, against 25 % and 207 % with the baseline's 0.05)."""
    return OmplOptimal(og.RRTstar)


def informed_rrtstar() -> OmplOptimal:
    """OMPL's Informed RRT*: RRT* whose samples, once a path is known, are drawn by rejection from
    the set whose heuristic E(ξ) − E(ξ_s) is below the best cost, and whose tree is pruned to it."""
    return OmplOptimal(og.InformedRRTstar)


def sorrtstar() -> OmplOptimal:
    """OMPL's SORRT*: Informed RRT* that draws its samples in batches ordered by the heuristic."""
    return OmplOptimal(og.SORRTstar)


def prmstar() -> OmplOptimal:
    """OMPL's PRM* roadmap, grown in slices and queried for its least-peak path here."""
    return OmplOptimal(og.PRMstar, roadmap=True)
