"""Peak descent: lower an escape path's maximum energy by local changes around its peak.

A sampling planner's escape path crosses the critical region (the hook's tip, the bowl's rim, a
cup's wall) higher than it must: it goes over where a sample happened to be, not at the saddle.
Peak descent polishes a found path. The path is first split into states one OMPL checking
segment apart; then, repeatedly, the piece of path around its maximum-energy state is replaced
by a detour through a random nearby configuration (or by a straight shortcut) when every state
of the detour is collision-free and strictly below the current peak. Each accepted change lowers
the peak or removes one state at the peak level, so the bound never rises, and the result is an
escape path checked at the planner's resolution like any other (and `softfix verify` re-checks
it). The step size adapts: it grows after a success and shrinks after a failure, and the descent
stops at its deadline or after `STALL` failures in a row at the smallest step.

For articulated objects every `SLIDE_EVERY`-th proposal is a contact slide (`slide.ContactSlide`):
the states about the peak slide down along the obstacles they touch, which is where a draped
chain's saddle lies; a refused slide halves the slides' own step and leaves the random proposals'
step and stall count alone. A further proposal (`saddle.SaddleRefinement`, every
`SADDLE_EVERY`-th, off: it did not lower the fish's or the chains' bounds in the measurements of
issue 36) relaxes the stretch about the peak with the string method, kept out of contact. Both
are accepted by the same check as every other change.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .context import PlanningContext
from .kinds import PlanningWorld, Space
from .saddle import SADDLE_EVERY, SaddleRefinement
from .slide import SLIDE_EVERY, SLIDE_WINDOW, ContactSlide
from .sweep import SWEEP_SLACK, sweep

#: Largest number of path states on each side of the peak that one change replaces.
WINDOW = 4
#: Fraction of proposals that try a straight shortcut instead of a detour.
SHORTCUT_SHARE = 0.2
#: The smallest step is the checking segment divided by this (saddles are found finer than edges
#: are checked).
MIN_STEP_DIVISOR = 50
#: Descent presses paths against the obstacles at the saddle. The states it adds may lie at most
#: this fraction of the collision tolerance deep — all of it, as a planner's path lies up to the
#: tolerance deep where it crosses, and a smaller fraction left descent unable to move those states
#: (issue 36) — and the `CERTIFICATE_REFINE` - 1 states between each two (those `softfix verify`
#: re-checks, which may sink deeper around a corner) are checked against the full tolerance.
MARGIN = 1.0
CERTIFICATE_REFINE = 10
#: Consecutive failures at the smallest step after which the path counts as converged.
STALL = 1000


class PeakDescent:
    """Peak descent on the escape paths of one planning context.

    Step sizes are in the space's distance units (m + rad), from `initial_step` × the space's
    extent down to a checking segment / `MIN_STEP_DIVISOR`.
    """

    def __init__(self, ctx: PlanningContext, seed: int, initial_step: float = 0.02) -> None:
        self.ctx = ctx
        self.rng = np.random.default_rng(seed)
        si = ctx.space.si
        extent = si.getMaximumExtent()
        self.max_step = initial_step * extent
        self.min_step = si.getStateValidityCheckingResolution() * extent / MIN_STEP_DIVISOR
        self.tolerance = MARGIN * ctx.problem.world.tolerance
        self._segments = ctx.space.segment_count
        self.checks = 0
        self.saddle = SaddleRefinement.of(self)
        self.slide = ContactSlide.of(ctx.problem)

    def densify(self, waypoints: np.ndarray) -> np.ndarray:
        """The path's states with each edge split into its checking segments."""
        return np.concatenate([waypoints[:1], *(self._edge(a, b) for a, b in zip(waypoints, waypoints[1:]))])

    def _edge(self, a: np.ndarray, b: np.ndarray, split: int = 1) -> np.ndarray:
        """States strictly after a up to and including b along the edge a → b, each of its checking
        segments split into `split`."""
        n = split * self._segments(a, b)
        return self.ctx.space.interpolate(a, b, np.arange(1, n + 1) / n)

    def _acceptable(self, start: np.ndarray, piece: np.ndarray, ceiling: float) -> np.ndarray | None:
        """Energies of piece[:-1] if the chain start → piece[0] → … → piece[-1] is acceptable:
        its new states below `ceiling` (J) and at most `MARGIN` tolerances deep, and the
        `CERTIFICATE_REFINE` states between each two collision-free (the states `softfix verify`
        will check)."""
        problem = self.ctx.problem
        new = piece[:-1]
        energies = problem.world.energy.total(new)
        if np.any(energies >= ceiling):
            return None
        for config in new:
            self.checks += 1
            if problem.collides(config, self.tolerance):
                return None
        chain = np.concatenate([start[None], piece])
        between = np.arange(1, CERTIFICATE_REFINE) / CERTIFICATE_REFINE
        for a, b in zip(chain, chain[1:]):
            for config in self.ctx.space.interpolate(a, b, between):
                self.checks += 1
                if problem.collides(config):
                    return None
        return energies

    def descend(self, waypoints: np.ndarray, deadline: float, stall: float = 0.0, gain: float = 0.0,
                clock: Callable[[], float] = time.perf_counter) -> np.ndarray:  # fmt: skip
        """A path (array of states) from `waypoints` whose peak energy is no higher, improved
        until `clock()` reaches `deadline` or convergence — or, with `stall` > 0, once its peak
        rise has not dropped by the fraction `gain` for `stall` (in `clock`'s units: s for the
        default `time.perf_counter`, states for a run's work budget, `Budget.clock`)."""
        states = self.densify(np.asarray(waypoints, dtype=float))
        energies = self.ctx.problem.world.energy.total(states)
        step, failures = self.max_step, 0
        rng = self.rng
        e_start = self.ctx.problem.start_energy
        last_rise, last_gain = float(np.max(energies)) - e_start, clock()
        proposal = 0
        while failures < STALL and clock() < deadline:
            c = int(np.argmax(energies))
            if stall > 0:
                rise = float(energies[c]) - e_start
                if rise < last_rise * (1.0 - gain):
                    last_rise, last_gain = rise, clock()
                elif clock() - last_gain > stall:
                    break
            if c == 0 or c == len(states) - 1:
                break  # the peak is an endpoint: nothing left to lower
            proposal += 1
            if self.saddle is not None and SADDLE_EVERY and proposal % SADDLE_EVERY == 1:
                relaxed = self.saddle.step(states, energies, lambda: clock() >= deadline)
                if relaxed is not None:
                    states, energies = relaxed
                    continue
            sliding = self.slide is not None and proposal % SLIDE_EVERY == 0
            window = SLIDE_WINDOW if sliding else WINDOW
            i = max(c - int(rng.integers(1, window + 1)), 0)
            j = min(c + int(rng.integers(1, window + 1)), len(states) - 1)
            slid = self.slide.slid_window(states, i, j) if sliding and self.slide else None
            if slid is not None:
                chain = np.concatenate([states[i : i + 1], slid, states[j : j + 1]])
                piece = np.concatenate([self._edge(a, b) for a, b in zip(chain, chain[1:])])
            elif rng.random() < SHORTCUT_SHARE:
                piece = self._edge(states[i], states[j])
            else:
                via = self.ctx.space.perturb(states[c], step, rng)
                piece = np.concatenate([self._edge(states[i], via), self._edge(via, states[j])])
            piece_energies = self._acceptable(states[i], piece, float(energies[c]))
            if slid is not None and self.slide is not None:
                (self.slide.refused if piece_energies is None else self.slide.accepted)()
                if piece_energies is None:
                    continue  # (a refused slide leaves the random proposals' step and count alone)
            if piece_energies is None:
                failures = failures + 1 if step <= self.min_step else 0
                step = max(step * 0.8, self.min_step)
                continue
            states = np.concatenate([states[: i + 1], piece[:-1], states[j:]])
            energies = np.concatenate([energies[: i + 1], piece_energies, energies[j:]])
            step = min(step * 1.5, self.max_step)
            failures = 0
        return states


