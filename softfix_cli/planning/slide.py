"""Contact slides: peak descent's proposal that slides the stretch of an articulated object's
escape path about its peak down along the obstacles the object touches.

A caged chain crosses its cage (a bowl's rim, a wall) draped over it, pressed against it by
gravity: the saddle of its escape lies *in contact*. Random detours (`refine.PeakDescent`) find
it slowly in 17 dimensions, and a descent that must keep clear of the obstacles (the string
method of `saddle`) cannot reach it. A slide moves each state of a window of path states about
the peak by the steepest descent of the energy E (J) *within the tangent cone of its contacts*:

    d = argmin ‖d + ∇E‖_W   subject to   nₖ · Jₖ d ≥ 0 for every active contact k,   ⟨τ, d⟩_W = 0,

where Jₖ is the Jacobian (m per tangent unit) of the object's point of contact k, nₖ the unit
normal from the obstacle into the object (so nₖ · Jₖ d is the first-order change of that
contact's distance), τ the path's direction through the state, and W = diag(w²) the metric of
how far the object's points move (w: 1 per m of base shift, a reach in m per rad of turn).
Removing τ keeps a state from merely sliding along the path (which lowers nothing: the peak is
the highest state *along* the path); what is left moves the crossing itself sideways and down, as
the string method's re-spacing does. A contact is active when the step could take it deeper than
`SLIDE_DEPTH` tolerances (the collision check lets the object sink up to one tolerance, and a
path's crossing lies there); a joint at a limit always adds the constraint that it does not pass
it. The step is then scaled to the current step size, and a contact it would still take too deep
(first order) is lifted back by the least such move in W. The cone projection is exact (Moreau's
decomposition, solved by non-negative least squares); the Jacobians are forward differences of
the forward kinematics.

What is not exact: the constraints are first order (a curved obstacle is penetrated a little by a
finite step) and only contacts within a small distance are asked about. So a slide claims
nothing: the slid states become a detour that peak descent accepts by its own check (every new
state below the peak and collision-free, the states between checked), and the bound comes from
the certified path. A two-link chain straddling a wall reaches the closed-form saddle within 2 %
(`tests/test_slide.py`); what slides do for the fish and the chains is measured in
`benchmarks/studies/issue36_slides.md`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import nnls

from ..physics.configuration import JOINTS, POSITION, QUATERNION, quat_conjugate, quat_multiply, quat_rotate
from ..physics.kinematics import Chain, link_com_frames
from ..physics.world import World
from .problem import EscapeProblem
from .saddle import configuration_move, tangent_weights

#: Every `SLIDE_EVERY`-th peak-descent proposal is a slide (0: never), for articulated objects.
SLIDE_EVERY = 3
#: Largest number of path states on each side of the peak that one slide moves.
SLIDE_WINDOW = 10
#: Contacts within this many collision tolerances (plus the step) of touching are asked about.
SLIDE_REACH = 2.0
#: How deep (in collision tolerances) a slide lets a contact go: the path's states may lie up to
#: one tolerance deep, and a little is left for the states between them.
SLIDE_DEPTH = 0.98
#: A slide's first step (m of point displacement), as a fraction of the object's reach; the step
#: grows by `GROW` after an accepted slide and shrinks by `SHRINK` after a refused one, between
#: the tolerance / `SMALLEST` and the first step × `LARGEST`.
SLIDE_STEP = 0.01
GROW, SHRINK = 1.5, 0.5
SMALLEST, LARGEST = 20.0, 2.0
#: Forward-difference step (tangent units) of the contact points' Jacobians.
JACOBIAN_STEP = 1e-6


def tangent_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The tangent vector (6 + nj) that takes configuration a to b in the convention of
    `saddle.configuration_move`: base shift (m), world rotation vector of q_b ⊗ q_a⁻¹ (rad), joint
    changes (rad)."""
    rel = quat_multiply(b[QUATERNION], quat_conjugate(a[QUATERNION]))
    if rel[3] < 0:
        rel = -rel
    sin_half = float(np.linalg.norm(rel[:3]))
    angle = 2.0 * np.arctan2(sin_half, rel[3])
    omega = rel[:3] * (angle / sin_half) if sin_half > 1e-12 else 2.0 * rel[:3]
    return np.concatenate([b[POSITION] - a[POSITION], omega, b[JOINTS] - a[JOINTS]])


