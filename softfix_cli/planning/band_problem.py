"""The escape problem of a band: start, goal region, search bounds and collision, without OMPL.

A band's configuration is x ∈ R³ᴺ, its N free control points (`physics.band`); it collides as
capsules about its segments (`physics.band_world`); its energy E(x) = g Σ mᵢ zᵢ + Σⱼ ½ k
max(0, Lⱼ − ℓ₀ⱼ)² is convex in x.

**The goal region.** Let G be the obstacles' axis-aligned bounds inflated by the band's radius r
and the collision tolerance τ. The band is escaped when it is *clear of G on one side*: every
control point (and, for an open band, both fixed ends) lies beyond one face of G — any of the six
faces for a closed band; for an open band (its ends fixed in the world) one of the four sides or
the bottom, and only a face both its ends lie beyond. Beyond a face nothing can touch the band:
the half-space H beyond it is convex and holds no obstacle, and the band's segments, convex
combinations of points in H, lie in H at least r + τ from every obstacle.

*Theorem.* From a state x in the goal region the band reaches, without ever raising its energy,
(closed band) states arbitrarily far from the obstacles, or (open band) the minimum of E over the
whole space without obstacles — its free rest state: it has slipped off. *Proof.* A closed band
moves level along the face's outward horizontal direction (beyond a side), or level in any
horizontal direction (above the top or below the bottom): translations keep its shape and its
heights, hence E, and keep it in H. For an open band, let π project onto H (a side: clamp one
horizontal coordinate; the bottom: clamp z from above). π is 1-Lipschitz (H is convex) and fixes
the ends (they lie in H), so it never lengthens a segment, and it never raises a point, so
E(π(y)) ≤ E(y) for every y: the free minimum x* of E can be taken in Hᴺ. Hᴺ is convex and E is
convex, so along the straight line from x to x* (inside Hᴺ, collision-free) E ≤ max(E(x),
E(x*)) = E(x). (The top is no goal for an open band: projecting onto "above" raises points —
the band would rest on the obstacles.) So a path into the goal region has escaped at its peak
energy, and a start already there has escape energy 0.

The **goal distance** (for ordering and for OMPL) is, over the allowed faces, the least of the
largest distance (m) any control point is short of being beyond that face; 0 in the goal.

The **search bounds** hold every control point: the obstacles' bounds inflated by the band's
start extent (the largest distance between two of its vertices) and a margin (r + τ, a quarter
of the extent, and 1 cm), grown to hold the start and the fixed ends — room to take the start's
shape beyond any face of G. The **start** is resolved as a rigid object's is (`physics.start`):
a start penetrating deeper than τ has the free points of its penetrating segments pushed out
along the contact normals (`push_out`), and one that needs more than `max_start_correction` m,
or an inextensible band's start with a segment longer than ℓ₀, is refused with the reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SoftfixError, StartInCollisionError
from ..physics.band import BandModel
from ..physics.band_world import BandContact, BandWorld
from .problem import PROBE_BEYOND, PROBE_DIRECTIONS, SEARCH_MARGIN, ZERO_LIFT, FrameProblem, frame_start

#: The faces of the goal box G, in this order: face f is beyond axis f // 2 (x, y, z) on the high
#: side when f is odd, the low side when even.
FACES = ("-x", "+x", "-y", "+y", "bottom (-z)", "top (+z)")
TOP = 5
#: The factors (ascending) a closed band's trivial escapes widen it by about its centroid before
#: moving it straight up above the obstacles or down below them (`BandProblem.probe_paths`).
WIDEN_FACTORS = tuple(float(f) for f in np.geomspace(1.05, 4.0, 16))
#: Push-out moves a free point at most this share of the way per step when only it of its
#: segment can move (the other end fixed): a contact near the fixed end cannot be pushed far.
LEVER_FLOOR = 0.25


@dataclass
class BandProblem(FrameProblem):
    """Everything a planner run needs about one frame of a band scene (`kinds.Problem`).

    `start` (3N,) m is the resolved start, `start_shift` (m) how far its points were moved to
    clear penetrations (the largest point move), `start_energy` E(x_s) in J, `obstacles` the
    frame's obstacle configurations (None: as the scene places them). `lower`/`upper` (3,) m
    bound every control point; `goal_lower`/`goal_upper` (3,) m are the corners of G (an empty
    box, lower > upper, when there are no obstacles: every state is then in the goal); `faces`
    the indices into `FACES` that count for the goal; `goals` one goal configuration per face
    (`goal_configuration`: OMPL's goal samples); `resolution` the edge-checking resolution as a
    fraction of the bounds' diagonal; `energy_epsilon` (J) the bound treated as zero.
    """

    world: BandWorld
    start: np.ndarray
    start_shift: float
    start_energy: float
    obstacles: list[np.ndarray] | None
    lower: np.ndarray
    upper: np.ndarray
    goal_lower: np.ndarray
    goal_upper: np.ndarray
    faces: tuple[int, ...]
    goals: tuple[np.ndarray, ...]
    resolution: float
    energy_epsilon: float

    @property
    def model(self) -> BandModel:
        """The band's model (`physics.band.BandModel`)."""
        return self.world.model

    # ---- the goal region ---------------------------------------------------------------------
    def shortfalls(self, configs: np.ndarray) -> np.ndarray:
        """(B, 6) m: per face of G (`FACES`), the largest distance a control point of each of
        configs (B, 3N) is short of being beyond it (0: every point is beyond)."""
        return face_shortfalls(self.model.points(np.atleast_2d(configs)), self.goal_lower, self.goal_upper)

    def goal_distances(self, configs: np.ndarray) -> np.ndarray:
        """Per configuration (B, 3N), the least shortfall (m) over the allowed faces: 0 in the goal."""
        distances: np.ndarray = np.min(self.shortfalls(configs)[:, list(self.faces)], axis=1)
        return distances

    def goal_distance(self, config: np.ndarray) -> float:
        """How far (m) the band at x is from the goal region (0: in it)."""
        return float(self.goal_distances(config)[0])

    # ---- validity ----------------------------------------------------------------------------
    def collides(self, config: np.ndarray, tolerance: float | None = None) -> bool:
        """Whether x is no valid band state: an inextensible band overstretched
        (`BandModel.overstretched`), or a segment penetrating an obstacle deeper than the
        tolerance (m; the world's own unless given: `BandWorld.in_collision`)."""
        if self.model.inextensible and bool(self.model.overstretched(config)[0]):
            return True
        return self.world.in_collision(config, tolerance)

    def push_out(self, config: np.ndarray, max_move: float) -> tuple[np.ndarray, list[BandContact]]:
        """x with its penetrations pushed out (`band_push_out`), and the contacts still too deep."""
        return band_push_out(self.world, config, max_move)

    # ---- trivial escapes --------------------------------------------------------------------------
    def room_above(self) -> float:
        """How far (m) a closed band can be lifted from the start inside the bounds; 0 for an open
        band (its fixed ends do not lift)."""
        if not self.model.closed:
            return 0.0
        return float(self.upper[2] - np.max(self.model.points(self.start)[:, 2]))

    def probe_paths(self, lift: float = 0.0) -> list[np.ndarray]:
        """The trivial escapes after lifting by `lift` m (`probe`). A closed band is translated
        as a whole: horizontally in `PROBE_DIRECTIONS` directions until it is beyond a side of G
        (with a lift: up, across and down again), or (unlifted) straight down below the bottom
        or straight up above the top — a rise of M g h, nothing for a massless band — also after
        first widening it about its centroid by each of `WIDEN_FACTORS` (a band slips over a cap
        or a bulb by stretching). An open band (unlifted only) goes straight to its projection
        beyond each allowed face, which never raises its energy (see the module docstring). Only
        paths inside the bounds."""
        start = self.start
        n = self.model.point_count
        short = self.shortfalls(start)[0]
        paths: list[np.ndarray] = []
        if not self.model.closed:
            if lift == 0.0:
                paths = [np.array([start, project_beyond(start, face, self.goal_lower, self.goal_upper)])
                         for face in self.faces]  # fmt: skip
        else:
            sides = [f for f in self.faces if f < 4]
            for k in range(PROBE_DIRECTIONS) if sides else ():
                angle = 2 * math.pi * k / PROBE_DIRECTIONS
                d = np.array([math.cos(angle), math.sin(angle), 0.0])
                # The least move along d that takes every point beyond one side: per side f, its
                # shortfall over how fast d approaches it.
                rates = {f: (1.0 if f % 2 else -1.0) * d[f // 2] for f in sides}
                t = min((short[f] / r for f, r in rates.items() if r > 1e-12), default=math.inf)
                if not math.isfinite(t):
                    continue
                move = np.tile((t + PROBE_BEYOND) * d, n)
                if lift > 0:
                    up = np.tile([0.0, 0.0, lift], n)
                    paths.append(np.array([start, start + up, start + up + move, start + move]))
                else:
                    paths.append(np.array([start, start + move]))
            if lift == 0.0:
                points = self.model.points(start)
                centre = points.mean(axis=0)
                for scale in (1.0, *WIDEN_FACTORS):
                    wider = (centre + scale * (points - centre)).reshape(-1)
                    gap = self.shortfalls(wider)[0]
                    for face, sign in ((4, -1.0), (TOP, 1.0)):
                        if face in self.faces:
                            move = np.tile([0.0, 0.0, sign * (gap[face] + PROBE_BEYOND)], n)
                            paths.append(np.array([start, start + move] if scale == 1.0
                                                  else [start, wider, wider + move]))  # fmt: skip
        return [w for w in paths if self.inside(w).all()]

    def inside(self, configs: np.ndarray) -> np.ndarray:
        """(B,) whether every control point of each of configs (B, 3N) is inside the bounds."""
        points = self.model.points(np.atleast_2d(configs))
        inside: np.ndarray = np.all((points >= self.lower) & (points <= self.upper), axis=(1, 2))
        return inside


def face_shortfalls(points: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(B, 6) m: for points (B, K, 3) and the box [lower, upper], per face (`FACES`) the largest
    distance any of a configuration's points is short of being beyond it."""
    low = np.max(np.maximum(points - lower, 0.0), axis=1)  # beyond the low faces: p ≤ lower
    high = np.max(np.maximum(upper - points, 0.0), axis=1)  # beyond the high faces: p ≥ upper
    out: np.ndarray = np.stack([low, high], axis=2).reshape(points.shape[0], 6)
    return out


def project_beyond(config: np.ndarray, face: int, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """x with every control point moved straight onto the far side of `face` of the box [lower,
    upper] (by `PROBE_BEYOND` past it) where it is not there already: the projection onto the
    half-space beyond the face."""
    points = config.reshape(-1, 3).copy()
    axis = face // 2
    if face % 2:
        points[:, axis] = np.maximum(points[:, axis], upper[axis] + PROBE_BEYOND)
    else:
        points[:, axis] = np.minimum(points[:, axis], lower[axis] - PROBE_BEYOND)
    out: np.ndarray = points.reshape(-1)
    return out


def goal_configuration(model: BandModel, start: np.ndarray, face: int, lower: np.ndarray,
                       upper: np.ndarray) -> np.ndarray:  # fmt: skip
    """A goal state beyond `face` of the box [lower, upper] made from the start x_s: a closed
    band's start shape relaxed (scaled about its centroid until no segment is longer than its
    rest length: no elastic energy) and translated straight across the face until every point is
    beyond it (by `PROBE_BEYOND`); an open band's start projected beyond it (`project_beyond`)."""
    if not model.closed:
        return project_beyond(start, face, lower, upper)
    points = model.points(start).copy()
    lengths = model.segment_lengths(start)[0]
    stretched = lengths > model.rest_length
    if stretched.any():
        scale = float(np.min(model.rest_length[stretched] / lengths[stretched]))
        centre = points.mean(axis=0)
        points = centre + scale * (points - centre)
    short = face_shortfalls(points[None], lower, upper)[0, face]
    points[:, face // 2] += (1.0 if face % 2 else -1.0) * (short + PROBE_BEYOND)
    out: np.ndarray = points.reshape(-1)
    return out


def band_push_out(
    world: BandWorld, config: np.ndarray, max_move: float
) -> tuple[np.ndarray, list[BandContact]]:
    """Push a band's penetrations out: while some contact is deeper than the tolerance, the free
    vertices of the deepest contact's segment move along its normal until the contact point is
    half the tolerance deep (when one end of the segment is fixed, the free one moves that far over
    its lever at the contact, at least `LEVER_FLOOR`), as long as no point has moved more than
    `max_move` m in all. Returns the moved configuration and the contacts still deeper than the
    tolerance (empty: freed). The least move that frees a resting contact: only the points of the
    segments that touch move, each along its contact's normal."""
    model = world.model
    x = np.array(config, dtype=float)
    origin = x.copy()
    n, offset = model.point_count, 0 if model.closed else 1
    target = 0.5 * world.tolerance
    contacts = world.penetrations(x)
    for _ in range(200):
        if not contacts or float(np.max(model.largest_move(origin, x))) > max_move:
            break
        deepest = contacts[0]  # (deepest first)
        ends = []  # (free point, its weight at the contact)
        for vertex, weight in ((deepest.segment, 1.0 - deepest.t), (deepest.segment + 1, deepest.t)):
            point = vertex - offset
            if model.closed:
                ends.append((point % n, weight))
            elif 0 <= point < n:
                ends.append((point, weight))
        lever = 1.0 if len(ends) == 2 else max(ends[0][1], LEVER_FLOOR) if ends else 0.0
        if lever == 0.0:
            break
        move = deepest.normal * (deepest.depth - target) / lever
        for point in {p for p, _ in ends}:
            x[3 * point : 3 * point + 3] += move
        contacts = world.penetrations(x)
    return x, contacts


def resolve_band_start(
    world: BandWorld, start: np.ndarray, max_correction: float
) -> tuple[np.ndarray, float]:
    """A band start freed of resting penetrations (`band_push_out`) and the largest distance (m)
    a point moved; StartInCollisionError, with the reason, when an inextensible band's start is
    overstretched or freeing it needs more than `max_correction` m."""
    model = world.model
    start = np.array(start, dtype=float)
    if model.inextensible and bool(model.overstretched(start)[0]):
        lengths = model.segment_lengths(start)[0]
        j = int(np.argmax(lengths - model.rest_length))
        raise StartInCollisionError(
            f"start band: segment {j} is {lengths[j]:.6g} m long, longer than the rest length "
            f"{model.rest_length[j]:.6g} m an inextensible band allows"
        )
    freed, contacts = band_push_out(world, start, max_correction)
    shift = float(np.max(model.largest_move(start, freed)))
    if contacts or shift > max_correction or (model.inextensible and bool(model.overstretched(freed)[0])):
        deepest = max(world.penetrations(start), key=lambda c: c.depth, default=None)
        where = f"segment {deepest.segment}" if deepest else ""
        what = (f"penetrates obstacle '{deepest.obstacle}' by {deepest.depth:.4g} m at {where}" if deepest
                else "cannot be freed without overstretching it")  # fmt: skip
        raise StartInCollisionError(
            f"start band {what}; freeing it needs more than max_start_correction = {max_correction:g} m "
            "(more than a resting contact explains)"
        )
    return freed, shift


def build_band_problem(
    world: BandWorld,
    start: np.ndarray,
    resolution: float = 0.005,
    max_correction: float = 0.02,
    obstacles: list[np.ndarray] | None = None,
) -> BandProblem:
    """The escape problem of the band at `start` (3N,) m in `world`, with the obstacles at
    `obstacles` (None: where the world has them). SoftfixError for an open band whose fixed ends
    lie beyond no side and not below the obstacles (its goal region is empty)."""
    if obstacles is not None:
        world.set_obstacles(obstacles)
    model = world.model
    inflate = model.radius + world.tolerance
    if world.obstacles:
        lo, hi = world.obstacle_aabb()
        goal_lower, goal_upper = lo - inflate, hi + inflate
    else:
        goal_lower, goal_upper = np.full(3, np.inf), np.full(3, -np.inf)
    if model.closed:
        faces = tuple(range(6))
    else:
        ends = face_shortfalls(model.ends[None], goal_lower, goal_upper)[0]
        faces = tuple(f for f in range(5) if ends[f] == 0.0)
        if not faces:
            raise SoftfixError(
                f"the open band's fixed ends {model.ends.tolist()} m do not both lie beyond one side or the "
                f"bottom of the obstacles' box [{goal_lower.tolist()}, {goal_upper.tolist()}] m (grown by "
                "the band's radius and the collision tolerance): there is no state it could slip off to"
            )
    free = np.min(face_shortfalls(model.points(np.asarray(start, dtype=float)[None]), goal_lower,
                                  goal_upper)[0, list(faces)]) == 0.0  # fmt: skip
    start, shift = frame_start(world, start, free, resolve_band_start, max_correction)
    extent = 2.0 * world.object_radius()
    margin = inflate + SEARCH_MARGIN * extent + 0.01
    held = np.concatenate([model.points(start), model.ends]) if len(model.ends) else model.points(start)
    lower, upper = held.min(axis=0) - margin, held.max(axis=0) + margin
    if world.obstacles:
        lower = np.minimum(lower, goal_lower - extent - margin)
        upper = np.maximum(upper, goal_upper + extent + margin)
    goals = tuple(goal_configuration(model, start, f, goal_lower, goal_upper) for f in faces)
    return BandProblem(
        world=world,
        start=start,
        start_shift=shift,
        start_energy=model.total_one(start),
        obstacles=obstacles,
        lower=lower,
        upper=upper,
        goal_lower=goal_lower,
        goal_upper=goal_upper,
        faces=faces,
        goals=goals,
        resolution=resolution,
        # A 0.1 mm lift of the band, or one segment stretched by 0.1 mm (J).
        energy_epsilon=ZERO_LIFT * model.weight + 0.5 * model.stiffness * ZERO_LIFT**2,
    )