#: How deep certification may recurse into one edge, and how far (m) it may push a state.
REPAIR_DEPTH = 4
REPAIR_MOVE = 0.005


class Unfinished(Exception):
    """A certification cut short by `stop()` (its run's limit and allowance, `Budget.beyond`)."""


@dataclass(frozen=True)
class Certificate:
    """The outcome of certifying a path: `path`, the certified path (repaired states inserted),
    or None; `failed`, the indices of the path's edges (edge i runs from state i to state i + 1)
    that have no certificate — empty exactly when `path` is not None."""

    path: np.ndarray | None
    failed: tuple[int, ...] = ()


def certify(
    ctx: PlanningContext,
    states: np.ndarray,
    memo: dict[bytes, list[np.ndarray] | None] | None = None,
    stop: Callable[[], bool] | None = None,
    swept: bool = False,
) -> np.ndarray | None:
    """The certified path, or None (`certify_edges`: which edges failed)."""
    return certify_edges(ctx, states, memo, stop, swept).path


def certify_edges(
    ctx: PlanningContext,
    states: np.ndarray,
    memo: dict[bytes, list[np.ndarray] | None] | None = None,
    stop: Callable[[], bool] | None = None,
    swept: bool = False,
) -> Certificate:
    """Certify a path: every state `softfix verify` will check collision-free, and with `swept`
    every configuration it will sweep.

    Planners check an edge only at its segment states; between them an object sliding along a
    surface can sink a little deeper than the tolerance. Each edge is checked at the certificate
    resolution (`CERTIFICATE_REFINE` states per segment, those far from the obstacles vouched for
    by clearance, `cleared`). With `swept`, an edge pressed against the obstacles is then swept as
    a continuum as `softfix verify` sweeps it (`sweep.sweep`; see `_certified_edge` for which are):
    between two checked states a path pressed against a curved surface at the tolerance's depth
    can lie deeper, by a micrometre, and no margin on the checked states rules that out. A run
    certifies every path it keeps without `swept` and sweeps the one it reports (`run.PathFound.
    settle`): a sweep of a pressed edge of the fish costs some 50-300 queries (about 0.13 ms
    each, as it asks for room only near what it has measured: `sweep.REACH_GROWTH`). A state
    found too deep is pushed out along the contact normal (`push_out`, at most `REPAIR_MOVE` m)
    and becomes a waypoint, and the two new edges are checked the same way. Every edge is
    certified, also after one has failed, so that the certificate names all the edges a planner
    must not use again. `memo` keeps each edge's outcome for the next call (successive
    paths of one search share most of their edges). `stop()` is asked before every collision
    query and sweep; once it holds, `Unfinished` is raised (the memo keeps only edges certified
    to the end).
    """
    memo = {} if memo is None else memo
    out, failed = [states[0]], []
    for i, (a, b) in enumerate(zip(states, states[1:])):
        key = a.tobytes() + b.tobytes()
        if key not in memo:
            memo[key] = _certified_edge(ctx, a, b, REPAIR_DEPTH, stop, swept)
        edge = memo[key]
        if edge is None:
            failed.append(i)
        elif not failed:
            out.extend(edge)
    return Certificate(None if failed else np.array(out), tuple(failed))


