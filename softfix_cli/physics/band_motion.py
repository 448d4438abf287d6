"""A band's motion: its control points as point masses, its springs as forces, the obstacles as contacts.

The band of `physics.band` moves as N point masses m = M / N (kg) at its free control points
(the fixed ends of an open band never move). Each point feels the force −∇E (`BandModel.gradient`:
gravity m g along −z and the pull k (L − ℓ₀) of each stretched segment) and a damping force
−γ m v, γ = `BandSpec.damping` (1/s: air drag, not the torsion springs' `simulate.joint_damping`,
whose N·m·s/rad mean nothing for a point; it is what settles a band on frictionless obstacles).
A substep of h s is semi-implicit (symplectic) Euler, the damping taken implicitly:

    v ← (v − h ∇E(x) / m) / (1 + h γ),    x ← x + h v.

**Substeps.** ∇E's Jacobian (the springs' Hessian) has no eigenvalue above 4 k: each segment adds
a block [[K, −K], [−K, K]] with ‖K‖ ≤ k (k along the segment, k (1 − ℓ₀/L) across it) and a point
is in at most two segments (Gershgorin). Its fastest mode swings at ω ≤ 2 √(k / m), and symplectic
Euler is stable for ω h < 2; a substep keeps ω h ≤ `SWING` = 1 (half that limit, as `health`
asks of the torsion springs), so a time step `simulate.time_step` = Δt is cut into
⌈Δt · 2 √(k / m)⌉ equal substeps (one for an inextensible band, which has no springs). Near the
obstacles a substep is shortened further so that no point moves further than the band's clearance
plus half its radius: the band's axis then never enters an obstacle within a substep, so no
contact is missed (no tunnelling) and each contact's normal points out of the side it came from.

**Contacts** come from the obstacles' penetrations of the band's capsules (`BandWorld.penetrations`:
depth, normal from the obstacle into the band, the segment j and where along it, t ∈ [0, 1]).
A contact is resolved as a position-based projection: the segment's two end points are pushed
along the normal in proportion to (1 − t, t), by λ (1 − t) and λ t with
λ = (depth − tolerance / 2) / ((1 − t)² + t²), which moves the contact point out to half the
collision tolerance (where `start.resolve_start` frees a rigid start); a fixed end takes no share.
Contacts sharing a point are averaged (Jacobi), and a few rounds re-ask the obstacles. Velocities
lose only the part that points into the obstacle, distributed the same way (an inelastic contact:
the position correction itself adds no velocity, so resting contact does not jitter energy in).
Contacts are frictionless; a moving obstacle pushes the band by position only (its own velocity
is not passed on) and is not pushed back (the band is far lighter than what moves the obstacles).

**Inextensible** bands (no springs) keep every segment at most ℓ₀ by one-sided distance
projection (position-based dynamics): Gauss–Seidel sweeps over the segments (coloured so a sweep
is vectorised), each too long segment shortened to ℓ₀ by moving its free ends equally, and the
velocities set from the corrected positions, v = (x − x_old) / h. Sweeps end when no segment is
longer than ℓ₀ by more than `LENGTH_PRECISION` of it; what remains is removed exactly by blending
the band towards a state where every segment is short enough (the centroid of a closed band; for
an open one the straight line between its ends, cut in proportion to ℓ₀), by the largest share
that keeps every segment within ℓ₀ (each segment's length is convex along the blend, so that share
is the smallest root of one quadratic per segment). No segment is ever longer than ℓ₀ afterwards.

**A band of mass 0** has no dynamics of its own: its state at each instant relaxes its elastic
energy against the obstacles (quasi-statically; gravity does nothing to it). It is simulated as
heavily damped motion of a numerical mass m̃ = 4 k Δt² per point (ω Δt = 1 for the stiffest mode,
or 1 kg when k = 0: nothing then pulls it) with γ̃ = 1 / Δt, in `RELAX_SUBSTEPS` relaxation
substeps per time step: each time step descends the elastic energy (with momentum), so the
recorded frames follow its quasi-static minimum as moving obstacles push it; their kinetic
energy is numerical and not reported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np

from .band import STRETCH_SLACK, BandModel
from .health import SimulationError

#: ω h of the stiffest spring mode in one substep (symplectic Euler is stable below 2; the
#: springs' kink at L = ℓ₀ makes it drift in energy well before that: see the module docstring).
SWING = 0.25
#: The most substeps one time step may need before the springs are refused as too stiff for it.
MAX_SUBSTEPS = 10_000
#: Rounds of contact projection per substep (each re-asks the obstacles for penetrations).
CONTACT_ROUNDS = 4
#: Gauss–Seidel sweeps of the length constraints per projection, and when they may stop (a share
#: of ℓ₀ a segment may still be too long by; the exact blend removes the rest).
LENGTH_SWEEPS = 200
LENGTH_PRECISION = 1e-10
#: Relaxation substeps per time step of a band of mass 0.
RELAX_SUBSTEPS = 8
#: The share of its allowed length a substep's largest move may use near obstacles.
MOVE_SHARE = 0.9


class BandContact(Protocol):
    """A penetration of the band by an obstacle, as `BandWorld.penetrations` gives it."""

    @property
    def depth(self) -> float: ...  # m, > 0
    @property
    def normal(self) -> np.ndarray: ...  # (3,) unit, from the obstacle into the band
    @property
    def segment(self) -> int: ...  # the segment j (vertex j to j + 1 of `BandModel.vertices`)
    @property
    def point(self) -> np.ndarray: ...  # (3,) m, the contact point on the band


class BandObstacles(Protocol):
    """What the motion asks of the obstacles (a `BandWorld`)."""

    @property
    def tolerance(self) -> float: ...  # m, the collision tolerance

    def penetrations(self, x: np.ndarray) -> Sequence[BandContact]: ...
    def clearance(self, x: np.ndarray, cap: float) -> float: ...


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
        obstacles: BandObstacles | None = None,
        place_obstacles: Callable[[float], None] | None = None,
        t0: float = 0.0,
    ) -> None:
        self.model, self.obstacles, self.place_obstacles = model, obstacles, place_obstacles
        self.time_step, self.t0, self.steps = float(time_step), float(t0), 0
        n = model.point_count
        self.x = np.array(x0, dtype=float).reshape(n, 3)
        self.v = np.zeros((n, 3))
        k = 0.0 if model.inextensible else model.stiffness
        #: A band of mass 0 relaxes quasi-statically (see the module docstring).
        self.quasi_static = model.point_mass <= 0.0
        if self.quasi_static:
            self.mass = 4.0 * k * self.time_step**2 / SWING**2 if k > 0 else 1.0
            self.damping = 1.0 / self.time_step
            self.substeps = RELAX_SUBSTEPS
        else:
            self.mass, self.damping = model.point_mass, float(damping)
            need = self.time_step * 2.0 * math.sqrt(k / self.mass) / SWING
            self.substeps = max(1, math.ceil(need - 1e-9))
            if self.substeps > MAX_SUBSTEPS:
                raise SimulationError(
                    f"object.band.stiffness = {k:g} N/m on points of {self.mass:.3g} kg swings at "
                    f"{2 * math.sqrt(k / self.mass):.3g} rad/s and would need {self.substeps} substeps "
                    f"per simulate.time_step = {self.time_step:g} s (at most {MAX_SUBSTEPS}): use a "
                    "shorter time step, a softer band or a heavier one"
                )
        #: The substep h (s) of the springs' rule.
        self.substep = self.time_step / self.substeps
        # Segment j joins vertex j and j + 1; which free points those are (−1: a fixed end).
        vertex = np.arange(model.segment_count + 1)
        points = vertex % n if model.closed else np.where((vertex >= 1) & (vertex <= n), vertex - 1, -1)
        self.start_point, self.end_point = points[:-1], points[1:]
        segments = np.arange(model.segment_count)
        colour = segments % 2
        if model.closed and model.segment_count % 2:
            colour[-1] = 2  # (the closing segment shares point 0 with segment 0)
        self.colours = [segments[colour == c] for c in range(3) if np.any(colour == c)]
        #: A lower bound (m) on the band's distance to the obstacles where it is now (−inf: unknown).
        self.clear = -math.inf
        self.substeps_taken = 0
        self.last_substep = 0.0
        self.queries = 0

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

    def velocities(self) -> np.ndarray:
        """The points' velocities (N, 3) m/s at their positions' instant. Symplectic Euler's v
        belongs half a substep earlier (between the last two positions); half a kick of the
        forces here brings it level, so that the energy it gives has an error of second order
        in ω h, not first."""
        half = 0.5 * self.last_substep
        kick = -self.model.gradient(self.x.reshape(1, -1))[0].reshape(-1, 3) / self.mass
        out: np.ndarray = (self.v + half * kick) / (1.0 + half * self.damping)
        return out

    def kinetic(self) -> float:
        """½ Σ m v² (J; 0 for a band of mass 0, whose velocities are numerical)."""
        if self.quasi_static:
            return 0.0
        v = self.velocities()
        return 0.5 * self.mass * float(np.sum(v * v))

    def mechanical(self) -> float:
        """Potential + elastic + kinetic energy now, J."""
        return self.model.total_one(self.configuration) + self.kinetic()

    def speed(self) -> float:
        """The fastest point's speed, m/s."""
        return float(np.max(np.linalg.norm(self.v, axis=1)))

    # ---- stepping --------------------------------------------------------------------------
    def step(self) -> None:
        """Advance one time step (`time_step` s) in substeps."""
        start, remaining = self.time, self.time_step
        while remaining > 1e-12 * self.time_step:
            h = remaining if remaining <= self.substep * (1 + 1e-9) else self.substep
            remaining -= self._substep(h, start + self.time_step - remaining)
        self.steps += 1

    def _substep(self, h: float, t: float) -> float:
        """One substep of at most h s from time t s; returns the length (s) it took."""
        x0 = self.x
        acceleration = -self.model.gradient(x0.reshape(1, -1))[0].reshape(-1, 3) / self.mass
        for _ in range(60):
            v = (self.v + h * acceleration) / (1.0 + h * self.damping)
            x = x0 + h * v
            move = float(np.max(np.linalg.norm(x - x0, axis=1)))
            allowed = self._allowed_move(move)
            if move <= allowed:
                break
            h *= MOVE_SHARE * allowed / move
        else:
            raise SimulationError(
                f"t = {t:.4f} s: the band moves {move:.3g} m in a substep of {h:.3g} s, more than its "
                f"clearance allows: the simulation diverged — use a shorter simulate.time_step"
            )
        if self.model.inextensible:
            x = self.limit_lengths(x)
            v = (x - x0) / h
        if self.place_obstacles is not None:
            self.place_obstacles(t + h)
            self.clear = -math.inf
        if self.obstacles is not None and move >= self.clear:
            x, v = self._resolve_contacts(x, v, h)
        else:
            self.clear -= move
        self.x, self.v = x, v
        self.substeps_taken += 1
        self.last_substep = h
        return h

    def _allowed_move(self, move: float) -> float:
        """How far (m) a point may move in this substep: anything in free space; near obstacles
        the clearance (asked again when the bound kept is too small) plus half the radius."""
        if self.obstacles is None:
            return math.inf
        half = 0.5 * self.model.radius
        if move > max(self.clear, 0.0) + half:
            self.queries += 1
            self.clear = self.obstacles.clearance(self.configuration, max(8.0 * move, 4.0 * half))
        return max(self.clear, 0.0) + half

    # ---- contacts --------------------------------------------------------------------------
    def _resolve_contacts(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Project the band out of the obstacles and take the inward part off its velocities."""
        assert self.obstacles is not None
        target = 0.5 * self.obstacles.tolerance
        touched = False
        for _ in range(CONTACT_ROUNDS):
            self.queries += 1
            contacts = self.obstacles.penetrations(x.reshape(-1))
            if not contacts:
                break
            touched = True
            segment = np.array([c.segment for c in contacts], dtype=int)
            normal = np.array([c.normal for c in contacts], dtype=float).reshape(-1, 3)
            depth = np.array([c.depth for c in contacts], dtype=float)
            t = self.fractions(x, segment, np.array([c.point for c in contacts], dtype=float).reshape(-1, 3))
            x = self.push(x, segment, t, normal, np.maximum(depth - target, 0.0))
            inward = np.einsum("kj,kj->k", self.along(v, segment, t), normal)
            v = self.push(v, segment, t, normal, np.maximum(-inward, 0.0))
            if self.model.inextensible:
                moved = self.limit_lengths(x)
                v = v + (moved - x) / h
                x = moved
        # (no contact deeper than the tolerance is left: the band is at most that deep)
        self.clear = -math.inf if touched else -self.obstacles.tolerance
        return x, v

    def fractions(self, x: np.ndarray, segment: np.ndarray, point: np.ndarray) -> np.ndarray:
        """Where (t ∈ [0, 1]) along each segment the point nearest to `point` (K, 3) m lies."""
        a, b = self.model.segments(x.reshape(1, -1))
        a, b = a[0, segment], b[0, segment]
        d = b - a
        squared = np.einsum("kj,kj->k", d, d)
        t = np.einsum("kj,kj->k", point - a, d) / np.where(squared > 0, squared, 1.0)
        fraction: np.ndarray = np.clip(np.where(squared > 0, t, 0.5), 0.0, 1.0)
        return fraction

    def along(self, values: np.ndarray, segment: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Per-point values (N, 3) (velocities) interpolated at fraction t of each segment (fixed
        ends count as 0)."""
        a, b = self.start_point[segment], self.end_point[segment]
        at_a = np.where((a >= 0)[:, None], values[np.maximum(a, 0)], 0.0)
        at_b = np.where((b >= 0)[:, None], values[np.maximum(b, 0)], 0.0)
        out: np.ndarray = (1.0 - t)[:, None] * at_a + t[:, None] * at_b
        return out

    def push(
        self, values: np.ndarray, segment: np.ndarray, t: np.ndarray, normal: np.ndarray, amount: np.ndarray
    ) -> np.ndarray:
        """Per-point values (N, 3) changed so that at fraction t of each segment they move by
        `amount` along `normal`: the two ends by λ (1 − t) and λ t, λ = amount / ((1 − t)² + t²)
        (a fixed end takes no share), contacts sharing a point averaged."""
        a, b = self.start_point[segment], self.end_point[segment]
        wa, wb = np.where(a >= 0, 1.0 - t, 0.0), np.where(b >= 0, t, 0.0)
        denominator = wa * wa + wb * wb
        lam = np.where(denominator > 1e-12, amount / np.where(denominator > 1e-12, denominator, 1.0), 0.0)
        delta, count = np.zeros_like(values), np.zeros(len(values))
        for ends, w in ((a, wa), (b, wb)):
            used = (ends >= 0) & (w > 0) & (lam > 0)
            np.add.at(delta, ends[used], (w * lam)[used][:, None] * normal[used])
            np.add.at(count, ends[used], 1.0)
        out: np.ndarray = values + delta / np.maximum(count, 1.0)[:, None]
        return out

    # ---- inextensible bands ----------------------------------------------------------------
    def limit_lengths(self, x: np.ndarray) -> np.ndarray:
        """Points (N, 3) m moved so that no segment is longer than ℓ₀ (see the module docstring)."""
        model, rest = self.model, self.model.rest_length
        p = np.array(x, dtype=float)
        free_a, free_b = self.start_point >= 0, self.end_point >= 0
        for _ in range(LENGTH_SWEEPS):
            worst = 0.0
            for segs in self.colours:
                a, b = model.segments(p.reshape(1, -1))
                d = b[0, segs] - a[0, segs]
                length = np.linalg.norm(d, axis=1)
                excess = length - rest[segs]
                worst = max(worst, float(np.max(excess / rest[segs])))
                long = excess > 0
                if not np.any(long):
                    continue
                segs, d, length, excess = segs[long], d[long], length[long], excess[long]
                fa, fb = free_a[segs].astype(float), free_b[segs].astype(float)
                share = (excess / (fa + fb))[:, None] * d / length[:, None]
                ia, ib = self.start_point[segs], self.end_point[segs]
                p[ia[ia >= 0]] += share[ia >= 0]
                p[ib[ib >= 0]] -= share[ib >= 0]
            if worst <= LENGTH_PRECISION:
                break
        return self._blend_within(p)

    def _blend_within(self, p: np.ndarray) -> np.ndarray:
        """p blended towards a state q whose segments are all within ℓ₀, by the largest share s
        with every segment of q + s (p − q) within ℓ₀ (p itself if it already is)."""
        model, rest = self.model, self.model.rest_length
        lengths = model.segment_lengths(p.reshape(1, -1))[0]
        if np.all(lengths <= rest):
            return p
        if model.closed:
            q = np.broadcast_to(p.mean(axis=0), p.shape)
        else:
            e0, e1 = model.ends
            share = np.cumsum(rest)[:-1] / np.sum(rest)  # (where each free point sits along the line)
            q = e0[None] + share[:, None] * (e1 - e0)[None]
        a_p, b_p = model.segments(p.reshape(1, -1))
        a_q, b_q = model.segments(np.ascontiguousarray(q).reshape(1, -1))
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

    def overstretched(self) -> bool:
        """True if a segment is longer than ℓ₀ (by more than `band.STRETCH_SLACK`) now."""
        limit = self.model.rest_length * (1 + STRETCH_SLACK)
        return bool(np.any(self.model.segment_lengths(self.x.reshape(1, -1))[0] > limit))
