"""The PyBullet world of one process: the object and the obstacles, and "is ξ in collision?".

This is the only module that talks to PyBullet for collision checking (the drop simulation in
`simulate.py` steps the same world). A configuration is in collision when the object penetrates
an obstacle — or itself, between links that are not parent and child — deeper than the
collision tolerance (m). We use `getClosestPoints(…, distance=0)`, which needs no simulation
step and reports signed distances. PyBullet pads convex meshes with a hidden collision margin
(1 mm: a reported distance is the true one minus the margins of both shapes); the margins of
links made only of convex meshes are added back to every distance, so the tolerance means the
same for meshes as for primitive shapes (spheres, capsules, boxes), which have no margin.
"""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from .assets import asset_urdf
from .assets.user import prepare_body
from .bullet import captured, pb, reason
from .config import BodySpec, Scene
from .configuration import JOINTS, POSITION, QUATERNION, make_configuration
from .decomposition import bulge_limit
from .energy import EnergyModel
from .errors import ConfigError
from .kinematics import Chain, Reach, link_com_frames

REVOLUTE, FIXED = pb.JOINT_REVOLUTE, pb.JOINT_FIXED
#: The heaviest link an object may have (kg), and the largest collision tolerance against its reach.
MAX_MASS = 1e4
TOLERANCE_SHARE = 0.1
#: Self-collision pairs closer than this (m) in some sampled joint configuration are checked.
SELF_MARGIN = 0.005
SELF_SAMPLES = 300


@dataclass(frozen=True)
class Contact:
    """A penetration: `depth` > 0 in m, unit `normal` pointing from the obstacle into the object."""

    depth: float
    normal: np.ndarray
    obstacle: str