def _certified_edge(
    ctx: PlanningContext,
    a: np.ndarray,
    b: np.ndarray,
    depth: int,
    stop: Callable[[], bool] | None = None,
    swept: bool = False,
) -> list[np.ndarray] | None:
    """States after a up to b, with repaired states inserted; None if a repair fails. With
    `swept`, an edge pressed against the obstacles is swept too (below)."""
    problem, space = ctx.problem, ctx.space
    m = space.segment_count(a, b)
    n = CERTIFICATE_REFINE * m
    states = space.interpolate(a, b, np.arange(1, n) / n)
    if stop is not None and stop():
        raise Unfinished
    near = ~cleared(space, problem.world, a, b, m, states)
    if not near.any():
        return [b]
    # With `swept`: every configuration of the edge lies within half a step (1 / 2n of t) of a
    # checked state (or an end), and no point of it moves further than s/2 from there, s = the
    # speed bound / n (`Space.speed`, linear in t; a chord bound such as `step_bounds` is not
    # halved by half the step). So checked states (and ends) no deeper than τ − s/2 keep all of
    # them within τ, cleared ones (free) too once s/2 < τ. An edge with a state deeper than that —
    # pressed against an obstacle — is swept.
    step = space.speed(a, b) / n if swept else 0.0
    shallow = problem.world.tolerance - 0.5 * step - SWEEP_SLACK
    pressed = swept and shallow <= 0.0
    for config in states[near]:
        if stop is not None and stop():
            raise Unfinished
        if swept and not pressed and not problem.collides(config, shallow):
            continue
        if problem.collides(config):
            return _repaired(ctx, a, b, config, depth, stop, swept)
        pressed = swept
    if swept and not pressed:
        pressed = problem.collides(a, shallow) or problem.collides(b, shallow)
    if pressed:
        if stop is not None and stop():
            raise Unfinished
        found = sweep(problem.world, space, a, b)
        if found.t is not None:
            deep = space.interpolate(a, b, np.array([found.t]))[0]
            return _repaired(ctx, a, b, deep, depth, stop, swept)
    return [b]


