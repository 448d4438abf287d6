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

For articulated objects a further proposal (`PeakDescent.saddle_step`, every `SADDLE_EVERY`-th,
off by default: it did not lower the fish's or the chains' bounds in the measurements of issue
36) relaxes the stretch about the peak with the string method (`saddle.relax`, along the analytic
energy gradient) and is accepted by the same check as every other change.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .context import PlanningContext
from .kinds import PlanningWorld, Space
from .problem import EscapeProblem
from .saddle import StringOps, configuration_move, relax

#: Largest number of path states on each side of the peak that one change replaces.
WINDOW = 4
#: Fraction of proposals that try a straight shortcut instead of a detour.
SHORTCUT_SHARE = 0.2
#: The smallest step is the checking segment divided by this (saddles are found finer than edges
#: are checked).
MIN_STEP_DIVISOR = 50
#: Descent presses paths against the obstacles at the saddle, where the states between two
#: checked ones may sink deeper than the checked ones. So the states it adds keep this fraction of
#: the collision tolerance clear, and the `CERTIFICATE_REFINE` - 1 states between each two (those
#: `softfix verify` re-checks) are checked against the full tolerance.
MARGIN = 0.5
CERTIFICATE_REFINE = 10
#: Consecutive failures at the smallest step after which the path counts as converged.
STALL = 1000
#: Saddle refinement (`saddle.relax`, articulated objects only): every `SADDLE_EVERY`-th proposal
#: (0: never) relaxes the stretch of path about the peak that stays above the peak less
#: `SADDLE_DROP` of its rise, as images every `SADDLE_SPACING` states (at most `SADDLE_IMAGES`),
#: for `SADDLE_ITERATIONS` string iterations, starting with steps of `SADDLE_STEP` × the object's
#: reach (m).
SADDLE_EVERY = 0
SADDLE_DROP = 0.2
SADDLE_SPACING = 2
SADDLE_IMAGES = 81
SADDLE_ITERATIONS = 8
SADDLE_STEP = 0.01
#: The string's steps move the base vertically this many times less than the metric of point
#: displacement would (the images rather settle: `_admit`), as gravity presses a caged object onto
#: what holds it and most of a straight drop is undone by the lift out of contact.
SADDLE_DROP_WEIGHT = 10.0
#: The string keeps its images and the states between them this deep (m) in the obstacles at
#: most: not at all, so that the states between them (at `CERTIFICATE_REFINE`), which sink deeper
#: around a corner, stay within the tolerance.
SADDLE_TOLERANCE = 0.0
#: The relaxed piece's edges are split this much finer than checking segments (its states then
#: follow the obstacles closely enough for the states between them).
SADDLE_SPLIT = 3
#: How often the lift that frees an image in collision is bisected.
SADDLE_BISECTIONS = 3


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
        self.saddle = self._string_ops()
        self.saddle_proposals = 0
        self.saddle_accepted = 0

    def _string_ops(self) -> StringOps | None:
        """The string method's operations on this context's space, for an articulated object's
        escape problem (None otherwise: rigid objects and bands have no saddle refinement)."""
        problem, space = self.ctx.problem, self.ctx.space
        if not isinstance(problem, EscapeProblem) or problem.world.energy.is_rigid:
            return None
        reach = problem.world.reach()
        weights = np.concatenate(
            [np.ones(2), [SADDLE_DROP_WEIGHT], np.full(3, 2.0 * reach.base), reach.joints]
        )
        move = configuration_move(problem.lower, problem.upper, problem.joint_lower, problem.joint_upper)
        self._saddle_step = SADDLE_STEP * problem.world.object_radius()
        return StringOps(
            energy=problem.world.energy.total,
            gradient=problem.world.energy.gradient,
            move=move,
            interpolate=space.interpolate,
            length=space.speed,
            weights=np.maximum(weights, 1e-6),
            admit=self._admit,
            connected=self._connected,
        )

    def _connected(self, a: np.ndarray, b: np.ndarray) -> bool:
        """`StringOps.connected`: the segment states strictly between a and b (`_edge`) are
        collision-free."""
        for config in self._edge(a, b)[:-1]:
            self.checks += 1
            if self.ctx.problem.collides(config, SADDLE_TOLERANCE):
                return False
        return True

    def _admit(self, old: np.ndarray, new: np.ndarray) -> np.ndarray | None:
        """`StringOps.admit`: `new`, lifted if it must be (`_lifted`) by at most twice the move's
        point displacement plus the tolerance, and to below `old`'s energy, else None; a free
        `new` is then settled: lowered by as much of that distance (m) as keeps it within
        `SADDLE_TOLERANCE` (bisected `SADDLE_BISECTIONS` times)."""
        energy = self.ctx.problem.world.energy
        most = 2.0 * self.ctx.space.speed(old, new) + self.ctx.problem.world.tolerance
        lifted = self._lifted(new, energy.total_one(old), most)
        if lifted is None or lifted is not new:
            return lifted
        low, high = 0.0, most  # (lowered by low is free)
        for _ in range(SADDLE_BISECTIONS):
            probe = new.copy()
            probe[2] -= high if low == 0.0 and high == most else 0.5 * (low + high)
            drop = new[2] - probe[2]
            self.checks += 1
            if self.ctx.problem.collides(probe, SADDLE_TOLERANCE):
                high = drop
            else:
                low = drop
                if drop == most:
                    break
        settled = new.copy()
        settled[2] -= low
        settled[2] = max(settled[2], float(self.ctx.problem.lower[2]))
        return settled

    def _lifted(
        self, config: np.ndarray, ceiling: float, most: float = np.inf, tolerance: float = SADDLE_TOLERANCE
    ) -> np.ndarray | None:
        """`config` if it is no deeper than `tolerance` (m) in the obstacles; else `config` lifted
        straight up (against gravity, which is what holds a caged object against its obstacles) by
        a lift (m) that clears it,
        bisected `SADDLE_BISECTIONS` times between 0 and `most` m or the lift that would reach
        `ceiling` (J); else None. (`push_out` is no help here: it stops half the tolerance deep,
        which the `MARGIN` check refuses.)"""
        problem, energy = self.ctx.problem, self.ctx.problem.world.energy
        self.checks += 1
        if not problem.collides(config, tolerance):
            return config
        high = min(most, (ceiling - energy.total_one(config)) / energy.weight)
        if high <= 0:
            return None
        low = 0.0
        lifted = config.copy()
        lifted[2] += high
        self.checks += 1
        if problem.collides(lifted, tolerance):
            return None
        for _ in range(SADDLE_BISECTIONS):
            probe = config.copy()
            probe[2] += 0.5 * (low + high)
            self.checks += 1
            if problem.collides(probe, tolerance):
                low = 0.5 * (low + high)
            else:
                high, lifted = 0.5 * (low + high), probe
        return lifted

    def _relaxed(
        self, states: np.ndarray, energies: np.ndarray, c: int, stop: Callable[[], bool]
    ) -> tuple[int, int, np.ndarray] | None:
        """The stretch i..j about the peak c whose energies stay above the peak less `SADDLE_DROP`
        of its rise over the start, as images (evenly spaced states of it, `SADDLE_SPACING`
        apart or at most `SADDLE_IMAGES`) relaxed by the string method: (i, j, piece — the
        states after i up to and including j, the images' edges split into checking segments,
        each lifted clear if it must be), or None without a string or when a state cannot be
        lifted clear below the peak."""
        if self.saddle is None:
            return None
        peak = float(energies[c])
        level = peak - SADDLE_DROP * (peak - self.ctx.problem.start_energy)
        below = np.flatnonzero(energies < level)
        left, right = below[below < c], below[below > c]
        i = int(left[-1]) if left.size else 0
        j = int(right[0]) if right.size else len(states) - 1
        count = min(max((j - i) // SADDLE_SPACING + 1, 3), SADDLE_IMAGES)
        picks = np.unique(np.round(np.linspace(i, j, count)).astype(int))
        if len(picks) < 3:
            return None
        images = relax(states[picks], self.saddle, self._saddle_step, SADDLE_ITERATIONS, stop)
        piece = np.concatenate([self._edge(a, b, SADDLE_SPLIT) for a, b in zip(images, images[1:])])
        # The straight edges between images that hug an obstacle cut into it: lift those states.
        for k in range(len(piece) - 1):
            if stop():
                return None
            lifted = self._lifted(piece[k], peak, tolerance=self.tolerance)
            if lifted is None:
                return None
            piece[k] = lifted
        return i, j, piece

    def saddle_step(
        self, states: np.ndarray, energies: np.ndarray, stop: Callable[[], bool] = lambda: False
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """One saddle-refinement proposal on the path `states` (energies `energies`, J): the stretch
        about its peak relaxed by the string method (`_relaxed`), accepted by `_acceptable` like any
        other change; the new path and its energies, or None if refused (or without a string)."""
        c = int(np.argmax(energies))
        relaxed = self._relaxed(states, energies, c, stop)
        if relaxed is None:
            return None
        self.saddle_proposals += 1
        i, j, piece = relaxed
        piece_energies = self._acceptable(states[i], piece, float(energies[c]))
        if piece_energies is None:
            return None
        self.saddle_accepted += 1
        return (
            np.concatenate([states[: i + 1], piece[:-1], states[j:]]),
            np.concatenate([energies[: i + 1], piece_energies, energies[j:]]),
        )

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
        its new states below `ceiling` (J) and `MARGIN` clear, and the `CERTIFICATE_REFINE`
        states between each two collision-free (the states `softfix verify` will check)."""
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
                relaxed = self.saddle_step(states, energies, lambda: clock() >= deadline)
                if relaxed is not None:
                    states, energies = relaxed
                    continue
            i = max(c - int(rng.integers(1, WINDOW + 1)), 0)
            j = min(c + int(rng.integers(1, WINDOW + 1)), len(states) - 1)
            if rng.random() < SHORTCUT_SHARE:
                piece = self._edge(states[i], states[j])
            else:
                via = self.ctx.space.perturb(states[c], step, rng)
                piece = np.concatenate([self._edge(states[i], via), self._edge(via, states[j])])
            piece_energies = self._acceptable(states[i], piece, float(energies[c]))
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
) -> np.ndarray | None:
    """The path with every state `softfix verify` will check collision-free, or None
    (`certify_edges`: which edges failed)."""
    return certify_edges(ctx, states, memo, stop).path


def certify_edges(
    ctx: PlanningContext,
    states: np.ndarray,
    memo: dict[bytes, list[np.ndarray] | None] | None = None,
    stop: Callable[[], bool] | None = None,
) -> Certificate:
    """Certify a path: every state `softfix verify` will check collision-free.

    Planners check an edge only at its segment states; between them an object sliding along a
    surface can sink a little deeper than the tolerance. Each edge is checked at the certificate
    resolution (`CERTIFICATE_REFINE` states per segment); a state found too deep is pushed out
    along the contact normal (`push_out`, at most `REPAIR_MOVE` m) and becomes a waypoint, and
    the two new edges are checked the same way. Every edge is certified, also after one has
    failed, so that the certificate names all the edges a planner must not use again. `memo`
    keeps each edge's outcome for the next call (successive paths of one search share most of
    their edges). `stop()` is asked before every collision query; once it holds, `Unfinished` is
    raised (the memo keeps only edges certified to the end).
    """
    memo = {} if memo is None else memo
    out, failed = [states[0]], []
    for i, (a, b) in enumerate(zip(states, states[1:])):
        key = a.tobytes() + b.tobytes()
        if key not in memo:
            memo[key] = _certified_edge(ctx, a, b, REPAIR_DEPTH, stop)
        edge = memo[key]
        if edge is None:
            failed.append(i)
        elif not failed:
            out.extend(edge)
    return Certificate(None if failed else np.array(out), tuple(failed))


def _certified_edge(
    ctx: PlanningContext, a: np.ndarray, b: np.ndarray, depth: int, stop: Callable[[], bool] | None = None
) -> list[np.ndarray] | None:
    """States after a up to b, with repaired states inserted; None if a repair fails."""
    problem, space = ctx.problem, ctx.space
    m = space.segment_count(a, b)
    n = CERTIFICATE_REFINE * m
    states = space.interpolate(a, b, np.arange(1, n) / n)
    if stop is not None and stop():
        raise Unfinished
    for config in states[~cleared(space, problem.world, a, b, m, states)]:
        if stop is not None and stop():
            raise Unfinished
        if not problem.collides(config):
            continue
        if depth == 0:
            return None
        fixed, contacts = problem.push_out(config, REPAIR_MOVE)
        if contacts or problem.collides(fixed):  # (the check also sees what push-out does not)
            return None
        left = _certified_edge(ctx, a, fixed, depth - 1, stop)
        right = _certified_edge(ctx, fixed, b, depth - 1, stop)
        return None if left is None or right is None else left + right
    return [b]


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
