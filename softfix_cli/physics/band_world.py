"""The PyBullet world of a band: the scene's obstacles, and "is the band at x in collision?".

A band (`band.BandModel`) collides as a chain of capsules, one per segment, of the band's radius r
(m) about the segment. PyBullet cannot resize a capsule, so each segment's capsule is laid out of
capsule bodies from a pool of a few fixed axis lengths (`piece_lengths`: the longest rest length
ℓ₀ halved again and again down to at most 2 × the collision tolerance), placed by
`band.capsule_cover` (`cover_centres`) along the segment with its orientation (a PyBullet capsule
lies along its local z). The union of capsules of radius r whose axes cover a segment is exactly the segment's
capsule, so a segment at least as long as the shortest piece is checked exactly; a shorter one is
checked as the shortest piece centred on it, which overhangs each of its ends by at most half the
shortest piece, ≤ the tolerance: the checked shape holds the true one and lies within the tolerance
of it, so the check never calls free a band that penetrates deeper than the tolerance, and calls a
collision only where the band truly touches an obstacle. A stretched segment longer than ℓ₀ takes
more pieces of the longest length; the pool grows as needed.

Each piece is checked against every obstacle with `getClosestPoints(piece, obstacle, 0.0)`, as the
rigid world checks its links (`world`): a penetration deeper than the collision tolerance (m) is a
collision, and the hidden collision margins of links made of convex meshes (`loading`) are added
back to every distance, so the tolerance means the same for meshes as for primitives (a capsule
has no margin to add: PyBullet's capsule is its axis dilated by r, and its distances are exact).
An obstacle whose bounding box is farther from a segment's box (grown by r and the overhang) than
the query reaches is not asked about that segment. **A band may pass through itself**: there is no
self-collision (the paper's model and ours). Whether an inextensible band's segment is too long is
`BandModel.overstretched`, not a collision.

The pieces carry no mass and collide with nothing in a simulation step (collision filter group and
mask 0; `getClosestPoints` ignores the filter), and they are invisible: pictures draw the band with
`show_tube`. Lengths in m.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..scene.specs import BandSpec, Scene
from .band import BandModel, cover_centres
from .bullet import pb
from .loading import ObstacleScene, automatic_tolerance

#: The largest collision tolerance against the band's radius r: a capsule of radius r across a wall
#: of any thickness w penetrates it r + w / 2 deep where it crosses, so a tolerance below r keeps
#: every wall a wall; at most half of r leaves the band most of its thickness.
BAND_TOLERANCE_SHARE = 0.5
#: The tube that pictures draw the band as (RGBA).
TUBE_RGBA = (0.85, 0.25, 0.1, 1.0)


@dataclass(frozen=True)
class BandContact:
    """A penetration of the band into an obstacle: `depth` > 0 in m; unit `normal` pointing from
    the obstacle into the band; the obstacle's `name`; the `segment` j (from vertex j to j + 1 of
    `BandModel.vertices`) and the fraction `t` ∈ [0, 1] along it of the contact (its `point` on
    the band's surface (3,) m, projected on the segment's axis)."""

    depth: float
    normal: np.ndarray
    obstacle: str
    segment: int
    t: float
    point: np.ndarray


def piece_lengths(longest: float, tolerance: float) -> np.ndarray:
    """The pool's capsule axis lengths (m, ascending): `longest` / 2ᵏ for k = 0 … K, K the least
    with `longest` / 2ᴷ ≤ 2 × `tolerance` (m), so that a segment shorter than the shortest piece
    is overhung by at most the tolerance at each end. Halving keeps `capsule_cover` at two pieces
    for any segment up to `longest` (a segment of length L gets the pieces p ≤ L < 2 p)."""
    count = max(math.ceil(math.log2(longest / (2.0 * tolerance)) - 1e-12), 0) + 1
    lengths: np.ndarray = longest / 2.0 ** np.arange(count - 1, -1, -1, dtype=float)
    return lengths


def axis_quaternion(dx: float, dy: float, dz: float) -> list[float]:
    """The quaternion [x, y, z, w] (PyBullet's order) that turns +z onto the direction (dx, dy, dz)
    (any length; a zero direction gets the identity): the half-way rotation about z × u."""
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length == 0.0:
        return [0.0, 0.0, 0.0, 1.0]
    ux, uy, uz = dx / length, dy / length, dz / length
    w = 1.0 + uz
    if w < 1e-12:  # (u = −z: half a turn about x)
        return [1.0, 0.0, 0.0, 0.0]
    norm = math.sqrt(2.0 * w)  # |(−uy, ux, 0, 1 + uz)|
    return [-uy / norm, ux / norm, 0.0, w / norm]


class BandWorld(ObstacleScene):
    """A band scene in PyBullet: the obstacles (`ObstacleScene`), the band's model (`model`, also
    `energy`: it has `total`, `total_one`, `parts`, `weight`, `is_rigid`), and the collision
    questions asked of a band configuration x ((3N,) m, `BandModel`). Create one per process and
    reuse it (`process_band_world`).

    `tolerance` (m) is the penetration depth that still counts as free; None takes
    `loading.automatic_tolerance` of the band's radius r: 1 mm, or 2 % of r if less (40 µm for
    the default 2 mm band). The radius plays the part a rigid object's reach plays: it is the
    band's cross-section that slips through a gap or sinks into an obstacle. A tolerance above
    `BAND_TOLERANCE_SHARE` × r is refused.
    """

    def __init__(self, scene: Scene, tolerance: float | None = None, exact_edges: bool = True) -> None:
        if not isinstance(scene.object, BandSpec):
            raise TypeError(f"scene {scene.name!r}: the object is not a band (use world.World)")
        self.model = BandModel.of(scene.object, scene.gravity)
        self.energy = self.model
        radius = self.model.radius
        if tolerance is None:
            tolerance = automatic_tolerance(radius)
        elif not 0.0 <= tolerance <= BAND_TOLERANCE_SHARE * radius:
            raise ConfigError(
                f"collision tolerance {tolerance:g} m is not small against the band (its radius is "
                f"{radius:.3g} m; at most {BAND_TOLERANCE_SHARE:g} of it: set analyze.collision_tolerance, "
                "or leave it out for the automatic one)"
            )
        self._connect(scene, tolerance, exact_edges)
        try:
            self._load_obstacles()
        except BaseException:
            self.close()
            raise
        #: The pool's capsule axis lengths (m, ascending; `piece_lengths`).
        self.pieces = piece_lengths(float(np.max(self.model.rest_length)), self.tolerance)
        self._pieces: list[float] = self.pieces.tolist()
        self._shapes = [-1] * len(self.pieces)
        self._pool: list[list[int]] = [[] for _ in self.pieces]
        self._invisible = pb.createVisualShape(
            pb.GEOM_SPHERE, radius=1e-6, rgbaColor=[0, 0, 0, 0], physicsClientId=self.client
        )
        self._tubes: list[int] = []
        #: Per obstacle, the least convex-mesh margin (m) a distance to it leaves out.
        self._least_margins = {o: self._least_margin(o) for o in self.obstacles}
        self._moving = [i for i, joints in enumerate(self.obstacle_joints) if joints]
        self._boxes: list[tuple[list[float], list[float]]] | None = None

    # ---- the band --------------------------------------------------------------------------
    def start_configuration(self) -> np.ndarray:
        """The band's start x (3N,) m: the scene's control points."""
        spec = self.scene.object
        assert isinstance(spec, BandSpec)
        return np.asarray(spec.points, dtype=float).reshape(-1)

    def object_radius(self) -> float:
        """Half the largest distance (m) between two vertices of the start polyline (fixed ends
        included): the band's extent, for margins and cameras."""
        v = self.model.vertices(self.start_configuration())[0]
        return 0.5 * float(np.max(np.linalg.norm(v[:, None] - v[None], axis=-1)))

    # ---- obstacles -------------------------------------------------------------------------
    def set_obstacles(self, configs: list[np.ndarray]) -> None:
        """Place every obstacle at a recorded configuration (base pose and joint angles)."""
        super().set_obstacles(configs)
        self._boxes = None

    def _obstacle_boxes(self) -> list[tuple[list[float], list[float]]]:
        """Each obstacle's axis-aligned bounds over all its links (lower, upper corner (3,) m):
        kept for obstacles without movable joints until `set_obstacles`, read afresh for the
        others (a simulation step moves them)."""
        if self._boxes is None:
            self._boxes = [self._body_box(b) for b in self.obstacles]
        else:
            for i in self._moving:
                self._boxes[i] = self._body_box(self.obstacles[i])
        return self._boxes

    def _body_box(self, body: int) -> tuple[list[float], list[float]]:
        """A body's axis-aligned bounds over all its links (lower, upper corner [x, y, z] m)."""
        links = range(-1, pb.getNumJoints(body, physicsClientId=self.client))
        boxes = np.array([pb.getAABB(body, link, physicsClientId=self.client) for link in links])
        return boxes[:, 0].min(axis=0).tolist(), boxes[:, 1].max(axis=0).tolist()

    # ---- placing the pieces ----------------------------------------------------------------
    def _grow(self, size: int, count: int) -> list[int]:
        """The pool of capsule bodies of axis length `pieces[size]`, grown to at least `count`."""
        pool, c = self._pool[size], self.client
        if self._shapes[size] < 0:
            self._shapes[size] = pb.createCollisionShape(
                pb.GEOM_CAPSULE, radius=self.model.radius, height=float(self.pieces[size]), physicsClientId=c
            )
        while len(pool) < count:
            body = pb.createMultiBody(0.0, self._shapes[size], self._invisible, physicsClientId=c)
            pb.setCollisionFilterGroupMask(body, -1, 0, 0, physicsClientId=c)
            pool.append(body)
        return pool

    def _near(self, config: np.ndarray, reach: float) -> Iterator[tuple[int, int, list[int]]]:
        """Lay the band at x out of pool pieces, segment by segment, lazily: per piece of a segment
        whose box (grown by r, the overhang and `reach` m) meets an obstacle's box, (segment j,
        the piece's body, placed, and the indices of those obstacles). Segments near nothing get
        no pieces. (Plain floats: with a few segments numpy's per-call cost would dominate.)"""
        vertices = self.model.vertices(config)[0].tolist()
        grow = self.model.radius + 0.5 * self._pieces[0] + reach
        boxes = [(o, lo[0] - grow, lo[1] - grow, lo[2] - grow, hi[0] + grow, hi[1] + grow, hi[2] + grow)
                 for o, (lo, hi) in enumerate(self._obstacle_boxes())]  # fmt: skip
        used, c, place = [0] * len(self._pieces), self.client, pb.resetBasePositionAndOrientation
        for j in range(len(vertices) - 1):
            (ax, ay, az), (bx, by, bz) = a, b = vertices[j], vertices[j + 1]
            x0, x1 = (ax, bx) if ax < bx else (bx, ax)
            y0, y1 = (ay, by) if ay < by else (by, ay)
            z0, z1 = (az, bz) if az < bz else (bz, az)
            near = [o for o, lx, ly, lz, hx, hy, hz in boxes
                    if x0 <= hx and x1 >= lx and y0 <= hy and y1 >= ly and z0 <= hz and z1 >= lz]  # fmt: skip
            if not near:
                continue
            size, centres = cover_centres(a, b, self._pieces)
            quaternion = axis_quaternion(bx - ax, by - ay, bz - az)
            first = used[size]
            used[size] = last = first + len(centres)
            pool = self._pool[size] if len(self._pool[size]) >= last else self._grow(size, last)
            for body, centre in zip(pool[first:last], centres):
                place(body, centre, quaternion, physicsClientId=c)
                yield j, body, near

    def _distance(self, contact: tuple[Any, ...], obstacle: int) -> float:
        """The true signed distance (m) of a contact between a piece and body `obstacle`: the
        reported one plus the obstacle link's convex-mesh margin."""
        reported: float = contact[8]
        return reported + self.margins[obstacle].get(contact[4], 0.0)

    # ---- checking --------------------------------------------------------------------------
    def in_collision(self, config: np.ndarray, tolerance: float | None = None) -> bool:
        """True when the band at x penetrates an obstacle deeper than the collision tolerance (m;
        the world's own unless `tolerance` is given — the short segments' overhang is bounded by
        the world's own)."""
        self.queries += 1
        limit = -(self.tolerance if tolerance is None else tolerance)
        c = self.client
        # (a reported distance is never above the true one: most contacts are dismissed before
        # their margins are looked up)
        for _, piece, near in self._near(config, 0.0):
            for o in near:
                obstacle = self.obstacles[o]
                for contact in pb.getClosestPoints(piece, obstacle, 0.0, physicsClientId=c):
                    if contact[8] < limit and self._distance(contact, obstacle) < limit:
                        return True
        return False

    def clearance(self, config: np.ndarray, cap: float) -> float:
        """How near (m) the band at x is to touching, up to `cap`: a lower bound on its signed
        distance to the obstacles (the nearest reported distance plus the least convex-mesh
        margin of that obstacle) — `cap` if nothing is nearer, negative when x may penetrate. No
        point of the band moving by less than this hits anything."""
        self.queries += 1
        nearest, c = cap, self.client
        for _, piece, near in self._near(config, cap):
            for o in near:
                obstacle = self.obstacles[o]
                contacts = pb.getClosestPoints(piece, obstacle, cap, physicsClientId=c)
                if contacts:
                    reported = min(contact[8] for contact in contacts)
                    nearest = min(nearest, reported + self._least_margins[obstacle])
        return nearest

    def _contacts(self, config: np.ndarray) -> Iterator[tuple[int, int, tuple[Any, ...], float]]:
        """(segment j, obstacle index, contact, true signed distance) of every contact the band's
        pieces at x have with the obstacles (reported distance ≤ 0)."""
        for row, piece, near in self._near(config, 0.0):
            for o in near:
                obstacle = self.obstacles[o]
                for contact in pb.getClosestPoints(piece, obstacle, 0.0, physicsClientId=self.client):
                    yield row, o, contact, self._distance(contact, obstacle)

    def deepest(self, config: np.ndarray) -> tuple[float, str]:
        """How deep (m, ≥ 0; 0 when it touches nothing) the band at x is inside an obstacle at its
        deepest contact, and that obstacle's name ('' if none)."""
        self.queries += 1
        depth, name = 0.0, ""
        for _, o, _, distance in self._contacts(config):
            if -distance > depth:
                depth, name = -distance, self.obstacle_names[o]
        return depth, name

    def penetrations(self, config: np.ndarray) -> list[BandContact]:
        """Every contact deeper than the tolerance between the band at x and the obstacles, deepest
        first. Pieces of one segment overlap, so one place of contact can be reported by two of
        them: of the contacts of one segment with one obstacle link whose points on the band lie
        within r of each other only the deepest is kept."""
        self.queries += 1
        vertices = self.model.vertices(config)[0]
        found = [(-d, j, o, c) for j, o, c, d in self._contacts(config) if d < -self.tolerance]
        found.sort(key=lambda item: -item[0])
        kept: list[BandContact] = []
        places: dict[tuple[int, int, int], list[np.ndarray]] = {}
        for depth, j, o, contact in found:
            point = np.asarray(contact[5], dtype=float)
            seen = places.setdefault((j, o, contact[4]), [])
            if any(np.linalg.norm(point - p) < self.model.radius for p in seen):
                continue
            seen.append(point)
            a, d = vertices[j], vertices[j + 1] - vertices[j]
            square = float(d @ d)
            t = float(np.clip((point - a) @ d / square, 0.0, 1.0)) if square > 0 else 0.5
            normal = np.asarray(contact[7], dtype=float)
            kept.append(BandContact(depth, normal, self.obstacle_names[o], j, t, point))
        return kept

    # ---- pictures --------------------------------------------------------------------------
    def show_tube(self, config: np.ndarray, rgba: Sequence[float] = TUBE_RGBA) -> None:
        """Draw the band at x as a tube for `getCameraImage`: one visual capsule of radius r per
        segment (bodies with no collision shape: no check sees them), replacing an earlier one."""
        self.hide_tube()
        vertices = self.model.vertices(config)[0]
        a, b = vertices[:-1], vertices[1:]
        c, colour = self.client, [float(v) for v in rgba]
        for start, end in zip(a, b):
            length = float(np.linalg.norm(end - start))
            quaternion = axis_quaternion(*(end - start).tolist())
            shape = pb.createVisualShape(
                pb.GEOM_CAPSULE, radius=self.model.radius, length=length, rgbaColor=colour, physicsClientId=c
            )
            middle = (0.5 * (start + end)).tolist()
            self._tubes.append(pb.createMultiBody(0.0, -1, shape, middle, quaternion, physicsClientId=c))

    def hide_tube(self) -> None:
        """Remove the tube `show_tube` drew."""
        for body in self._tubes:
            pb.removeBody(body, physicsClientId=self.client)
        self._tubes = []

    def set_configuration(self, config: np.ndarray) -> None:
        """Show the band at x in pictures (`show_tube` in its colour): what `report.render` calls
        to place the object. The collision checks place their own pieces."""
        self.show_tube(config)


_PROCESS_BAND_WORLD: dict[str, BandWorld] = {}


def process_band_world(scene: Scene, tolerance: float | None) -> BandWorld:
    """This process's band world for `scene` and `tolerance`, created on first use and then
    reused (as `world.process_world`); a different scene replaces (and closes) the previous one."""
    key = json.dumps([scene.to_dict(), tolerance], sort_keys=True)
    if key not in _PROCESS_BAND_WORLD:
        for old in _PROCESS_BAND_WORLD.values():
            old.close()
        _PROCESS_BAND_WORLD.clear()
        _PROCESS_BAND_WORLD[key] = BandWorld(scene, tolerance=tolerance)
    return _PROCESS_BAND_WORLD[key]
