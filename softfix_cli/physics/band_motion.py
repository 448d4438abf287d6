"""A band's motion: its control points as point masses, its springs as forces, the obstacles as contacts.

The band of `physics.band` moves as N point masses m = M / N (kg) at its free control points
(the fixed ends of an open band never move). Each point feels the force −∇E (`BandModel.gradient`:
gravity m g along −z and the pull k (L − ℓ₀) of each stretched segment) and a damping force
−γ m v, γ = `BandSpec.damping` (1/s: a drag, not the torsion springs' `simulate.joint_damping`,
whose N·m·s/rad mean nothing for a point; it is what settles a band on frictionless obstacles).
A substep of h s is velocity Verlet (kick–drift–kick: symplectic, second order, exact for a free
fall), the damping taken implicitly in each half kick, a = −∇E / m:

    v½ = (v + ½ h a(x)) / (1 + ½ h γ),    x ← x + h v½,    v = (v½ + ½ h a(x)) / (1 + ½ h γ).

**Substeps.** ∇E's Jacobian (the springs' Hessian) has no eigenvalue above 4 k: each segment adds
a block [[K, −K], [−K, K]] with ‖K‖ ≤ k (k along the segment, k (1 − ℓ₀/L) across it) and a point
is in at most two segments (Gershgorin), so the fastest mode swings at ω ≤ 2 √(k / m). Verlet is
stable for ω h < 2, but the springs' kink at L = ℓ₀ (they pull only when stretched) makes any
fixed step drift in energy long before that. Measured (a 4-point band released at 1.5 ℓ₀, no
damping, 50 s): the energy strays by up to 48 % at ω h = 1, 12 % at 0.5 and 8 % at 0.25 (2 % in
the first 8 s). A substep keeps ω h ≤ `SWING` = 0.25: a time step `simulate.time_step` = Δt is cut
into ⌈Δt · 2 √(k / m) / 0.25⌉ equal substeps (one for an inextensible band, which has no
springs). Near the obstacles a substep is shortened further so that no point moves further than
the band's clearance (`BandWorld.clearance`, asked again when the bound kept runs out) plus half
its radius: the band's axis then stays out of the obstacles within a substep, so no contact is
missed (no tunnelling) and each contact's normal points out of the side it came from.

**Contacts** come from the obstacles' penetrations of the band's capsules (`BandWorld.penetrations`:
depth, normal n from the obstacle into the band, the segment j and where along it, t ∈ [0, 1]).
The contact point p_a (1 − t) + p_b t of segment j's end points must move out along n by
depth − tolerance / 2 (to half the collision tolerance, where `start.resolve_start` frees a
rigid start; a fixed end takes no share): a one-sided linear constraint g_c · Δ ≥ need_c, its row
g_c holding (1 − t) n at a and t n at b. A round of projection moves the points as little as
possible (least Σ |Δp|²: the points have one mass) so that every contact found is met — and,
for an inextensible band, every segment is within ℓ₀ — *at once* (`BandProjection.project`):
Newton steps Δ = Jᵀ λ, λ ≥ 0, with J Jᵀ λ = the violations over the active constraints (the
contacts' planes fixed, the segments' lengths linearised again at each step), a constraint whose
λ would be negative (which would have to pull) let go. Solved one after the other instead, a
taut loop hanging on an obstacle loses most of each push: the length projection keeps the
points' centroid, so it takes back all but about k / N of a push on k of N points, and the band
sank through a hook by 8 mm in 0.4 s (issue: configs/band_handle_hook.yaml fell off its hook).
A substep projects once and leaves what remains to the next; before a frame is recorded more
rounds run until no contact is deeper than the tolerance (`BandMotion.settle`), so recorded
frames are free as the analysis's check sees them. Velocities are changed as little as
possible (least Σ |Δv|²) so that no contact point moves inwards and, for an inextensible band,
no segment at its full length (within `TAUT`) lengthens (`BandProjection.stop_inward`, the same
solver): an inelastic contact of the whole band, which never adds kinetic energy (a projection
onto a convex cone), and the position correction itself adds no velocity, so resting contact
does not pump energy in. Contacts are frictionless; a moving obstacle pushes the band by
position only (its own velocity is not passed on) and is not pushed back (its script moves it,
as a robot's motors would against a band this light).

**Inextensible** bands (no springs) keep every segment at most ℓ₀ by one-sided distance
constraints, projected after each drift (position-based dynamics) by the same Newton steps
(`project` with no contacts), the velocities set from the corrected positions,
v½ = (x − x_old) / h, and together with the contacts as above. The steps end when no
constraint is violated by more than `LENGTH_PRECISION` of ℓ₀ (of the radius for a contact);
what remains of the lengths is removed exactly by blending the band towards a state whose
segments are all short enough (a closed band's centroid; for an open one the straight line
between its ends, cut in proportion to ℓ₀), by the largest share that keeps every segment
within ℓ₀ (each segment's length is convex along the blend, so that share is the smallest root
of one quadratic per segment). No segment is ever longer than ℓ₀ afterwards.

**A band of mass 0** has no dynamics of its own: its state at each instant relaxes its elastic
energy against the obstacles (quasi-statically; gravity does nothing to it). It is simulated as
heavily damped motion of a numerical mass m̃ = 4 k Δt² per point (ω Δt = 1 for the stiffest mode,
or 1 kg when k = 0: nothing then pulls it) with γ̃ = 1 / Δt, in `RELAX_SUBSTEPS` relaxation
substeps per time step: each time step descends the elastic energy (with momentum), so the
recorded frames follow its quasi-static minimum as moving obstacles push it; their kinetic
energy is numerical and not reported.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable

import numpy as np

from ..errors import ConfigError, StartInCollisionError
from ..scene.specs import Scene
from .band import BandModel
from .band_world import BandWorld
from .health import SimulationError, energy_limit, speed_limit
from .loading import ObstacleScene
from .motion import scene_scripts, scripted_angles

log = logging.getLogger("softfix")

#: ω h of the stiffest spring mode in one substep (symplectic Euler is stable below 2; the
#: springs' kink at L = ℓ₀ makes it drift in energy well before that: see the module docstring).
SWING = 0.25
#: The most substeps one time step may need before the springs are refused as too stiff for it.
MAX_SUBSTEPS = 10_000
#: Rounds of contact projection (each asks the obstacles again) per substep, before a frame is
#: recorded (`BandMotion.settle`), and for freeing a start.
SUBSTEP_ROUNDS = 1
SETTLE_ROUNDS = 8
FREEING_ROUNDS = 100
#: Newton steps of the length projection, and when they may stop (a share of ℓ₀ a segment may
#: still be too long by; the exact blend removes the rest).
LENGTH_ITERATIONS = 20
LENGTH_PRECISION = 1e-12
#: A segment this share of ℓ₀ short of it or less counts as taut: it may not lengthen.
TAUT = 1e-9
#: Relaxation substeps per time step of a band of mass 0.
RELAX_SUBSTEPS = 8
#: The share of its allowed length a shortened substep's largest move aims at.
MOVE_SHARE = 0.9


class BandProjection:
    """The position-based corrections of one band (see the module docstring): contacts pushed out
    along their normals, velocities' inward parts taken off, segments kept within ℓ₀. Points
    are (N, 3) arrays in m (velocities in m/s)."""

    def __init__(self, model: BandModel) -> None:
        self.model = model
        n = model.point_count
        # Segment j joins vertex j and j + 1: which free points those are (−1: a fixed end).
        vertex = np.arange(model.segment_count + 1)
        points = vertex % n if model.closed else np.where((vertex >= 1) & (vertex <= n), vertex - 1, -1)
        self.start_point, self.end_point = points[:-1], points[1:]

    def rows(self, segment: np.ndarray, t: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Constraint rows (K, 3N): how fast the point at fraction t of each segment moves along
        its unit `direction` (K, 3) per unit move of the free points — (1 − t) d at the
        segment's start point, t d at its end point (a fixed end: none)."""
        n = self.model.point_count
        out = np.zeros((len(segment), n, 3))
        k = np.arange(len(segment))
        a, b = self.start_point[segment], self.end_point[segment]
        for ends, w in ((a, 1.0 - t), (b, t)):
            free = ends >= 0
            np.add.at(out, (k[free], ends[free]), w[free, None] * direction[free])
        flat: np.ndarray = out.reshape(len(segment), 3 * n)
        return flat

    def length_rows(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The segments' lengths L (S,) m at points p (N, 3) and the rows (S, 3N) of −∂L/∂p (a
        unit move of the points along a row shortens that segment by one)."""
        a, b = self.model.segments(p.reshape(1, -1))
        d = (b - a)[0]
        length = np.linalg.norm(d, axis=1)
        u = d / np.where(length > 0, length, 1.0)[:, None]
        count = self.model.segment_count
        # (−u_j at the segment's end, +u_j at its start: the rows of a contact at t = 0 along +u
        # and at t = 1 along −u, added)
        every = np.arange(count)
        rows = self.rows(every, np.zeros(count), u) + self.rows(every, np.ones(count), -u)
        return length, rows

    def project(
        self, x: np.ndarray, rows: np.ndarray | None = None, needs: np.ndarray | None = None
    ) -> np.ndarray:
        """Points x (N, 3) m moved as little as possible (in Σ |Δp|², all points of one mass) so
        that every contact i moves out by at least needs[i] m along its row (rows (K, 3N) of
        `rows`, planes fixed: linear) and, for an inextensible band, no segment is longer than
        ℓ₀ — both at once (see the module docstring)."""
        model = self.model
        n = model.point_count
        p0 = np.array(x, dtype=float).reshape(-1)
        contact_rows = np.zeros((0, 3 * n)) if rows is None else rows
        contact_needs = np.zeros(0) if needs is None else np.asarray(needs, dtype=float)
        p, active = p0.copy(), np.zeros(0, dtype=bool)
        for _ in range(LENGTH_ITERATIONS):
            moved = contact_rows @ (p - p0)
            shortfall = contact_needs - moved
            if model.inextensible:
                length, length_rows = self.length_rows(p.reshape(n, 3))
                excess = length - model.rest_length
            else:
                length_rows, excess = np.zeros((0, 3 * n)), np.zeros(0)
            jacobian = np.vstack([contact_rows, length_rows])
            violation = np.concatenate([shortfall, excess])
            scale = np.concatenate([np.full(len(shortfall), model.radius), model.rest_length[: len(excess)]])
            if not np.any(violation > LENGTH_PRECISION * scale):
                break
            active = (active if len(active) == len(violation) else np.zeros(len(violation), bool)) | (
                violation > 0
            )
            p = p + self.least_push(jacobian, violation, active)
        out = p.reshape(n, 3)
        return self.blend_within(out) if model.inextensible else out

    @staticmethod
    def least_push(jacobian: np.ndarray, needs: np.ndarray, active: np.ndarray) -> np.ndarray:
        """The least step Δ = Jᵀ λ, λ ≥ 0, with (J Δ)_i = needs_i on the `active` rows (updated in
        place: a row whose λ would be negative — which would have to pull — is let go)."""
        lam = np.zeros(0)
        used = np.flatnonzero(active)
        for _ in range(len(jacobian)):
            used = np.flatnonzero(active)
            if not len(used):
                return np.zeros(jacobian.shape[1])
            rows_used = jacobian[used]
            lam = np.linalg.lstsq(rows_used @ rows_used.T, needs[used], rcond=None)[0]
            if np.all(lam >= 0):
                break
            active[used[lam < 0]] = False
        step: np.ndarray = jacobian[used].T @ np.maximum(lam, 0.0)
        return step

    def stop_inward(self, x: np.ndarray, v: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Velocities v (N, 3) m/s with the least change (Σ |Δv|²) that moves no contact (rows
        (K, 3N)) inwards and, for an inextensible band, lengthens no segment at its full length:
        an inelastic contact of the whole band at once (it never adds kinetic energy)."""
        model = self.model
        n = model.point_count
        if model.inextensible:
            length, length_rows = self.length_rows(x)
            taut = length >= model.rest_length * (1.0 - TAUT)
            rows = np.vstack([rows, length_rows[taut]])
        flat = np.array(v, dtype=float).reshape(-1)
        active = np.zeros(len(rows), dtype=bool)
        for _ in range(len(rows) + 1):
            needs = -(rows @ flat)
            violated = needs > 1e-12 * max(1.0, float(np.max(np.abs(flat))))
            if not np.any(violated & ~active):
                break
            active |= violated
            flat = flat + self.least_push(rows, np.where(active, needs, 0.0), active)
        out: np.ndarray = flat.reshape(n, 3)
        return out

    def resolve(
        self, x: np.ndarray, v: np.ndarray | None, obstacles: BandWorld, rounds: int
    ) -> tuple[np.ndarray, np.ndarray | None, int]:
        """Up to `rounds` rounds of contact projection of points x (each asks `obstacles` for the
        penetrations deeper than their tolerance and moves the band, as little as possible,
        so that each is out to half the tolerance along its normal with, for an inextensible
        band, every segment within ℓ₀: `project`), velocities v made to move no contact
        inwards (`stop_inward`). Returns x, v and the contacts the last round found (0: none
        left)."""
        target = 0.5 * obstacles.tolerance
        left = 0
        for _ in range(rounds):
            contacts = obstacles.penetrations(x.reshape(-1))
            left = len(contacts)
            if not contacts:
                break
            segment = np.array([c.segment for c in contacts], dtype=int)
            normal = np.array([c.normal for c in contacts], dtype=float).reshape(-1, 3)
            depth = np.array([c.depth for c in contacts], dtype=float)
            t = np.array([c.t for c in contacts], dtype=float)
            rows = self.rows(segment, t, normal)
            x = self.project(x, rows, np.maximum(depth - target, 0.0))
            if v is not None:
                v = self.stop_inward(x, v, rows)
        return x, v, left

    def limit_lengths(self, x: np.ndarray) -> np.ndarray:
        """Points (N, 3) m moved so that no segment is longer than ℓ₀ (see the module docstring)."""
        return self.project(x)

    def blend_within(self, p: np.ndarray) -> np.ndarray:
        """Points p (N, 3) m blended towards a state q whose segments are all within ℓ₀ (a closed
        band's centroid; the straight line between an open band's ends, cut in proportion to ℓ₀,
        which must not be farther apart than Σ ℓ₀), by the largest share s with every segment of
        q + s (p − q) within ℓ₀; p itself if it already is."""
        model, rest = self.model, self.model.rest_length
        lengths = model.segment_lengths(p.reshape(1, -1))[0]
        if np.all(lengths <= rest):
            return p
        if model.closed:
            q = np.broadcast_to(p.mean(axis=0), p.shape).copy()
        else:
            e0, e1 = model.ends
            share = np.cumsum(rest)[:-1] / np.sum(rest)  # (where each free point sits along the line)
            q = e0[None] + share[:, None] * (e1 - e0)[None]
        a_p, b_p = model.segments(p.reshape(1, -1))
        a_q, b_q = model.segments(q.reshape(1, -1))
        dp, dq = (b_p - a_p)[0], (b_q - a_q)[0]
        step = dp - dq
        qa = np.einsum("sj,sj->s", step, step)
        qb = 2.0 * np.einsum("sj,sj->s", dq, step)
        qc = np.minimum(np.einsum("sj,sj->s", dq, dq) - rest * rest, 0.0)
        root = (-qb + np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))) / np.where(qa > 0, 2.0 * qa, 1.0)
        s = float(np.min(np.where((qa > 0) & (lengths > rest), root, 1.0)))
        s = min(max(s * (1.0 - 1e-12), 0.0), 1.0)
        blended: np.ndarray = q + s * (p - q)
        return blended


