"""One planner run on one frame: seed, trivial escape probe, then the planner, within a budget.

Every escape path found — by the probe or the planner — goes through `PathFound`: if it beats the
best so far it is certified at the resolution `softfix verify` uses (`refine`) and kept, then
polished by peak descent (for BIT*, which refines its own paths: once its search stalls, and at
the end). The budget (`clock.Budget`: a time limit, and optionally a work budget in states
checked) holds for every part of the run, certification up to a stated allowance. After it, the
path the run reports is swept as `softfix verify` will sweep it (`PathFound.settle`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from ompl import util as ou

from .clock import Budget
from .context import PlanningContext
from .kinds import Problem
from .planner import Incumbent
from .planners import REGISTRY, make_planner
from .probe import lift_heights, trivial_escape
from .refine import PeakDescent, Unfinished, certify_edges
from .result import RunResult
from .warm_start import Hint, as_hint, carried_path, steady

ou.setLogLevel(ou.LOG_NONE)

#: Largest share of a run's budget one peak descent may take.
DESCENT_SHARE = 0.1
#: Peak descent may take as long in all as the planner has searched so far, and at least this
#: share of the budget: a planner that proposes many paths (the baseline's sublevel rounds) is
#: not starved by polishing them, and the first paths (the probe's) are still polished at once.
DESCENT_FLOOR = 0.05
#: A polish keeps its path after each of this many equal slices (each certified; only the edges
#: that changed cost checks), so a run's trace shows when the polish got where.
POLISH_SLICES = 4
#: A planner that polishes only at the end (`PlannerInfo.descend_each` False) has its best path
#: polished early too, once neither the kept bound nor the planner's own best has improved (by
#: `STALL_GAIN`) for this share of the search so far (`DESCENT_FLOOR` of the budget at least).
#: (Measured on the chains in the bowl, 200,000-state runs, seeds 100–104: the median states to
#: within 1 % of the reference went from about 202,000 (the final polish) to 78,000 (2 links),
#: 76,000 (4) and 95,000 (8); the final bounds moved by −0.4 to +0.4 % per seed, the fish's by
#: −0.4 to +1.1 % over 10 seeds, mean +0.12 %: see benchmarks/studies/issue36_stall_polish.md.)
STALL_POLISH = 0.5
#: An improvement of the bound smaller than this fraction does not restart the stall clock.
STALL_GAIN = 0.001
#: In a run with a stall stop, one peak descent also ends once the peak has not dropped by
#: `STALL_GAIN` for this share of the stall (a warm-started path polished on the previous frame
#: rarely gains much, and the polish was up to 40 % of such a run).
DESCENT_STALL_SHARE = 0.25
#: A run whose warm start is steady (`warm_start.steady`: the obstacles unmoved, the carried
#: bound within 5 % of the previous frame's) stalls after this share of its stall. Measured from
#: the convergence traces of full-stall analyses of the paper's ring-hooks (capsules, meshes) and
#: fish, 5 runs x 2 planners per frame: every late improvement of more than 1 % (found more than
#: 0.3 of a stall after the one before; up to 2.6x on a meshed-ring baseline run) fell on a frame
#: where the bound had jumped from the frame before (the object being caught); on the steady
#: frames 0.4 of the stall (0.16 s BIT*, 0.4 s baseline) would have left every baseline bound as
#: it was and no BIT* bound more than 0.6 % higher.
STEADY_STALL_SHARE = 0.4


class PathFound:
    """Callback for every escape path a run finds (waypoints (K, 7 + nj)): a path better than the
    best so far is certified and kept at once, then polished by peak descent, and the polished
    path (certified too) is kept if it is better still. Certification may run past the run's
    limit by the budget's allowance (`Budget.beyond`); one cut short there is not kept."""

    def __init__(
        self,
        ctx: PlanningContext,
        result: RunResult,
        budget: Budget,
        descent: PeakDescent | None,
        stall_descent: PeakDescent | None = None,
    ) -> None:
        self.ctx, self.result, self.budget, self.descent = ctx, result, budget, descent
        self.stall_descent = stall_descent  # polishes a stalled search's path (`between`), if set
        self.certified: dict[bytes, list[np.ndarray] | None] = {}  # edges certified so far
        self.descent_spent = 0.0  # budget (deciding units: s or states) spent in peak descent so far
        self.carried = False  # whether the kept path is a warm start (or polished from one)
        self.stall_polished: np.ndarray | None = None  # the kept path after the last such polish
        self.proposed_at = 0.0  # `budget.now()` when the planner last lowered its own best by STALL_GAIN
        self.fresh: np.ndarray | None = None  # its best path since the last stall polish, unkept
        self.kept: list[np.ndarray] = []  # every path kept, in order (as certified)

    def __call__(self, waypoints: np.ndarray, from_planner: bool = True, carried: bool = False) -> Incumbent:
        """Take an escape path (`carried`: a warm start from another frame); returns the escape
        kept so far, with the edges of `waypoints` that failed certification (`refused`)."""
        ctx, result, budget = self.ctx, self.result, self.budget
        bound, _ = ctx.evaluate(waypoints)  # the planner's own bound, before certification
        if from_planner and bound < result.planner_energy:  # the planner's own best so far
            if bound < result.planner_energy * (1.0 - STALL_GAIN):
                self.proposed_at = budget.now()
            if self.stall_polished is not None and bound >= result.escape_energy:
                self.fresh = waypoints
            result.planner_energy = bound
        if bound >= result.escape_energy:
            return self.incumbent()
        self.fresh = None
        # Keep the path as found (certified) at once, so the trace shows when it was found;
        # then polish it and keep the result if it is better.
        kept, refused = self._keep(waypoints, carried)
        if kept and self.descent is not None:
            searched = budget.now() - self.descent_spent
            allowance = max(searched, DESCENT_FLOOR * budget.limit) - self.descent_spent
            amount = min(DESCENT_SHARE * budget.limit, allowance)
            if amount > 0:
                self.polish(self.descent, min(budget.limit, budget.now() + amount))
        return replace(self.incumbent(), refused=refused)

    def polish(self, descent: PeakDescent, deadline: float, path: np.ndarray | None = None) -> None:
        """Peak descent on `path` (by default the kept path) until `deadline` (a value of
        `Budget.now`, the budget's deciding unit), in `POLISH_SLICES` slices: the path each slice
        ends with is kept if it is better (a warm start still, if the kept path was one), so the
        trace shows the polish's progress; each slice goes on from the last one's path."""
        path = self.result.path if path is None else path
        budget = self.budget
        if path is None:  # (nothing kept yet: nothing to polish)
            return
        carried = self.carried and path is self.result.path
        started = budget.now()
        stall = budget.units(DESCENT_STALL_SHARE * budget.stall)
        piece = (deadline - started) / POLISH_SLICES
        for k in range(1, POLISH_SLICES + 1):
            if self.result.escape_energy <= self.ctx.problem.energy_epsilon or budget.now() >= deadline:
                break
            end = deadline if k == POLISH_SLICES else started + k * piece
            path = descent.descend(path, end, stall, STALL_GAIN, clock=budget.clock)
            kept, _ = self._keep(path, carried)
            if kept and self.result.path is not None:
                path = self.result.path  # (as certified)
        self.descent_spent += budget.now() - started

    def between(self) -> Incumbent:
        """Called by a planner between its batches: once neither the kept bound nor the planner's
        own best has improved for `STALL_POLISH` of the search so far, polish (for at most
        `DESCENT_SHARE` of the budget) the planner's best path found since the last such polish —
        the kept path, or one not kept because an earlier polish had gone lower: a path of
        another posture may polish lower than the polished one (see `final_path`)."""
        budget = self.budget
        target = self.final_path()
        if self.stall_descent is None or target is None or target is self.stall_polished:
            return self.incumbent()
        now, last = budget.now(), max(budget.improved_at or 0.0, self.proposed_at)
        if stalled(now, last, budget.limit):
            self.polish(self.stall_descent, min(budget.end(), now + DESCENT_SHARE * budget.limit), target)
            self.stall_polished, self.fresh = self.result.path, None
        return self.incumbent()

    def final_path(self) -> np.ndarray | None:
        """The path the final polish starts from: the planner's best path found since the last
        stall polish if it was not kept (an earlier polished path was lower), else the kept path."""
        return self.fresh if self.fresh is not None else self.result.path

    def incumbent(self) -> Incumbent:
        """The escape kept so far."""
        return Incumbent(self.result.escape_energy, self.result.path, self.carried)

    def _keep(self, path: np.ndarray, carried: bool) -> tuple[bool, tuple[int, ...]]:
        """Certify `path`, score it and keep it if it is the best so far (`carried`: it is a warm
        start, or polished from one); whether it was kept, and the indices of its edges that
        failed certification. A path that fails its certificate is never kept: every bound a run
        reports has a path `softfix verify` accepts (the planner's own bound still counts in
        `planner_energy`). (Measured over 60 runs of 5 s on five scenes, capsules and meshes: 2
        of some 1,000 proposed paths failed.) A certification still running when the run is past
        its limit and allowance is cut, and its path not kept (`RunResult.unfinished`)."""
        result, budget = self.result, self.budget
        try:
            certificate = certify_edges(self.ctx, path, self.certified, budget.beyond)
        except Unfinished:
            result.unfinished += 1
            return False, ()
        if certificate.path is None:
            result.uncertified += 1
            return False, certificate.failed
        bound, critical = self.ctx.evaluate(certificate.path)
        before = result.escape_energy
        kept = result.accept_path(budget.elapsed(), bound, certificate.path, critical, True, budget.work())
        if kept:
            self.carried = carried
            self.kept.append(certificate.path)
        if kept and bound < before * (1.0 - STALL_GAIN):
            budget.improved()
        return kept, ()

    def settle(self) -> None:
        """Sweep the path the run reports, as `softfix verify` will (`refine.certify_edges` with
        `swept`: its edges pressed against the obstacles swept as a continuum, a state found too
        deep pushed out). The kept paths are tried newest first; the first that passes (repaired
        or not) is reported, with its own bound (`RunResult.settle`). This runs once, after the
        budget, and is not cut: it is what makes every reported path pass `softfix verify`. (It
        cost a 5 s fish run up to 2.5 s while each query asked for the room up to the edge's end,
        13 ms each near the bowl; asked for a few times the room last found, 0.2 s.)"""
        result = self.result
        if result.path is None or not self.kept:
            return
        memo: dict[bytes, list[np.ndarray] | None] = {}
        for path in reversed(self.kept):
            certificate = certify_edges(self.ctx, path, memo, swept=True)
            if certificate.path is not None:
                bound, critical = self.ctx.evaluate(certificate.path)
                result.settle(self.budget.elapsed(), bound, certificate.path, critical, self.budget.work())
                return
            result.uncertified += 1
        result.settle(self.budget.elapsed(), math.inf, None, None)