def _repaired(
    ctx: PlanningContext,
    a: np.ndarray,
    b: np.ndarray,
    config: np.ndarray,
    depth: int,
    stop: Callable[[], bool] | None,
    swept: bool,
) -> list[np.ndarray] | None:
    """The certified states after a up to b through `config` (a state of the edge a → b too deep)
    pushed out of the obstacles; None if it cannot be (or `depth` is 0)."""
    problem = ctx.problem
    if depth == 0:
        return None
    fixed, contacts = problem.push_out(config, REPAIR_MOVE)
    if contacts or problem.collides(fixed):  # (the check also sees what push-out does not)
        return None
    left = _certified_edge(ctx, a, fixed, depth - 1, stop, swept)
    right = _certified_edge(ctx, fixed, b, depth - 1, stop, swept)
    return None if left is None or right is None else left + right


#: Safety (m) between a state's clearance and how far a state it vouches for has moved.
CLEARANCE_SLACK = 1e-5


def cleared(
    space: Space, world: PlanningWorld, a: np.ndarray, b: np.ndarray, m: int, states: np.ndarray
) -> np.ndarray:
    """Which `states` — the n − 1 states k / n strictly between a and b, n a multiple of the
    edge's m segments — are collision-free by the clearance of their nearest segment state: each
    segment state's clearance (`World.clearance`, queried only as far as the states half a
    segment away can move, as a wider query costs more) vouches for the states whose every point
    moves less than it (`Space.step_bounds`: `kinematics.Reach` for an object, the band's largest
    point move for a band). Most states of a path lie in free space or a few mm
    off the obstacles, so certification checks only those near contact."""
    n = len(states) + 1
    per = n // m
    ends = np.concatenate([a[None], states, b[None]])
    moved = space.step_bounds(a, b, n, np.arange(per // 2 + 1)) + CLEARANCE_SLACK
    cap = float(moved[-1]) + CLEARANCE_SLACK
    free = np.zeros(n + 1, dtype=bool)
    for k in range(0, n + 1, per):
        span = int(np.searchsorted(moved, world.clearance(ends[k], cap))) - 1  # (−1: none, not even k)
        if span >= 0:
            free[max(k - span, 0) : k + span + 1] = True
    return free[1:-1]