class BandMotion:
    """One band moving from configuration `x0` (3N,) m at rest, among `obstacles` (None: free
    space), stepped by `time_step` s with damping rate `damping` (1/s). `place_obstacles(t)`, if
    given, puts moving obstacles where they are at time t s (their script); the clock starts at
    `t0` s. See the module docstring for the integrator and its substep rule."""

    def __init__(
        self,
        model: BandModel,
        x0: np.ndarray,
        time_step: float,
        damping: float,
        obstacles: BandWorld | None = None,
        place_obstacles: Callable[[float], None] | None = None,
        t0: float = 0.0,
    ) -> None:
        self.model, self.obstacles, self.place_obstacles = model, obstacles, place_obstacles
        self.projection = BandProjection(model)
        self.time_step, self.t0, self.steps = float(time_step), float(t0), 0
        n = model.point_count
        self.x = np.array(x0, dtype=float).reshape(n, 3)
        self.v = np.zeros((n, 3))
        k = 0.0 if model.inextensible else model.stiffness
        #: A band of mass 0 relaxes quasi-statically (see the module docstring).
        self.quasi_static = model.point_mass <= 0.0
        if self.quasi_static:
            self.mass = 4.0 * k * self.time_step**2 if k > 0 else 1.0
            self.damping = 1.0 / self.time_step
            self.substeps = RELAX_SUBSTEPS
        else:
            self.mass, self.damping = model.point_mass, float(damping)
            omega = 2.0 * math.sqrt(k / self.mass)
            self.substeps = max(1, math.ceil(self.time_step * omega / SWING - 1e-9))
            if self.substeps > MAX_SUBSTEPS:
                raise SimulationError(
                    f"object.band.stiffness = {k:g} N/m on points of {self.mass:.3g} kg swings at "
                    f"{omega:.3g} rad/s and would need {self.substeps} substeps per simulate.time_step = "
                    f"{self.time_step:g} s (at most {MAX_SUBSTEPS}): use a shorter time step, a softer "
                    "band or a heavier one"
                )
        #: The substep h (s) of the springs' rule (near obstacles a substep may be shorter).
        self.substep = self.time_step / self.substeps
        #: A lower bound (m) on the band's distance to the obstacles where it is now (−inf: unknown).
        self.clear = -math.inf
        self.substeps_taken = 0
        self._kick: np.ndarray | None = None  # (the acceleration at x, kept for the next substep)

    # ---- the clock and the state -----------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s) on the script clock."""
        return self.t0 + self.steps * self.time_step

    @property
    def configuration(self) -> np.ndarray:
        """The band's configuration now (3N,) m."""
        flat: np.ndarray = self.x.reshape(-1).copy()
        return flat

    def kinetic(self) -> float:
        """½ Σ m v² (J; 0 for a band of mass 0, whose velocities are numerical)."""
        return 0.0 if self.quasi_static else 0.5 * self.mass * float(np.sum(self.v * self.v))

    def mechanical(self) -> float:
        """Potential + elastic + kinetic energy now, J."""
        return self.model.total_one(self.configuration) + self.kinetic()

    def speed(self) -> float:
        """The fastest point's speed, m/s (0 for a band of mass 0)."""
        return 0.0 if self.quasi_static else float(np.max(np.linalg.norm(self.v, axis=1)))

    # ---- stepping --------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one time step (`time_step` s) in substeps."""
        start, remaining = self.time, self.time_step
        while remaining > 1e-12 * self.time_step:
            h = remaining if remaining <= self.substep * (1 + 1e-9) else self.substep
            remaining -= self._substep(h, start + self.time_step - remaining)
        self.steps += 1

    def _acceleration(self, x: np.ndarray) -> np.ndarray:
        """−∇E(x) / m (N, 3) m/s² at points x (N, 3) m."""
        out: np.ndarray = -self.model.gradient(x.reshape(1, -1))[0].reshape(-1, 3) / self.mass
        return out

    def _substep(self, h: float, t: float) -> float:
        """One substep of at most h s from time t s; returns the length (s) it took."""
        x0 = self.x
        if self._kick is None:
            self._kick = self._acceleration(x0)
        for _ in range(60):
            half = (self.v + 0.5 * h * self._kick) / (1.0 + 0.5 * h * self.damping)
            x = x0 + h * half
            move = float(np.max(np.linalg.norm(x - x0, axis=1)))
            allowed = self._allowed_move(move)
            if move <= allowed:
                break
            h *= MOVE_SHARE * allowed / move
        else:
            raise SimulationError(
                f"t = {t:.4f} s: the band's points move {move:.3g} m in a substep of {h:.3g} s, more than "
                "they may near the obstacles: the simulation diverged — use a shorter simulate.time_step"
            )
        if self.model.inextensible:
            x = self.projection.limit_lengths(x)
            half = (x - x0) / h
        if self.place_obstacles is not None:
            self.place_obstacles(t + h)
            self.clear = -math.inf
        if self.obstacles is not None and move >= self.clear:
            x, moved, left = self.projection.resolve(x, half, self.obstacles, SUBSTEP_ROUNDS)
            assert moved is not None
            half = moved
            # (no contact deeper than the tolerance found: the band is at most that deep)
            self.clear = -self.obstacles.tolerance if not left else -math.inf
        else:
            self.clear -= move
        self._kick = self._acceleration(x)
        self.x = x
        self.v = (half + 0.5 * h * self._kick) / (1.0 + 0.5 * h * self.damping)
        self.substeps_taken += 1
        return h

    def settle(self) -> int:
        """Finish the contacts of the last substep (which projects once and leaves what remains
        to the next): more rounds, until no contact is deeper than the tolerance or
        `SETTLE_ROUNDS` have run; returns the contacts still deeper (0: the band is free as the
        collision check sees it). Done before a frame is recorded."""
        if self.obstacles is None:
            return 0
        self.x, v, left = self.projection.resolve(self.x, self.v, self.obstacles, SETTLE_ROUNDS)
        assert v is not None
        self.v = v
        self.clear = -self.obstacles.tolerance if not left else -math.inf
        return left

    def _allowed_move(self, move: float) -> float:
        """How far (m) a point may move in this substep: anything in free space; near obstacles
        its clearance (asked again when the bound kept is too small) plus half the radius."""
        if self.obstacles is None:
            return math.inf
        half = 0.5 * self.model.radius
        if move > max(self.clear, 0.0) + half:
            self.clear = self.obstacles.clearance(self.configuration, max(8.0 * move, 4.0 * half))
        return max(self.clear, 0.0) + half


