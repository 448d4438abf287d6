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

import numpy as np

from ..physics.configuration import JOINTS, POSITION, QUATERNION, quat_from_axis_angle, quat_multiply

#: How much the step grows after an iteration that lowered the string's highest image, and how
#: much it shrinks after one that did not.
GROW = 1.5
SHRINK = 0.5
#: The step never grows beyond this multiple of the first.
MAX_GROWTH = 2.0
#: Of an image that ends in collision, the fractions of its step tried in turn (after push-out).
RETRIES = (0.5,)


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
