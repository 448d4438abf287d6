"""Saddle refinement: relax the piece of an escape path around its peak towards the saddle.

Method: the simplified string method (E, Ren & Vanden-Eijnden 2007). A window of path states
around the peak is a discrete string of images with fixed ends. Each iteration moves every
interior image by one steepest-descent step of the energy E (J), in the metric of how far the
object's points move, and then re-spaces the images evenly along the string by their point
displacement (m), interpolating between neighbours along the space's own geodesics. Of a string
whose images only slide down and are kept evenly spaced, the highest image tends to the saddle
of E: the lowest possible maximum energy of a path between the ends. The string method was chosen
over a nudged elastic band because its re-spacing needs no spring constant to tune, and an
interpolation between neighbours is an operation every state space already has.

Contact: the caller's `StringOps.admit` decides what becomes of an image whose step ends in
collision (peak descent lifts it straight up out of contact, `PeakDescent._admit`); if it refuses,
the image tries half the step, then keeps its old place. `StringOps.connected` keeps the string a
path: images whose moves would leave an edge between neighbours in collision are put back
(`reconnect`) — without it the images on both sides of a thin obstacle slide down past it and the
string cuts through (the trap of `tests/test_saddle.py`). So the images slide along the obstacles
that hold the object, which is where the saddle of a cage lies.

What is exact: the energy gradient (`EnergyModel.gradient`, analytic). What is not: everything
else. This is a heuristic improver with no convergence claim: a finite number of steps of fixed
images, collisions handled by push-out, states between images never looked at here. It claims
nothing; a relaxed piece replaces the path only after peak descent's own acceptance check, and
the bound comes from the certified path (`refine.certify_edges`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..physics.configuration import JOINTS, POSITION, QUATERNION, quat_from_axis_angle, quat_multiply
from ..physics.kinematics import Reach
from .context import PlanningContext
from .problem import EscapeProblem

#: How much the step grows after an iteration that lowered the string's highest image, and how
#: much it shrinks after one that did not.
GROW = 1.5
SHRINK = 0.5
#: The step never grows beyond this multiple of the first.
MAX_GROWTH = 2.0
#: Of an image that ends in collision, the fractions of its step tried in turn (after push-out).
RETRIES = (0.5,)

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


@dataclass(frozen=True)
class StringOps:
    """What the string method needs of a configuration space, as functions of arrays.

    `energy(configs)` (N,) J; `gradient(configs)` (N, t) J per tangent unit; `move(configs,
    deltas)` the configurations moved by tangent vectors (N, t) (and clipped to the bounds);
    `interpolate(a, b, fractions)` states along the geodesic a → b; `length(a, b)` how far (m) the
    object's points move along a → b; `weights` (t,) how far (m) a point can move per tangent unit
    (1 for a position coordinate, a reach in m/rad for an angle); `admit(old, new)` the state to
    use when an image moves from `old` to `new` (`new` if free, a repaired state, or None to
    refuse the move); `connected(a, b)` whether the edge between neighbouring images a and b is
    free (checked at its own resolution), so that the string stays a path of the free space."""

    energy: Callable[[np.ndarray], np.ndarray]
    gradient: Callable[[np.ndarray], np.ndarray]
    move: Callable[[np.ndarray, np.ndarray], np.ndarray]
    interpolate: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
    length: Callable[[np.ndarray, np.ndarray], float]
    weights: np.ndarray
    admit: Callable[[np.ndarray, np.ndarray], np.ndarray | None]
    connected: Callable[[np.ndarray, np.ndarray], bool] = lambda a, b: True


def descent_steps(gradient: np.ndarray, weights: np.ndarray, step: float) -> np.ndarray:
    """Steepest-descent tangent steps (N, t) for gradients (N, t): −∇E in the metric Σ wᵢ² δᵢ²,
    scaled so that no point moves further than `step` m by the bound Σ wᵢ |δᵢ|."""
    direction = -gradient / (weights * weights)
    size = np.abs(direction) @ weights
    scale = np.where(size > 0, step / np.maximum(size, 1e-300), 0.0)
    steps: np.ndarray = direction * scale[:, None]
    return steps


def respace(images: np.ndarray, ops: StringOps) -> np.ndarray:
    """The string with its interior images moved to equal spacings of point displacement (m)
    along the polyline of `images`, the ends kept; an image whose new place `ops.admit` refuses
    stays where it was (so a string of admitted images stays one)."""
    lengths = np.array([ops.length(a, b) for a, b in zip(images, images[1:])])
    arc = np.concatenate([[0.0], np.cumsum(lengths)])
    if arc[-1] <= 0:
        return images.copy()
    out = images.copy()
    targets = np.linspace(0.0, arc[-1], len(images))
    for k in range(1, len(images) - 1):
        e = int(np.clip(np.searchsorted(arc, targets[k], side="right") - 1, 0, len(lengths) - 1))
        t = (targets[k] - arc[e]) / lengths[e] if lengths[e] > 0 else 0.0
        moved = ops.interpolate(images[e], images[e + 1], np.array([min(max(t, 0.0), 1.0)]))[0]
        admitted = ops.admit(images[k], moved)
        if admitted is not None:
            out[k] = admitted
    return out


def reconnect(before: np.ndarray, after: np.ndarray, ops: StringOps) -> np.ndarray:
    """`after` (a string whose images moved from `before`) with the interior images at both ends of
    every edge that `ops.connected` refuses put back where they were in `before`, until every
    edge of the string is connected (the ends never move, and a string put back entirely is
    `before`)."""
    out = after.copy()
    moved = np.any(out != before, axis=1)
    changed = True
    while changed:
        changed = False
        for k in range(len(out) - 1):
            if (moved[k] or moved[k + 1]) and not ops.connected(out[k], out[k + 1]):
                for m in (k, k + 1):
                    if moved[m]:
                        out[m], moved[m], changed = before[m], False, True
    return out


def _moved(old: np.ndarray, delta: np.ndarray, ops: StringOps) -> np.ndarray:
    """The image `old` moved by the tangent step `delta`, or by a fraction of it (`RETRIES`), as
    `ops.admit` allows; `old` itself if none is admitted."""
    for fraction in (1.0, *RETRIES):
        new = ops.admit(old, ops.move(old[None], fraction * delta[None])[0])
        if new is not None:
            return new
    return old


def relax(
    images: np.ndarray,
    ops: StringOps,
    step: float,
    iterations: int,
    stop: Callable[[], bool] = lambda: False,
) -> np.ndarray:
    """The string `images` (K, d) after at most `iterations` string-method iterations, its ends
    fixed: each moves the interior images by `descent_steps` (starting at `step` m, growing by
    `GROW` (up to `MAX_GROWTH` × `step`) after an iteration that lowered the highest interior
    image and shrinking by `SHRINK`
    after one that did not — which is then undone), then re-spaces them (`respace`); images whose
    move would disconnect the string are put back (`reconnect`). `stop()` is
    asked before each iteration. Returns the best string met (lowest highest image)."""
    images = np.asarray(images, dtype=float)
    largest = MAX_GROWTH * step
    if len(images) < 3:
        return images.copy()
    best = images
    best_peak = float(np.max(ops.energy(images[1:-1])))
    current = images
    for _ in range(iterations):
        if stop():
            break
        inner = current[1:-1]
        deltas = descent_steps(ops.gradient(inner), ops.weights, step)
        moved = np.array([_moved(old, delta, ops) for old, delta in zip(inner, deltas)])
        candidate = reconnect(current, np.concatenate([current[:1], moved, current[-1:]]), ops)
        moved = candidate[1:-1]
        peak = float(np.max(ops.energy(moved)))
        if peak < best_peak:
            best, best_peak = candidate, peak
            step = min(step * GROW, largest)
            current = reconnect(candidate, respace(candidate, ops), ops)
        else:
            step *= SHRINK
            current = best if peak > best_peak else reconnect(candidate, respace(candidate, ops), ops)
    return best


def tangent_weights(reach: Reach, vertical: float = 1.0) -> np.ndarray:
    """`StringOps.weights` for SE(3) × Rⁿ tangent steps (6 + nj,): how far (m) a point of the object
    can move per tangent unit — 1 per m of base shift (`vertical` for the vertical one), twice the
    base's reach per rad of turn (`kinematics.Reach`), each joint's reach per rad (at least 10⁻⁶)."""
    weights = np.concatenate([np.ones(2), [vertical], np.full(3, 2.0 * reach.base), reach.joints])
    floored: np.ndarray = np.maximum(weights, 1e-6)
    return floored


def configuration_move(
    lower: np.ndarray, upper: np.ndarray, joint_lower: np.ndarray, joint_upper: np.ndarray
) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """`StringOps.move` for SE(3) × Rⁿ configurations (N, 7 + nj) and tangent steps (N, 6 + nj):
    the base shifted by (dx, dy, dz) (m) within [`lower`, `upper`], turned about its centre of
    mass by the world rotation vector ω (rad; q ← q(ω) ⊗ q, normalised), the joints turned by Δα
    (rad) within their limits."""

    def move(configs: np.ndarray, deltas: np.ndarray) -> np.ndarray:
        out = np.array(configs, dtype=float)
        out[:, POSITION] = np.clip(out[:, POSITION] + deltas[:, 0:3], lower, upper)
        omega = deltas[:, 3:6]
        angle = np.linalg.norm(omega, axis=1)
        axis = np.where(angle[:, None] > 0, omega / np.maximum(angle, 1e-300)[:, None], [1.0, 0.0, 0.0])
        q = quat_multiply(quat_from_axis_angle(axis, angle), out[:, QUATERNION])
        out[:, QUATERNION] = q / np.linalg.norm(q, axis=1, keepdims=True)
        if deltas.shape[1] > 6:
            out[:, JOINTS] = np.clip(out[:, JOINTS] + deltas[:, 6:], joint_lower, joint_upper)
        return out

    return move


class Descent(Protocol):
    """What the saddle refinement uses of its peak descent (`refine.PeakDescent`): the context,
    the checks counter, the tolerance (m) its new states keep, its edge split and acceptance check."""

    ctx: PlanningContext
    checks: int
    tolerance: float

    def _edge(self, a: np.ndarray, b: np.ndarray, split: int = 1) -> np.ndarray: ...

    def _acceptable(self, start: np.ndarray, piece: np.ndarray, ceiling: float) -> np.ndarray | None: ...


class SaddleRefinement:
    """The saddle-refinement proposal of one peak descent (`refine.PeakDescent`) on an articulated
    object's escape problem: the stretch of path about the peak relaxed by `relax` (images kept
    out of contact by lifts, `_admit`), accepted by the descent's own check (`_acceptable`); its
    collision checks are counted in the descent's `checks`. Off in softfix's runs
    (`SADDLE_EVERY` = 0): it did not lower the fish's or the chains' bounds (issue 36)."""

    def __init__(self, descent: Descent, problem: EscapeProblem) -> None:
        self.descent, self.ctx = descent, descent.ctx
        space = descent.ctx.space
        weights = tangent_weights(problem.world.reach(), SADDLE_DROP_WEIGHT)
        move = configuration_move(problem.lower, problem.upper, problem.joint_lower, problem.joint_upper)
        self.first_step = SADDLE_STEP * problem.world.object_radius()
        self.ops = StringOps(
            energy=problem.world.energy.total,
            gradient=problem.world.energy.gradient,
            move=move,
            interpolate=space.interpolate,
            length=space.speed,
            weights=weights,
            admit=self._admit,
            connected=self._connected,
        )
        self.proposals = 0
        self.accepted = 0

    @staticmethod
    def of(descent: Descent) -> SaddleRefinement | None:
        """The saddle refinement of `descent`'s context for an articulated object's escape problem
        (None otherwise: rigid objects and bands have none)."""
        problem = descent.ctx.problem
        if not isinstance(problem, EscapeProblem) or problem.world.energy.is_rigid:
            return None
        return SaddleRefinement(descent, problem)

    def _connected(self, a: np.ndarray, b: np.ndarray) -> bool:
        """`StringOps.connected`: the segment states strictly between a and b (`_edge`) are
        collision-free."""
        for config in self.descent._edge(a, b)[:-1]:
            self.descent.checks += 1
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
            self.descent.checks += 1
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
        and the string keeps its images out of contact, `SADDLE_TOLERANCE`.)"""
        problem, energy = self.ctx.problem, self.ctx.problem.world.energy
        self.descent.checks += 1
        if not problem.collides(config, tolerance):
            return config
        high = min(most, (ceiling - energy.total_one(config)) / energy.weight)
        if high <= 0:
            return None
        low = 0.0
        lifted = config.copy()
        lifted[2] += high
        self.descent.checks += 1
        if problem.collides(lifted, tolerance):
            return None
        for _ in range(SADDLE_BISECTIONS):
            probe = config.copy()
            probe[2] += 0.5 * (low + high)
            self.descent.checks += 1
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
        images = relax(states[picks], self.ops, self.first_step, SADDLE_ITERATIONS, stop)
        piece = np.concatenate([self.descent._edge(a, b, SADDLE_SPLIT) for a, b in zip(images, images[1:])])
        # The straight edges between images that hug an obstacle cut into it: lift those states.
        for k in range(len(piece) - 1):
            if stop():
                return None
            lifted = self._lifted(piece[k], peak, tolerance=self.descent.tolerance)
            if lifted is None:
                return None
            piece[k] = lifted
        return i, j, piece

    def step(
        self, states: np.ndarray, energies: np.ndarray, stop: Callable[[], bool] = lambda: False
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """One saddle-refinement proposal on the path `states` (energies `energies`, J): the stretch
        about its peak relaxed by the string method (`_relaxed`), accepted by `_acceptable` like any
        other change; the new path and its energies, or None if refused (or without a string)."""
        c = int(np.argmax(energies))
        relaxed = self._relaxed(states, energies, c, stop)
        if relaxed is None:
            return None
        self.proposals += 1
        i, j, piece = relaxed
        piece_energies = self.descent._acceptable(states[i], piece, float(energies[c]))
        if piece_energies is None:
            return None
        self.accepted += 1
        return (
            np.concatenate([states[: i + 1], piece[:-1], states[j:]]),
            np.concatenate([energies[: i + 1], piece_energies, energies[j:]]),
        )