class World:
    """A PyBullet DIRECT client holding one scene's object and obstacles.

    `tolerance` (m) is the penetration depth that still counts as free. Create one World per
    process and reuse it: loading costs milliseconds, a check microseconds.
    """

    def __init__(self, scene: Scene, tolerance: float = 0.001) -> None:
        self.scene = scene
        self.tolerance = float(tolerance)
        self.client = pb.connect(pb.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="softfix-assets-")
        pb.setGravity(0.0, 0.0, -scene.gravity, physicsClientId=self.client)
        self.obstacle_names = [o.name for o in scene.obstacles]
        #: Per loaded body, the collision margin (m) PyBullet adds to each link made of convex meshes.
        self.margins: dict[int, dict[int, float]] = {}
        #: The user's URDF and mesh files the bodies were made from.
        self.sources: list[Path] = []
        self.obstacles = [self._load(o, f"obstacles[{i}]", fixed=True) for i, o in enumerate(scene.obstacles)]
        self.obstacle_joints = [self._revolute_joints(b) for b in self.obstacles]
        for i, spec in enumerate(scene.obstacles):
            self._set_joints(self.obstacles[i], self.obstacle_joints[i],
                             self.obstacle_targets(i, spec.joints, f"obstacles[{i}].joints"))  # fmt: skip
        self.body = self._load(scene.object, "object", fixed=False)
        self.chain = chain_from_body(self.body, self.client, scene.object.joint_limit)
        self.dof_joints = self._revolute_joints(self.body)
        if scene.object.joint_limit is not None:
            for j in self.dof_joints:
                pb.changeDynamics(
                    self.body,
                    j,
                    jointLowerLimit=-scene.object.joint_limit,
                    jointUpperLimit=scene.object.joint_limit,
                    physicsClientId=self.client,
                )
        try:
            self.energy = EnergyModel.build(self.chain, scene.gravity, scene.object.stiffness)
        except ValueError as exc:
            raise ConfigError(f"object.stiffness: {exc}") from None
        self._radius: float | None = None
        self._link_radii: np.ndarray | None = None
        self._reach: Reach | None = None
        self._check_physics()
        self.self_pairs = self._non_adjacent_link_pairs()
        #: Per obstacle, the least margins (m) a distance between it and the object leaves out.
        own = self._least_margin(self.body)
        self._least_margins = {o: own + self._least_margin(o) for o in self.obstacles}

    # ---- loading -------------------------------------------------------------------------
    def _load(self, spec: BodySpec, key: str, fixed: bool) -> int:
        path = Path(self._tmp.name) / f"{key.replace('[', '_').replace(']', '')}.urdf"
        hull_links: frozenset[str] = frozenset()
        if spec.asset is not None:
            path.write_text(asset_urdf(spec.asset, dict(spec.params)))
        else:
            if spec.collision.max_bulge is None:  # the decompositions' limit follows the tolerance
                collision = replace(spec.collision, max_bulge=bulge_limit(self.tolerance))
                spec = replace(spec, collision=collision)
            prepared = prepare_body(spec, key, fixed)
            path.write_text(prepared.urdf)
            hull_links = prepared.hull_links
            self.sources += prepared.sources
        # Only the object collides with itself; an articulated obstacle follows its script.
        flags = 0 if fixed else pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        body: int
        with captured() as said:
            try:
                body = pb.loadURDF(
                    str(path),
                    basePosition=spec.position,
                    baseOrientation=spec.orientation,
                    useFixedBase=fixed,
                    flags=flags,
                    physicsClientId=self.client,
                )
            except pb.error:
                body = -1
        if body < 0:
            source = spec.urdf or spec.mesh or path
            raise ConfigError(f"{key}: PyBullet could not load {source}: {reason(said)}")
        self.margins[body] = self._hull_margins(body, hull_links)
        return body

    def _hull_margins(self, body: int, hull_links: frozenset[str]) -> dict[int, float]:
        """PyBullet's collision margin (m) of each link (base −1) whose shapes are all convex meshes."""
        c = self.client
        names = {pb.getBodyInfo(body, physicsClientId=c)[0].decode(): -1}
        for j in range(pb.getNumJoints(body, physicsClientId=c)):
            names[pb.getJointInfo(body, j, physicsClientId=c)[12].decode()] = j
        return {names[n]: pb.getDynamicsInfo(body, names[n], physicsClientId=c)[11]
                for n in hull_links if n in names}  # fmt: skip

    def _least_margin(self, body: int) -> float:
        """The smallest collision margin (m) of a body's links (0 if one has none)."""
        links = range(-1, pb.getNumJoints(body, physicsClientId=self.client))
        return min(self.margins[body].get(link, 0.0) for link in links)

    def _check_physics(self) -> None:
        """ConfigError unless every link of the object has a positive, finite mass (at most
        `MAX_MASS`) and inertia and a collision shape, and the collision tolerance is small
        against the object."""
        c = self.client
        for link in range(-1, pb.getNumJoints(self.body, physicsClientId=c)):
            name = self.chain.link_names[link + 1]
            mass, _, inertia, *_ = pb.getDynamicsInfo(self.body, link, physicsClientId=c)
            if not (math.isfinite(mass) and 0 < mass <= MAX_MASS):
                why = f"expected > 0 and <= {MAX_MASS:g} kg"
                raise ConfigError(f"object: link '{name}' has mass {mass!r} kg ({why})")
            if not all(math.isfinite(i) and i > 0 for i in inertia):
                raise ConfigError(f"object: link '{name}' has inertia {tuple(inertia)} kg·m² (expected > 0)")
            if not pb.getCollisionShapeData(self.body, link, physicsClientId=c):
                why = "it would fall through everything"
                raise ConfigError(f"object: link '{name}' has no collision geometry ({why})")
        reach = self.object_radius()
        if self.tolerance > TOLERANCE_SHARE * reach:
            raise ConfigError(
                f"collision tolerance {self.tolerance:g} m is not small against the object (its reach is "
                f"{reach:.3g} m; at most {TOLERANCE_SHARE:g} of it)"
            )

    def _non_adjacent_link_pairs(self) -> list[tuple[int, int]]:
        """Link pairs (PyBullet numbering, base = −1) that are not parent and child and that the
        joint limits let come within `SELF_MARGIN` of each other.

        Whether a pair can touch is decided by sampling the joint space: all joints at one limit
        together (the tightest curls of a planar chain), alternating limits, and `SELF_SAMPLES`
        random configurations. A pair that never comes near is not checked: a 12-link fish with
        ±0.5 rad joints has no such pair, and skipping its 55 pairs makes a check much cheaper.
        """
        parent = {j: int(self.chain.parent[j]) - 1 for j in range(self.chain.link_count - 1)}
        links = [-1, *parent]
        pairs = [(a, b) for i, a in enumerate(links) for b in links[i + 1:]
                 if parent.get(b) != a and parent.get(a) != b]  # fmt: skip
        if not pairs:
            return []
        reach = SELF_MARGIN + self.tolerance
        near: set[tuple[int, int]] = set()
        for joints in self.joint_samples():
            self.set_configuration(make_configuration([0.0, 0.0, 0.0], [0, 0, 0, 1], joints))
            for a, b in pairs:
                if (a, b) not in near and pb.getClosestPoints(
                    self.body, self.body, reach, a, b, physicsClientId=self.client
                ):
                    near.add((a, b))
        return [p for p in pairs if p in near]

    def joint_samples(self, count: int = SELF_SAMPLES) -> list[np.ndarray]:
        """Joint configurations that explore the joint range: all joints at one limit together
        (the tightest curls of a planar chain), alternating limits, and `count` random ones
        (seeded); none for a rigid object."""
        lo, hi = self.chain.lower, self.chain.upper
        if not len(lo):
            return []
        odd = np.arange(len(lo)) % 2 == 1
        samples = [lo, hi, np.where(odd, lo, hi), np.where(odd, hi, lo)]
        return samples + list(np.random.default_rng(0).uniform(lo, hi, size=(count, len(lo))))

    def _revolute_joints(self, body: int) -> list[int]:
        """Indices of a body's revolute joints."""
        n = pb.getNumJoints(body, physicsClientId=self.client)
        return [j for j in range(n) if pb.getJointInfo(body, j, physicsClientId=self.client)[2] == REVOLUTE]

    def _set_joints(self, body: int, joints: list[int], angles: np.ndarray) -> None:
        if joints:
            pb.resetJointStatesMultiDof(body, joints, [[a] for a in angles], physicsClientId=self.client)

    def geometry_digest(self) -> str:
        """A hex digest of the bytes of every user file the bodies were made from (URDFs and
        collision meshes): an edited mesh changes it even where its path does not."""
        digest = hashlib.sha256()
        for path in self.sources:
            digest.update(str(path).encode() + b"\0" + path.read_bytes())
        return digest.hexdigest()[:16]

    def obstacle_targets(self, index: int, angles: tuple[float, ...], key: str) -> np.ndarray:
        """Joint angles (rad) for obstacle `index` from a config value: one for all, or one each."""
        n = len(self.obstacle_joints[index])
        if len(angles) == 0:
            return np.zeros(n)
        if len(angles) == 1:
            return np.full(n, angles[0])
        if len(angles) != n:
            raise ConfigError(f"{key}: {len(angles)} angles given, obstacle {index} has {n} joints")
        return np.asarray(angles, dtype=float)

    def base_inertial_offset(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """Where a body's base centre-of-mass frame sits in its URDF base link frame: position (m)
        and quaternion (PyBullet's poses of a base are those of this frame)."""
        info = pb.getDynamicsInfo(body, -1, physicsClientId=self.client)
        return np.asarray(info[3], dtype=float), np.asarray(info[4], dtype=float)

    def obstacle_configurations(self) -> list[np.ndarray]:
        """Every obstacle's base pose and joint angles, as configuration arrays."""
        out = []
        for body, joints in zip(self.obstacles, self.obstacle_joints):
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
            angles = (
                [s[0] for s in pb.getJointStates(body, joints, physicsClientId=self.client)] if joints else []
            )
            out.append(make_configuration(pos, orn, angles))
        return out

    def set_obstacles(self, configs: list[np.ndarray]) -> None:
        """Place every obstacle at a recorded configuration (base pose and joint angles)."""
        for body, joints, config in zip(self.obstacles, self.obstacle_joints, configs):
            pb.resetBasePositionAndOrientation(
                body, config[POSITION], config[QUATERNION], physicsClientId=self.client
            )
            self._set_joints(body, joints, config[JOINTS])

    def close(self) -> None:
        """Disconnect from PyBullet and delete generated asset files."""
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1
        self._tmp.cleanup()

    # ---- placing -------------------------------------------------------------------------
    def start_configuration(self) -> np.ndarray:
        """The configuration the scene config gives for the object."""
        spec = self.scene.object
        joints = np.zeros(self.chain.dof_count)
        if spec.joints:
            if len(spec.joints) != self.chain.dof_count:
                raise ConfigError(
                    f"object.joints: {len(spec.joints)} angles given, "
                    f"the object has {self.chain.dof_count} joints"
                )
            joints = np.asarray(spec.joints, dtype=float)
            lo, hi = self.chain.lower, self.chain.upper
            bad = np.flatnonzero((joints < lo - 1e-9) | (joints > hi + 1e-9))
            if bad.size:
                j = int(bad[0])
                raise ConfigError(
                    f"object.joints[{j}] = {joints[j]}: outside the joint limits "
                    f"[{lo[j]:.4g}, {hi[j]:.4g}] rad"
                )
        return make_configuration(spec.position, spec.orientation, joints)

    def set_configuration(self, config: np.ndarray) -> None:
        """Place the object at configuration ξ (base centre of mass, orientation, joint angles)."""
        pb.resetBasePositionAndOrientation(
            self.body, config[POSITION], config[QUATERNION], physicsClientId=self.client
        )
        self._set_joints(self.body, self.dof_joints, config[JOINTS])

    def get_configuration(self) -> np.ndarray:
        """The object's current configuration in the (simulated) world."""
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        joints = (
            [s[0] for s in pb.getJointStates(self.body, self.dof_joints, physicsClientId=self.client)]
            if self.dof_joints
            else []
        )
        return make_configuration(pos, orn, joints)

    # ---- checking ------------------------------------------------------------------------
    def _distance(self, contact: tuple[Any, ...], other: int) -> float:
        """The true signed distance (m) of a PyBullet contact between the object and body `other`:
        the reported one plus the convex-mesh margins of both links."""
        reported: float = contact[8]
        return (reported + self.margins[self.body].get(contact[3], 0.0)
                + self.margins[other].get(contact[4], 0.0))  # fmt: skip

    def _contacts(self, include_self: bool) -> list[tuple[str, tuple[Any, ...], float]]:
        """(obstacle name, contact, true signed distance) of every contact the object has now."""
        out = []
        for name, obstacle in zip(self.obstacle_names, self.obstacles):
            for c in pb.getClosestPoints(self.body, obstacle, 0.0, physicsClientId=self.client):
                out.append((name, c, self._distance(c, obstacle)))
        if include_self:
            for a, b in self.self_pairs:
                for c in pb.getClosestPoints(self.body, self.body, 0.0, a, b, physicsClientId=self.client):
                    out.append(("itself", c, self._distance(c, self.body)))
        return out

    def in_collision(self, config: np.ndarray, tolerance: float | None = None) -> bool:
        """True when ξ penetrates an obstacle (or the object itself) deeper than the collision
        tolerance (m; the world's own unless `tolerance` is given)."""
        self.set_configuration(config)
        limit = -(self.tolerance if tolerance is None else tolerance)
        # The hot path: a reported distance is never above the true one, so most contacts are
        # dismissed before their margins are looked up.
        for obstacle in self.obstacles:
            for c in pb.getClosestPoints(self.body, obstacle, 0.0, physicsClientId=self.client):
                if c[8] < limit and self._distance(c, obstacle) < limit:
                    return True
        for a, b in self.self_pairs:
            for c in pb.getClosestPoints(self.body, self.body, 0.0, a, b, physicsClientId=self.client):
                if c[8] < limit and self._distance(c, self.body) < limit:
                    return True
        return False

    def clearance(self, config: np.ndarray, cap: float) -> float:
        """How near (m) the object at ξ is to touching, up to `cap`: a lower bound on its signed
        distance to the obstacles (the nearest reported distance plus the least convex-mesh
        margins it can leave out), or half the smallest true distance between its checked link
        pairs (two links that each move by d close their gap by at most 2 d) — `cap` if nothing
        is nearer, negative when ξ may penetrate. No point of the object moving by less than this
        hits anything."""
        self.set_configuration(config)
        nearest = cap
        for obstacle in self.obstacles:
            contacts = pb.getClosestPoints(self.body, obstacle, cap, physicsClientId=self.client)
            if contacts:  # (the reported distance plus the margins; the nearest reported first)
                c = min(contacts, key=lambda c: c[8])
                nearest = min(nearest, c[8] + self._least_margins[obstacle])
        for a, b in self.self_pairs:
            for c in pb.getClosestPoints(self.body, self.body, 2 * cap, a, b, physicsClientId=self.client):
                nearest = min(nearest, 0.5 * self._distance(c, self.body))
        return nearest

    def penetrations(self, config: np.ndarray, include_self: bool = False) -> list[Contact]:
        """All contacts deeper than the tolerance between the object at ξ and the obstacles
        (and, with `include_self`, between its non-adjacent links, named 'itself')."""
        self.set_configuration(config)
        return self.penetrations_now(include_self)

    def penetrations_now(self, include_self: bool = False) -> list[Contact]:
        """As `penetrations`, where the object is now — without placing it (placing resets its
        velocities, which a running simulation must keep)."""
        return [Contact(depth=-d, normal=np.asarray(c[7]), obstacle=name)
                for name, c, d in self._contacts(include_self) if d < -self.tolerance]  # fmt: skip

    # ---- extents -------------------------------------------------------------------------
    def obstacle_aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (lower, upper corner, m) of all obstacles together."""
        lows, highs = [], []
        for body in self.obstacles:
            for link in range(-1, pb.getNumJoints(body, physicsClientId=self.client)):
                lo, hi = pb.getAABB(body, link, physicsClientId=self.client)
                lows.append(lo)
                highs.append(hi)
        if not lows:
            return np.zeros(3), np.zeros(3)
        return np.min(lows, axis=0), np.max(highs, axis=0)

    def object_radius(self) -> float:
        """The object's reach (m): the radius of a ball about the base centre of mass that holds
        the object at every joint configuration (sampled as for self-collision, α = 0 included),
        from the links' bounding boxes. Computed once."""
        if self._radius is None:
            reach = 0.0
            for joints in [np.zeros(self.chain.dof_count), *self.joint_samples()]:
                self.set_configuration(make_configuration([0.0, 0.0, 0.0], [0, 0, 0, 1], joints))
                for box in self._link_boxes():
                    reach = max(reach, float(np.linalg.norm(np.abs(box).max(axis=0))))
            self._radius = reach
        return self._radius

    def link_radii(self) -> np.ndarray:
        """Per link (base first), the radius (m) of a ball about its centre of mass that holds its
        collision geometry: the farthest corner of its bounding box. Computed once."""
        if self._link_radii is None:
            zero = make_configuration([0.0, 0.0, 0.0], [0, 0, 0, 1], np.zeros(self.chain.dof_count))
            self.set_configuration(zero)
            centres = link_com_frames(self.chain, zero[None])[0][0]
            radii = []
            for (lo, hi), centre in zip(self._link_boxes(), centres):
                corners = np.stack(np.meshgrid(*zip(lo, hi), indexing="ij"), axis=-1).reshape(-1, 3)
                radii.append(float(np.max(np.linalg.norm(corners - centre, axis=1))))
            self._link_radii = np.array(radii)
        return self._link_radii

    def _link_boxes(self) -> list[np.ndarray]:
        """Each link's axis-aligned bounding box where the object is now (base first), as its
        lower and upper corner (2, 3) in m."""
        links = range(-1, pb.getNumJoints(self.body, physicsClientId=self.client))
        return [np.asarray(pb.getAABB(self.body, link, physicsClientId=self.client)) for link in links]

    def reach(self) -> Reach:
        """How far the object's points may move as its configuration changes (`kinematics.Reach`)."""
        if self._reach is None:
            self._reach = Reach.of(self.chain, self.link_radii())
        return self._reach


_PROCESS_WORLD: dict[str, World] = {}


def process_world(scene: Scene, tolerance: float) -> World:
    """This process's world for `scene` and `tolerance`, created on first use and then reused.

    Worker processes analyse many frames of one scene; loading it once per process keeps a task's
    set-up to microseconds. A different scene replaces (and closes) the previous world.
    """
    key = json.dumps([scene.to_dict(), tolerance], sort_keys=True)
    if key not in _PROCESS_WORLD:
        for old in _PROCESS_WORLD.values():
            old.close()
        _PROCESS_WORLD.clear()
        _PROCESS_WORLD[key] = World(scene, tolerance=tolerance)
    return _PROCESS_WORLD[key]


def chain_from_body(body: int, client: int, joint_limit: float | None = None) -> Chain:
    """Read masses, joint tree and frames of a loaded PyBullet body into a `Chain`.

    Revolute joints become degrees of freedom (in joint order), fixed joints rigid links;
    any other joint type is a ConfigError. `joint_limit` (rad) overrides the URDF limits.
    """
    n = pb.getNumJoints(body, physicsClientId=client)
    masses = [pb.getDynamicsInfo(body, -1, physicsClientId=client)[0]]
    names = [pb.getBodyInfo(body, physicsClientId=client)[0].decode()]
    columns: list[list[Any]] = [[] for _ in range(9)]
    parent, opos, oorn, axis, dof, cpos, corn, lower, upper = columns
    for j in range(n):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        dyn = pb.getDynamicsInfo(body, j, physicsClientId=client)
        if info[2] not in (REVOLUTE, FIXED):
            raise ConfigError(f"object: joint '{info[1].decode()}' is not revolute or fixed (unsupported)")
        masses.append(dyn[0])
        names.append(info[12].decode())
        parent.append(info[16] + 1)
        opos.append(info[14])
        oorn.append(info[15])
        axis.append(info[13])
        cpos.append(dyn[3])
        corn.append(dyn[4])
        if info[2] == REVOLUTE:
            dof.append(len(lower))
            lo, hi = (info[8], info[9]) if joint_limit is None else (-joint_limit, joint_limit)
            if not lo < hi:
                raise ConfigError(
                    f"object: joint '{info[1].decode()}' has no finite limits; set object.joint_limit"
                )
            lower.append(lo)
            upper.append(hi)
        else:
            dof.append(-1)

    def arr(values: list[Any], width: int) -> np.ndarray:
        return np.asarray(values, dtype=float).reshape(-1, width)

    return Chain(
        masses=np.asarray(masses, dtype=float),
        parent=np.asarray(parent, dtype=int),
        origin_position=arr(opos, 3),
        origin_orientation=arr(oorn, 4),
        axis=arr(axis, 3),
        dof=np.asarray(dof, dtype=int),
        com_position=arr(cpos, 3),
        com_orientation=arr(corn, 4),
        lower=np.asarray(lower, dtype=float),
        upper=np.asarray(upper, dtype=float),
        link_names=tuple(names),
    )