def stalled(now: float, last: float, limit: float) -> bool:
    """Whether a search of a budget of `limit`, whose bound last improved at `last`, has stalled
    at `now` (all three in the budget's deciding unit, s or states): idle for `STALL_POLISH` of
    the search so far, and for `DESCENT_FLOOR` of the budget at least."""
    return now - last >= max(STALL_POLISH * last, DESCENT_FLOOR * limit)


def run_planner(
    problem: Problem,
    planner: str,
    seed: int,
    time_limit: float,
    probe: bool = True,
    descent: bool = True,
    stall: float = 0.0,
    hints: Sequence[Hint | np.ndarray] = (),
    budget_states: int | None = None,
) -> RunResult:
    """Estimate an escape-energy upper bound for `problem` with `planner` (a name in
    `softfix_cli.planning.planners.REGISTRY`) in at most `time_limit` s and, with `budget_states`, at most
    that many states checked (`PlanningContext.work`) — whichever comes first.

    Every part of the run keeps to that budget: the probe, the warm starts' carry, the planner,
    the peak descents and the final polish stop at it; certifying a path may run past it by the
    allowance `clock.allowance_of` (5 % of the budget, 0.25 s at least), and one still running
    then is cut and its path not kept. Then the path to report is swept (`PathFound.settle`), not
    cut: its time and states count too. The result records how long the run took (`time_used`,
    s), how far past the time limit (`overrun`, s), the states it checked (`states_used`) and
    what ended it (`stopped_by`). With a work budget every decision of the run counts states,
    not seconds (see `clock.Budget`), so the same seed gives the same result on any machine —
    unless the time limit came first (`stopped_by` 'time').

    OMPL's generator is reseeded with `seed` (≥ 1) first, so a run is reproducible when it is
    stopped by the same number of iterations. With `probe`, the trivial escapes are tried first
    (the lifted ones after the warm starts, and only lifts that could beat the bound so far) and
    their bound starts the trace; a bound of ≈ 0 is exact and ends the run there. With
    `descent`, paths are polished by peak descent (seeded with `seed` too): every new best one as
    it is found (each for at most `DESCENT_SHARE` of the budget, and in all no longer than the
    planner has searched so far, `DESCENT_FLOOR` of the budget at least), or — for planners that
    refine their own paths (`PlannerInfo.descend_each` False) — the best one once the search has
    stalled (`STALL_POLISH`, between its batches) and in the budget's last `DESCENT_SHARE`. A
    polish keeps its path after each of `POLISH_SLICES` slices.

    `hints` are escape paths of neighbouring frames (`warm_start.Hint`s or plain waypoint
    arrays): each that is an escape path here too (`warm_start.carried_path`) is proposed after
    the unlifted probe's. With `stall` > 0 (s) the search ends once the bound has not improved by
    `STALL_GAIN` for that long (`STEADY_STALL_SHARE` of it after a steady warm start; under a work
    budget counted in states at `clock.NOMINAL_STATES_PER_S`), and each peak descent once its
    peak has not for `DESCENT_STALL_SHARE` of that.
    """
    search, each = make_planner(planner), REGISTRY[planner].descend_each
    budget = Budget(time_limit, stall, budget_states)
    if problem.in_goal(problem.start):
        return already_escaped(problem, planner, seed, budget)
    ou.RNG.setSeed(max(int(seed), 1))
    ctx = PlanningContext.build(problem)
    budget.count(ctx.work)
    result = RunResult(planner=planner, seed=seed, start_energy=problem.start_energy)
    descender = PeakDescent(ctx, seed) if descent else None
    found = PathFound(ctx, result, budget, descender if each else None, None if each else descender)
    heights = lift_heights(ctx)
    if probe:  # the unlifted trivial escapes first: free objects end here at 0 J
        result.probe_energy, path = trivial_escape(ctx, heights[:1], stop=budget.over)
        if path is not None:
            found(path, from_planner=False)
    for hint in map(as_hint, hints):
        try:
            carried = carried_path(ctx, hint, found.certified, budget.beyond)
        except Unfinished:
            result.unfinished += 1
            continue
        if carried is not None:
            bound = ctx.evaluate(carried)[0]
            result.warm_start_energy = min(result.warm_start_energy, bound)
            found(carried, from_planner=False, carried=True)
            if steady(hint, bound):
                budget.stall = STEADY_STALL_SHARE * stall
    if probe and result.escape_energy > problem.energy_epsilon:  # lifts below the bound so far
        bound, path = trivial_escape(ctx, heights[1:], below=result.escape_energy, stop=budget.over)
        result.probe_energy = min(result.probe_energy, bound)
        if path is not None:
            found(path, from_planner=False)
    final = not each and descender is not None
    if final:  # the last share of the budget polishes the best path, if there is one by then
        budget.reserve(DESCENT_SHARE * budget.limit, when=lambda: result.path is not None)
    if result.escape_energy > problem.energy_epsilon and not budget.over():
        search.solve(ctx, budget, found, found.incumbent())
    if final and descender is not None and result.path is not None:
        # (to the limit, or for the reserved share after a search that stalled early)
        deadline = min(budget.limit, budget.now() + DESCENT_SHARE * budget.limit)
        found.polish(descender, deadline, found.final_path())
    ended = budget.stopped_by(), budget.work()
    found.settle()
    result.validity_checks = ctx.checks.count + (descender.checks if descender else 0)
    return finish(result, budget, ended)


def finish(result: RunResult, budget: Budget, ended: tuple[str, int] | None = None) -> RunResult:
    """Record in `result` what the run took: wall-clock time and overrun (s), states checked,
    what ended it, its stall (s) and iterations. `ended`: what had ended the run and the states
    it had checked when its reported path's sweep began (the sweep's own are `swept_states`)."""
    result.time_used = budget.elapsed()
    result.overrun = max(result.time_used - budget.seconds, 0.0)
    result.stopped_by, result.states_used = (budget.stopped_by(), budget.work()) if ended is None else ended
    result.swept_states = budget.work() - result.states_used
    result.stall = budget.stall
    result.iterations = budget.iterations
    return result


def already_escaped(problem: Problem, planner: str, seed: int, budget: Budget) -> RunResult:
    """The run of a start in the goal region: escape energy exactly 0, its path the start alone
    (as a two-state path, so it is a certificate like any other), found without sampling."""
    result = RunResult(planner=planner, seed=seed, start_energy=problem.start_energy, probe_energy=0.0)
    start = problem.start
    result.accept_path(budget.elapsed(), 0.0, np.array([start, start]), start.copy())
    return finish(result, budget)