def cone_projection(x: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The Euclidean projection of x (t,) onto the cone {u : rows u ≥ 0} (rows (K, t)).

    Exact by Moreau's decomposition: x = P_C(x) + P_C°(x), the polar cone C° = {−rowsᵀ λ : λ ≥ 0},
    so P_C(x) = x + rowsᵀ λ* with λ* = argmin_{λ ≥ 0} ‖x + rowsᵀ λ‖ (non-negative least squares)."""
    if len(rows) == 0:
        return x.copy()
    lam, _ = nnls(rows.T, -x)
    projected: np.ndarray = x + rows.T @ lam
    return projected


def slide_direction(
    gradient: np.ndarray, weights: np.ndarray, rows: np.ndarray, along: np.ndarray
) -> np.ndarray:
    """The steepest descent (t,) of E with gradient `gradient` (t,) in the metric diag(weights²),
    within the cone {d : rows d ≥ 0} and W-orthogonal to `along` (t,; zero: no such constraint):
    the problem of the module docstring, solved exactly in whitened coordinates u = weights ⊙ d."""
    x = -gradient / weights
    b = rows / weights
    t = along * weights
    size = float(np.linalg.norm(t))
    if size > 0:
        t = t / size
        x = x - t * (t @ x)
        b = b - np.outer(b @ t, t)
    u = cone_projection(x, b) if len(b) else x
    direction: np.ndarray = u / weights
    return direction


def point_jacobians(
    chain: Chain,
    move: Callable[[np.ndarray, np.ndarray], np.ndarray],
    config: np.ndarray,
    links: np.ndarray,
    points: np.ndarray,
) -> np.ndarray:
    """Jacobians (K, 3, t) in m per tangent unit of the world points `points` (K, 3; m) fixed to
    the links of `chain` `links` (K,; 0 the base) at `config`, by forward differences of
    `link_com_frames` under `move` (`saddle.configuration_move`)."""
    t = 6 + chain.dof_count
    configs = np.concatenate([config[None], move(np.repeat(config[None], t, 0), JACOBIAN_STEP * np.eye(t))])
    positions, orientations = link_com_frames(chain, configs)
    centre, q = positions[0, links], orientations[0, links]
    local = quat_rotate(quat_conjugate(q), points - centre)  # (K, 3) in each link's centre-of-mass frame
    moved = positions[1:, links] + quat_rotate(
        orientations[1:, links], np.broadcast_to(local, (t, *local.shape))
    )
    jac: np.ndarray = np.moveaxis((moved - points[None]) / JACOBIAN_STEP, 0, -1)  # (K, 3, t)
    return jac


class ContactSlide:
    """The contact-slide proposal of one peak descent on an articulated object's escape problem
    (module docstring). `slid_window(states, i, j)` returns the states between i and j slid (or
    None), `propose(states, c)` one state slid; `accepted` / `refused` tell it how its last
    window fared, which sets the next step (m). `proposals` / `successes` count states slid and
    windows accepted."""

    def __init__(self, problem: EscapeProblem) -> None:
        self.problem = problem
        self.world: World = problem.world
        self.weights = tangent_weights(self.world.reach())
        self.move = configuration_move(problem.lower, problem.upper, problem.joint_lower, problem.joint_upper)
        self.first = SLIDE_STEP * self.world.object_radius()
        self.step = self.first
        self.smallest = self.world.tolerance / SMALLEST
        self.proposals = 0
        self.successes = 0

    @staticmethod
    def of(problem: object) -> ContactSlide | None:
        """The slide of an articulated object's escape problem (None for rigid objects and bands)."""
        if not isinstance(problem, EscapeProblem) or problem.world.energy.is_rigid or SLIDE_EVERY == 0:
            return None
        return ContactSlide(problem)

    def constraints(self, config: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rows (K, t) of the tangent cone at `config` and their gaps (K,): nₖ · Jₖ and the true
        signed distance (m) for every contact with the obstacles within `SLIDE_REACH` tolerances
        plus the step of touching; ∓ e_j and +inf for a joint at its upper / lower limit."""
        world, problem = self.world, self.problem
        near = SLIDE_REACH * world.tolerance + self.step
        links, points, normals, distances = world.contacts_within(config, near)
        rows, gaps = [], [distances]
        if len(links):
            jac = point_jacobians(world.chain, self.move, config, links, points)
            rows.append(np.einsum("kd,kdt->kt", normals, jac))
        alpha = config[JOINTS]
        t = 6 + len(alpha)
        upper = np.flatnonzero(alpha >= problem.joint_upper - 1e-9)
        lower = np.flatnonzero(alpha <= problem.joint_lower + 1e-9)
        at_limit = [*(-np.eye(t)[6 + j] for j in upper), *(np.eye(t)[6 + j] for j in lower)]
        if at_limit:
            rows.append(np.array(at_limit))
            gaps.append(np.full(len(at_limit), np.inf))
        return (np.concatenate(rows) if rows else np.zeros((0, t))), np.concatenate(gaps)

    def slid_window(self, states: np.ndarray, i: int, j: int) -> np.ndarray | None:
        """The states strictly between `states[i]` and `states[j]`, each slid as `propose` slides a
        peak (one without a descent direction stays), or None if none moves."""
        out = states[i + 1 : j].copy()
        moved = False
        for k in range(i + 1, j):
            slid = self.propose(states, k)
            if slid is not None:
                out[k - i - 1], moved = slid, True
        return out if moved else None

    def propose(self, states: np.ndarray, c: int) -> np.ndarray | None:
        """The peak state `states[c]` slid by the current step (m of point displacement, by the
        bound Σ wᵢ |dᵢ|) along `slide_direction`, then lifted out along the contact normals (the
        least such move in the metric W, to first order) where the step would take a contact
        deeper than `SLIDE_DEPTH` tolerances; None where it has no descent direction."""
        config = states[c]
        along = tangent_between(states[max(c - 1, 0)], states[min(c + 1, len(states) - 1)])
        gradient = self.world.energy.gradient(config[None])[0]
        rows, gaps = self.constraints(config)
        floor = -SLIDE_DEPTH * self.world.tolerance
        # A contact that a step cannot take below the floor does not constrain the direction (a
        # joint limit always does); one that the scaled step would take below it is lifted back.
        active = (gaps - floor < self.step) | np.isinf(gaps)
        direction = slide_direction(gradient, self.weights, rows[active], along)
        size = float(np.abs(direction) @ self.weights)
        if not size > 0:
            return None
        self.proposals += 1
        delta = (self.step / size) * direction
        predicted = gaps + rows @ delta
        short = predicted < floor
        if np.any(short):
            a = rows[short] / self.weights**2  # (the least W-norm move d with rows d = r is W⁻¹ Aᵀ μ)
            mu = np.linalg.lstsq(rows[short] @ a.T, floor - predicted[short], rcond=None)[0]
            delta = delta + a.T @ mu
        moved: np.ndarray = self.move(config[None], delta[None])[0]
        return moved

    def accepted(self) -> None:
        """The last proposal was accepted: grow the step."""
        self.successes += 1
        self.step = min(self.step * GROW, LARGEST * self.first)

    def refused(self) -> None:
        """The last proposal was refused: shrink the step."""
        self.step = max(self.step * SHRINK, self.smallest)
