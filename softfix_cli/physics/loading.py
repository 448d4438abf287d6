"""One scene loaded into a PyBullet client: the object and the obstacles, checked to be physics.

`ObstacleScene` loads the obstacles alone (`band_world.BandWorld` adds a band's capsules to it);
`LoadedScene` extends it with a chain object of rigid links. Every body is loaded from a
built-in asset's URDF, or the user's URDF or mesh made loadable by `scene.bodies`; `LoadedScene`
reads the object's chain (`body_chain`) and energy model. Each link's collision margin is
recorded: PyBullet pads convex meshes with a hidden margin (1 mm), which the collision queries
(`world`, `band_world`) add back to every distance; every other link gets a margin of 0, so that
boxes keep their sharp edges (`_sharpen`). It refuses an object that is not physics (a link
without mass or inertia, no collision geometry, a tolerance not small against the object) and a
scripted obstacle PyBullet would not move, picks the object's link pairs that can touch, sets
obstacle joints from the scene's values and places the object. Lengths in m, angles in rad,
masses in kg.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..files import file_digest
from ..scene.assets import asset_urdf
from ..scene.assets.search import pybullet_data_folder
from ..scene.assets.urdf_values import Role
from ..scene.bodies import prepare_body
from ..scene.decomposition import bulge_limit
from ..scene.specs import BodySpec, JointValues, Scene
from .body_chain import PRISMATIC, REVOLUTE, chain_from_body
from .bullet import captured, pb, reason
from .configuration import JOINTS, POSITION, QUATERNION, make_configuration
from .energy import EnergyModel
from .kinematics import Reach

#: The heaviest link an object may have (kg), and the largest collision tolerance against its reach.
MAX_MASS = 1e4
TOLERANCE_SHARE = 0.1
#: The automatic collision tolerance: 1 mm, or this share of the object's reach if that is less.
DEFAULT_TOLERANCE = 0.001
AUTOMATIC_TOLERANCE_SHARE = 0.02
#: Self-collision pairs closer than this (m) in some sampled joint configuration are checked.
SELF_MARGIN = 0.005
SELF_SAMPLES = 300


class ObstacleScene:
    """A PyBullet DIRECT client holding one scene's obstacles, without an object: their loading,
    joints, convex-mesh margins and digests. `LoadedScene` adds a chain object of rigid links,
    `band_world.BandWorld` a band.

    `tolerance` (m) is the penetration depth that still counts as free (None: `DEFAULT_TOLERANCE`;
    a subclass settles an automatic one from its object's size before the obstacles load, as the
    obstacles' mesh decompositions follow it: `bulge_limit`). `exact_edges` gives boxes and
    cylinders their sharp edges for checking (`_sharpen`); the drop simulation leaves PyBullet's
    rounded ones, which its contacts are tuned for.
    """

    def __init__(self, scene: Scene, tolerance: float | None = None, exact_edges: bool = True) -> None:
        self._connect(scene, tolerance, exact_edges)
        self._load_obstacles()

    def _connect(self, scene: Scene, tolerance: float | None, exact_edges: bool) -> None:
        """Open the client (gravity set) and the records the bodies' loading fills in."""
        self.scene = scene
        self.exact_edges = exact_edges
        self.tolerance = DEFAULT_TOLERANCE if tolerance is None else float(tolerance)
        #: How many collision queries (`in_collision`, `clearance`, `deepest`, `penetrations`: each
        #: places the object once) this world has answered: a run's work is the growth of this
        #: count (`PlanningContext.work`). Placements to measure the object itself are not counted.
        self.queries = 0
        self.client = pb.connect(pb.DIRECT)
        self._tmp = tempfile.TemporaryDirectory(prefix="softfix-assets-")
        pb.setGravity(0.0, 0.0, -scene.gravity, physicsClientId=self.client)
        self.obstacle_names = [o.name for o in scene.obstacles]
        #: Per loaded body, the collision margin (m) PyBullet adds to each link made of convex meshes.
        self.margins: dict[int, dict[int, float]] = {}
        #: The user's URDF and mesh files the bodies were made from.
        self.sources: list[Path] = []
        #: Per obstacle, the URDF `<mimic>` of its joints: follower name → (leader, multiplier, offset).
        self.mimic: list[dict[str, tuple[str, float, float]]] = []

    def _load_obstacles(self) -> None:
        """Load every obstacle, read its movable joints, set them from the scene's values, and
        check that a scripted obstacle's moving links can move."""
        scene = self.scene
        self.obstacles = [
            self._load(o, f"obstacles[{i}]", role="obstacle") for i, o in enumerate(scene.obstacles)
        ]
        #: Per obstacle, its movable joints (revolute and prismatic: rad and m), in joint order.
        self.obstacle_joints = [self._joints_of(b, (REVOLUTE, PRISMATIC)) for b in self.obstacles]
        for i, spec in enumerate(scene.obstacles):
            self._set_joints(self.obstacles[i], self.obstacle_joints[i],
                             self.obstacle_targets(i, spec.joints, f"obstacles[{i}].joints"))  # fmt: skip
            if spec.motion:
                self._check_moving(i)

    # ---- loading ---------------------------------------------------------------------------
    def _load(self, spec: BodySpec, key: str, role: Role) -> int:
        fixed = role == "obstacle"
        # (a fresh name per body and world: PyBullet caches a URDF by its path within a client)
        path = Path(self._tmp.name) / f"{key.replace('[', '_').replace(']', '')}.urdf"
        hull_links: frozenset[str] = frozenset()
        mimic: dict[str, tuple[str, float, float]] = {}
        if spec.asset is not None:
            path.write_text(asset_urdf(spec.asset, dict(spec.params)))
        else:
            if spec.collision.max_bulge is None:  # the decompositions' limit follows the tolerance
                collision = replace(spec.collision, max_bulge=bulge_limit(self.tolerance))
                spec = replace(spec, collision=collision)
            search = [Path(p) for p in self.scene.search_paths] + [pybullet_data_folder()]
            prepared = prepare_body(spec, key, role, search)
            path.write_text(prepared.urdf)
            hull_links, mimic = prepared.hull_links, prepared.mimic
            self.sources += prepared.sources
        if fixed:
            self.mimic.append(mimic)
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
        if self.exact_edges:
            self._sharpen(body)
        return body

    def _sharpen(self, body: int) -> None:
        """Give every link not made only of convex meshes a collision margin of 0.

        PyBullet keeps a box's (and a cylinder's) faces where they are but rounds its edges and
        corners with the body's collision margin (1 mm): measured on pybullet_data's tray, a sphere
        1.4 mm deep into a wall's top edge was reported 1.0 mm deep, and over the edge a path ran
        0.3 mm lower than the box allows. With margin 0 the distances of boxes are exact (to 1 µm
        there). Links made only of convex meshes keep their margin, which is taken off every
        distance instead (`World._distance`): it dilates a hull, so the correction is exact."""
        for link in range(-1, pb.getNumJoints(body, physicsClientId=self.client)):
            if link not in self.margins[body]:
                pb.changeDynamics(body, link, collisionMargin=0.0, physicsClientId=self.client)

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

    def _joints_of(self, body: int, types: tuple[int, ...]) -> list[int]:
        """Indices of a body's joints of the given PyBullet types."""
        n = pb.getNumJoints(body, physicsClientId=self.client)
        return [j for j in range(n) if pb.getJointInfo(body, j, physicsClientId=self.client)[2] in types]

    def _check_moving(self, index: int) -> None:
        """ConfigError unless every link a scripted obstacle's joints move has a mass > 0 kg: PyBullet
        does not move a massless link under position control, so the script would silently not run."""
        body, c = self.obstacles[index], self.client
        for j in self.obstacle_joints[index]:
            info = pb.getJointInfo(body, j, physicsClientId=c)
            mass = pb.getDynamicsInfo(body, j, physicsClientId=c)[0]
            if not (math.isfinite(mass) and mass > 0):
                raise ConfigError(
                    f"obstacles[{index}] (obstacle, moved by motion): joint '{info[1].decode()}' moves link "
                    f"'{info[12].decode()}' of mass {mass!r} kg; PyBullet does not move a massless link: "
                    "give it a mass > 0 kg in its URDF (its inertia is computed from its collision shapes)"
                )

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

    def source_digests(self) -> dict[str, str]:
        """The hex SHA-256 of each user file the bodies were made from, by path: what a run
        directory records so that a file edited after `simulate` is noticed (`rundir`)."""
        return {str(path): file_digest(path) for path in self.sources}

    def obstacle_targets(
        self, index: int, values: JointValues, key: str, previous: np.ndarray | None = None
    ) -> np.ndarray:
        """Joint values (rad or m) of obstacle `index`'s movable joints from a config value (see
        `JointValues`): one number for all, one per joint, or a mapping by joint name or PyBullet
        joint index. A joint not given keeps its `previous` value or, without one, starts at 0
        clipped into its limits; with a mapping, a joint with a URDF `<mimic>` that is not named
        follows its leader (value = multiplier × leader + offset)."""
        body, joints = self.obstacles[index], self.obstacle_joints[index]
        infos = [pb.getJointInfo(body, j, physicsClientId=self.client) for j in joints]
        if previous is not None:
            out = np.array(previous, dtype=float)
        else:  # (lower > upper: no limits)
            lower = np.array([i[8] if i[8] <= i[9] else -np.inf for i in infos])
            upper = np.array([i[9] if i[8] <= i[9] else np.inf for i in infos])
            out = np.clip(np.zeros(len(joints)), lower, upper)
        if not isinstance(values, dict):
            if len(values) in (0, 1):
                return out if not values else np.full(len(joints), values[0])
            if len(values) != len(joints):
                why = f"obstacle {index} has {len(joints)} movable joints"
                raise ConfigError(f"{key}: {len(values)} values given, {why}")
            return np.asarray(values, dtype=float)
        names = [info[1].decode() for info in infos]
        given: set[str] = set()
        for name, value in values.items():
            if name in names:
                k = names.index(name)
            elif name.isdigit() and int(name) in joints:
                k = joints.index(int(name))
            else:
                listed = ", ".join(f"{nm} ({j})" for nm, j in zip(names, joints)) or "none"
                why = f"obstacle {index} has no movable joint named or numbered {name!r} ({listed})"
                raise ConfigError(f"{key}.{name}: {why}")
            out[k] = value
            given.add(names[k])
        for follower, (leader, multiplier, offset) in self.mimic[index].items():
            if follower in names and follower not in given and leader in names:
                out[names.index(follower)] = multiplier * out[names.index(leader)] + offset
        return out

    def close(self) -> None:
        """Disconnect from PyBullet and delete generated asset files."""
        if self.client >= 0:
            pb.disconnect(physicsClientId=self.client)
            self.client = -1
        self._tmp.cleanup()

    # ---- placing and extents ----------------------------------------------------------------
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


class LoadedScene(ObstacleScene):
    """A PyBullet DIRECT client holding one scene's object and obstacles (`world.World` adds the
    collision queries).

    `tolerance` (m) is the penetration depth that still counts as free (None: automatic, see
    `automatic_tolerance`). `exact_edges` gives boxes and cylinders their sharp edges for checking
    (`_sharpen`); the drop simulation leaves PyBullet's rounded ones, which its contacts are tuned
    for.
    """

    def __init__(self, scene: Scene, tolerance: float | None = None, exact_edges: bool = True) -> None:
        self._connect(scene, tolerance, exact_edges)
        # The object first: an automatic tolerance follows its size, and the obstacles' mesh
        # decompositions follow the tolerance (`bulge_limit`).
        self.body, self._object_sources = -1, 0
        self._load_object()
        if tolerance is None:
            self.tolerance = automatic_tolerance(self.object_radius())
            if (
                bulge_limit(self.tolerance) < bulge_limit(DEFAULT_TOLERANCE)
                and scene.chain_object.asset is None
            ):
                self._load_object()  # (its own pieces, within the smaller object's tighter limit)
        self._load_obstacles()
        self._check_physics()
        self.self_pairs = self._non_adjacent_link_pairs()
        #: Per obstacle, the least margins (m) a distance between it and the object leaves out.
        own = self._least_margin(self.body)
        self._least_margins = {o: own + self._least_margin(o) for o in self.obstacles}

    # ---- loading ---------------------------------------------------------------------------
    def _load_object(self) -> None:
        """Load the object (again, replacing an earlier load) and read its chain and energy."""
        scene = self.scene
        if self.body >= 0:
            pb.removeBody(self.body, physicsClientId=self.client)
            del self.margins[self.body]
            self.sources = self.sources[: self._object_sources]
        self._object_sources = len(self.sources)
        self.body = self._load(scene.chain_object, "object", role="object")
        self.chain = chain_from_body(self.body, self.client, scene.chain_object.joint_limit)
        self.dof_joints = self._joints_of(self.body, (REVOLUTE,))
        if scene.chain_object.joint_limit is not None:
            for j in self.dof_joints:
                pb.changeDynamics(
                    self.body,
                    j,
                    jointLowerLimit=-scene.chain_object.joint_limit,
                    jointUpperLimit=scene.chain_object.joint_limit,
                    physicsClientId=self.client,
                )
        try:
            self.energy = EnergyModel.build(self.chain, scene.gravity, scene.chain_object.stiffness)
        except ValueError as exc:
            raise ConfigError(f"object.stiffness: {exc}") from None
        self._radius: float | None = None
        self._link_radii: np.ndarray | None = None
        self._reach: Reach | None = None
        self._object_reach: float | None = None  # (`Reach.base`, m, as a float for the hot path)
        self._boxed: list[bool] | None = None

    def _check_physics(self) -> None:
        """ConfigError unless every link of the object has a positive, finite mass (at most
        `MAX_MASS`) and inertia, some link has a collision shape, and the collision tolerance is
        small against the object."""
        c, spec = self.client, self.scene.chain_object
        what = f"object ({spec.urdf or spec.mesh or f'asset {spec.asset}'})"
        for link in range(-1, pb.getNumJoints(self.body, physicsClientId=c)):
            name = self.chain.link_names[link + 1]
            mass, _, inertia, *_ = pb.getDynamicsInfo(self.body, link, physicsClientId=c)
            if not (math.isfinite(mass) and 0 < mass <= MAX_MASS):
                why = f"expected > 0 and <= {MAX_MASS:g} kg: every link of the object has weight"
                raise ConfigError(f"{what}: link '{name}' has mass {mass!r} kg ({why})")
            if not all(math.isfinite(i) and i > 0 for i in inertia):
                why = "expected > 0; PyBullet computes it from the link's mass and collision shapes"
                raise ConfigError(f"{what}: link '{name}' has inertia {tuple(inertia)} kg·m² ({why})")
        links = range(-1, pb.getNumJoints(self.body, physicsClientId=c))
        if not any(pb.getCollisionShapeData(self.body, link, physicsClientId=c) for link in links):
            # (a link without collision geometry is fine in a body that has some: a motor's mass)
            why = "it would fall through everything; give a link a <collision> element"
            raise ConfigError(f"{what}: the object has no collision geometry ({why})")
        reach = self.object_radius()
        if self.tolerance > TOLERANCE_SHARE * reach:
            raise ConfigError(
                f"collision tolerance {self.tolerance:g} m is not small against the object (its reach is "
                f"{reach:.3g} m; at most {TOLERANCE_SHARE:g} of it: set analyze.collision_tolerance, or "
                "leave it out for the automatic one)"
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

    # ---- placing ---------------------------------------------------------------------------
    def set_configuration(self, config: np.ndarray) -> list[float]:
        """Place the object at configuration ξ (base centre of mass, orientation, joint angles);
        returns ξ as a list of floats. (PyBullet reads Python floats faster than NumPy's.)"""
        values: list[float] = (
            config.tolist() if isinstance(config, np.ndarray) else [float(v) for v in config]
        )
        pb.resetBasePositionAndOrientation(self.body, values[0:3], values[3:7], physicsClientId=self.client)
        if self.dof_joints:
            pb.resetJointStatesMultiDof(
                self.body, self.dof_joints, [[a] for a in values[7:]], physicsClientId=self.client
            )
        return values

    # ---- extents ---------------------------------------------------------------------------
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

    def _link_boxes(self) -> list[np.ndarray]:
        """Each link's axis-aligned bounding box where the object is now (base first), as its
        lower and upper corner (2, 3) in m."""
        links = range(-1, pb.getNumJoints(self.body, physicsClientId=self.client))
        return [np.asarray(pb.getAABB(self.body, link, physicsClientId=self.client)) for link in links]


def automatic_tolerance(reach: float) -> float:
    """The collision tolerance (m) softfix uses when a scene sets none: `DEFAULT_TOLERANCE` (1 mm),
    or `AUTOMATIC_TOLERANCE_SHARE` of the object's reach `reach` (m) if that is less — a 1 cm
    marble gets 0.17 mm, not a tolerance a fifth of its radius deep."""
    return min(DEFAULT_TOLERANCE, AUTOMATIC_TOLERANCE_SHARE * reach)