def overstretched_message(model: BandModel, x: np.ndarray) -> str | None:
    """Why configuration x (3N,) m is no state of an inextensible band (its longest segment
    against its ℓ₀), or None when it is one."""
    if not model.overstretched(x)[0]:
        return None
    lengths = model.segment_lengths(x)[0]
    j = int(np.argmax(lengths / model.rest_length))
    rest = model.rest_length[j]
    return (f"segment {j} is {lengths[j]:.6g} m long, longer than its rest_length {rest:.6g} m (an "
            "inextensible band's segments may not stretch)")  # fmt: skip


def free_band(
    model: BandModel, obstacles: BandWorld, x: np.ndarray, max_correction: float
) -> tuple[np.ndarray, float]:
    """A band configuration x (3N,) m that rests slightly inside the obstacles (a recorded pose)
    pushed out by contact projection until no contact is deeper than the collision tolerance;
    returns it and the farthest any point moved (m). StartInCollisionError when it cannot be
    freed, or only by moving a point more than `max_correction` m (more than resting contact
    explains), or (ConfigError) when it is no state of an inextensible band."""
    x = np.asarray(x, dtype=float).reshape(-1)
    why = overstretched_message(model, x)
    if why:
        raise ConfigError(why)
    projection = BandProjection(model)
    points = x.reshape(-1, 3)
    freed, _, left = projection.resolve(points, None, obstacles, FREEING_ROUNDS)
    shift = float(np.max(np.linalg.norm(freed - points, axis=1)))
    if left or shift > max_correction:
        contacts = obstacles.penetrations(x)
        deepest = max(contacts, key=lambda c: c.depth, default=None)
        depth, name = (deepest.depth, deepest.obstacle) if deepest else (0.0, "?")
        raise StartInCollisionError(
            f"the band penetrates obstacle '{name}' by {depth:.4g} m; freeing it needs more than "
            f"max_start_correction = {max_correction:g} m (more than a resting contact explains)"
        )
    return freed.reshape(-1), shift


def obstacle_script(world: ObstacleScene, scene: Scene) -> Callable[[float], None] | None:
    """What places the scene's moving obstacles at time t s (None: none moves): their joints on
    their script (`motion.scripted_angles` of `motion.scene_scripts`), set directly — a band
    cannot push an obstacle, so nothing makes it lag its script as PyBullet's motors do."""
    scripts = scene_scripts(world, scene, hold_others=False)
    if not scripts:
        return None
    configs = world.obstacle_configurations()
    index = [world.obstacles.index(script.body) for script in scripts]

    def place(t: float) -> None:
        for i, script in zip(index, scripts):
            configs[i][7:] = scripted_angles(script.start, script.keys, t)
        world.set_obstacles(configs)

    return place


class BandHealth:
    """Is this band simulation physics? Checked at every recorded frame: the points are finite
    and no faster than falling from the start explains (`health.speed_limit`); the mechanical
    energy has not grown beyond `health.energy_limit` when no obstacle moves (nothing else does
    work on the band); no contact is deeper than `analyze.max_start_correction`; an
    inextensible band is within its lengths. Tunnelling within a step cannot happen (see the
    substep rule), so no step is swept."""

    def __init__(self, motion: BandMotion, world: BandWorld, scene: Scene, moving: bool) -> None:
        self.motion, self.world, self.scene, self.moving = motion, world, scene, moving
        x = motion.configuration
        lowest = float(world.obstacle_aabb()[0][2]) if world.obstacles else float(np.min(x[2::3]))
        self.radius = world.object_radius()
        self.max_speed = speed_limit(scene.gravity, float(np.max(x[2::3])) - lowest, self.radius)
        self.energy0 = motion.mechanical()
        self.fallen = False

    def frame(self, number: int, time: float) -> None:
        """SimulationError if recorded frame `number` (at `time` s) is not physics."""
        motion, at = self.motion, f"frame {number} (t = {time:.3f} s)"
        speed = motion.speed()
        if not (np.all(np.isfinite(motion.x)) and math.isfinite(speed)) or speed > self.max_speed:
            raise SimulationError(
                f"{at}: the band's points move at {speed:.3g} m/s, faster than anything in the scene "
                f"explains (< {self.max_speed:.3g} m/s): the simulation diverged — check object.band's "
                "stiffness and mass and simulate.time_step"
            )
        energy = motion.mechanical()
        if not self.moving and energy > energy_limit(self.energy0):
            raise SimulationError(
                f"{at}: the band's energy grew from {self.energy0:.4g} J to {energy:.4g} J with no work "
                "done on it: the simulation diverged — use a shorter simulate.time_step or a softer band"
            )
        x = motion.configuration
        why = overstretched_message(motion.model, x)
        if why:
            raise SimulationError(f"{at}: {why}: the length projection failed")
        if not self.fallen and self.world.obstacles:
            top = float(np.max(x[2::3])) + motion.model.radius
            lowest = float(self.world.obstacle_aabb()[0][2])
            if top < lowest:  # (physics, not an error: it may have slid off; said once)
                self.fallen = True
                log.warning("%s: the band is below every obstacle (its top at z = %.3g m, their lowest point "
                            "z = %.3g m): it fell off or through them, and its escape energy is 0 J",
                            at, top, lowest)  # fmt: skip
        depth, name = self.world.deepest(x)
        if depth > self.scene.analyze.max_start_correction:
            raise SimulationError(
                f"{at}: the band is {depth:.3g} m inside obstacle '{name}', deeper than a resting contact "
                f"(analyze.max_start_correction = {self.scene.analyze.max_start_correction:g} m): the "
                "simulation let it through — use a shorter simulate.time_step"
            )
