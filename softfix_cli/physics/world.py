"""The PyBullet world of one process: the loaded scene, and "is ξ in collision?".

This is the only module that talks to PyBullet for collision checking (the drop simulation in
`simulate.py` steps the same world; loading the scene is `loading`'s). A configuration is in
collision when the object penetrates an obstacle — or itself, between links that are not parent
and child — deeper than the collision tolerance (m). We use `getClosestPoints(…, distance=0)`,
which needs no simulation step and reports signed distances. PyBullet pads convex meshes with a
hidden collision margin (1 mm: a reported distance is the true one minus the margins of both
shapes); the margins of links made only of convex meshes are added back to every distance, so the
tolerance means the same for meshes as for primitive shapes (spheres, capsules, boxes), which have
no margin.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..scene.specs import Scene
from .bullet import pb
from .configuration import make_configuration
from .kinematics import Reach, link_com_frames
from .loading import LoadedScene


@dataclass(frozen=True)
class Contact:
    """A penetration: `depth` > 0 in m, unit `normal` pointing from the obstacle into the object."""

    depth: float
    normal: np.ndarray
    obstacle: str


class World(LoadedScene):
    """A scene loaded in PyBullet (`LoadedScene`: the object, the obstacles, their margins) and the
    questions asked of it: where the object and the obstacles are, whether ξ is in collision, how
    deep or how near to touching, and the object's extents. Create one World per process and reuse
    it: loading costs milliseconds, a check microseconds.
    """

    # ---- placing ---------------------------------------------------------------------------
    def start_configuration(self) -> np.ndarray:
        """The configuration the scene config gives for the object (joints not given: 0 rad, or the
        limit nearest 0 where 0 is outside a joint's limits)."""
        spec = self.scene.chain_object
        joints = np.clip(np.zeros(self.chain.dof_count), self.chain.lower, self.chain.upper)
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

    def get_configuration(self) -> np.ndarray:
        """The object's current configuration in the (simulated) world."""
        pos, orn = pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        joints = (
            [s[0] for s in pb.getJointStates(self.body, self.dof_joints, physicsClientId=self.client)]
            if self.dof_joints
            else []
        )
        return make_configuration(pos, orn, joints)

    def base_inertial_offset(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """Where a body's base centre-of-mass frame sits in its URDF base link frame: position (m)
        and quaternion (PyBullet's poses of a base are those of this frame)."""
        info = pb.getDynamicsInfo(body, -1, physicsClientId=self.client)
        return np.asarray(info[3], dtype=float), np.asarray(info[4], dtype=float)

    # ---- checking --------------------------------------------------------------------------
    def _distance(self, contact: tuple[Any, ...], other: int) -> float:
        """The true signed distance (m) of a PyBullet contact between the object and body `other`:
        the reported one plus the convex-mesh margins of both links."""
        reported: float = contact[8]
        return (reported + self.margins[self.body].get(contact[3], 0.0)
                + self.margins[other].get(contact[4], 0.0))  # fmt: skip

    def _contacts(self, include_self: bool, within: float = 0.0) -> list[tuple[str, tuple[Any, ...], float]]:
        """(obstacle name, contact, true signed distance) of every contact the object has now
        (with the obstacles: those PyBullet reports within `within` m)."""
        out = []
        for name, obstacle in zip(self.obstacle_names, self.obstacles):
            for c in pb.getClosestPoints(self.body, obstacle, within, physicsClientId=self.client):
                out.append((name, c, self._distance(c, obstacle)))
        if include_self:
            for a, b in self.self_pairs:
                for c in pb.getClosestPoints(self.body, self.body, 0.0, a, b, physicsClientId=self.client):
                    out.append(("itself", c, self._distance(c, self.body)))
        return out

    def in_collision(self, config: np.ndarray, tolerance: float | None = None) -> bool:
        """True when ξ penetrates an obstacle (or the object itself) deeper than the collision
        tolerance (m; the world's own unless `tolerance` is given).

        An obstacle of one link whose bounding box (PyBullet's, which holds its collision
        geometry) lies farther than the object's reach (`Reach.base`: every point of the object
        is within it of the base's centre of mass, at any joint angles) from the base's centre of
        mass cannot touch the object — their true distance is positive — so (for a tolerance
        ≥ 0) it is not asked about: the answer is the one the full query gives, found sooner
        (`test_world_checks`)."""
        self.queries += 1
        values = self.set_configuration(config)
        limit = -(self.tolerance if tolerance is None else tolerance)
        x, y, z = values[0], values[1], values[2]
        reach = self._object_reach
        if reach is None:
            reach = self._object_reach = self.reach().base
            self.set_configuration(config)  # (the reach is computed once, at another posture)
        # The hot path: a reported distance is never above the true one, so most contacts are
        # dismissed before their margins are looked up.
        for obstacle, boxed in zip(self.obstacles, self._boxed_obstacles()):
            if boxed and limit <= 0.0:
                (lx, ly, lz), (hx, hy, hz) = pb.getAABB(obstacle, -1, physicsClientId=self.client)
                dx = max(lx - x, x - hx, 0.0)
                dy = max(ly - y, y - hy, 0.0)
                dz = max(lz - z, z - hz, 0.0)
                if dx * dx + dy * dy + dz * dz > reach * reach:
                    continue
            for c in pb.getClosestPoints(self.body, obstacle, 0.0, physicsClientId=self.client):
                if c[8] < limit and self._distance(c, obstacle) < limit:
                    return True
        for a, b in self.self_pairs:
            for c in pb.getClosestPoints(self.body, self.body, 0.0, a, b, physicsClientId=self.client):
                if c[8] < limit and self._distance(c, self.body) < limit:
                    return True
        return False

    def _boxed_obstacles(self) -> list[bool]:
        """Per obstacle, whether it is one link (its base), so that one `getAABB` bounds it."""
        if self._boxed is None:
            self._boxed = [pb.getNumJoints(o, physicsClientId=self.client) == 0 for o in self.obstacles]
        return self._boxed

    def separations(self, config: np.ndarray, cap: float) -> tuple[float, float]:
        """The smallest true signed distances (m) at ξ, as the collision check reads them (PyBullet's
        distances with the convex-mesh margins of both links added back): from the object to the
        obstacles, up to `cap`, and between its checked link pairs, up to 2 `cap` (`cap` / 2 `cap` if
        nothing is nearer; negative where they penetrate)."""
        self.queries += 1
        self.set_configuration(config)
        nearest = cap
        for obstacle in self.obstacles:
            for c in pb.getClosestPoints(self.body, obstacle, cap, physicsClientId=self.client):
                nearest = min(nearest, self._distance(c, obstacle))
        links = 2 * cap
        for a, b in self.self_pairs:
            for c in pb.getClosestPoints(self.body, self.body, 2 * cap, a, b, physicsClientId=self.client):
                links = min(links, self._distance(c, self.body))
        return nearest, links

    def clearance(self, config: np.ndarray, cap: float, include_self: bool = True) -> float:
        """How near (m) the object at ξ is to touching, up to `cap`: a lower bound on its signed
        distance to the obstacles (the nearest reported distance plus the least convex-mesh
        margins it can leave out), or (with `include_self`) half the smallest true distance
        between its checked link pairs (two links that each move by d close their gap by at most
        2 d) — `cap` if nothing is nearer, negative when ξ may penetrate. No point of the object
        moving by less than this hits anything."""
        self.queries += 1
        self.set_configuration(config)
        nearest = cap
        for obstacle in self.obstacles:
            contacts = pb.getClosestPoints(self.body, obstacle, cap, physicsClientId=self.client)
            if contacts:  # (the reported distance plus the margins; the nearest reported first)
                c = min(contacts, key=lambda c: c[8])
                nearest = min(nearest, c[8] + self._least_margins[obstacle])
        for a, b in self.self_pairs if include_self else ():
            for c in pb.getClosestPoints(self.body, self.body, 2 * cap, a, b, physicsClientId=self.client):
                nearest = min(nearest, 0.5 * self._distance(c, self.body))
        return nearest

    def contacts_within(
        self, config: np.ndarray, distance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The object's contacts at ξ with the obstacles whose true signed distance is at most
        `distance` (m): per contact, the object's link (K,; 0 the base, l the l-th PyBullet link
        + 1, as in `kinematics.Chain`), the nearest point on the object (K, 3; m, world), the
        unit normal from the obstacle into the object (K, 3) and the true signed distance (K,; m,
        negative inside)."""
        self.queries += 1
        self.set_configuration(config)
        near = [(c, d) for _, c, d in self._contacts(include_self=False, within=distance) if d <= distance]
        return (np.array([c[3] + 1 for c, _ in near], dtype=int),
                np.array([c[5] for c, _ in near], dtype=float).reshape(-1, 3),
                np.array([c[7] for c, _ in near], dtype=float).reshape(-1, 3),
                np.array([d for _, d in near], dtype=float))  # fmt: skip

    def deepest(self, config: np.ndarray) -> tuple[float, str]:
        """How deep (m, ≥ 0; 0 when it touches nothing) the object at ξ is inside an obstacle at
        its deepest contact, and that obstacle's name ('' if none)."""
        self.queries += 1
        self.set_configuration(config)
        contacts = self._contacts(include_self=False)
        if not contacts:
            return 0.0, ""
        name, _, distance = min(contacts, key=lambda contact: contact[2])
        return max(-distance, 0.0), name

    def penetrations(self, config: np.ndarray, include_self: bool = False) -> list[Contact]:
        """All contacts deeper than the tolerance between the object at ξ and the obstacles
        (and, with `include_self`, between its non-adjacent links, named 'itself')."""
        self.queries += 1
        self.set_configuration(config)
        return self.penetrations_now(include_self)

    def penetrations_now(self, include_self: bool = False) -> list[Contact]:
        """As `penetrations`, where the object is now — without placing it (placing resets its
        velocities, which a running simulation must keep)."""
        return [Contact(depth=-d, normal=np.asarray(c[7]), obstacle=name)
                for name, c, d in self._contacts(include_self) if d < -self.tolerance]  # fmt: skip

    # ---- extents ---------------------------------------------------------------------------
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

    def reach(self) -> Reach:
        """How far the object's points may move as its configuration changes (`kinematics.Reach`)."""
        if self._reach is None:
            self._reach = Reach.of(self.chain, self.link_radii())
        return self._reach


_PROCESS_WORLD: dict[str, World] = {}


def process_world(scene: Scene, tolerance: float | None) -> World:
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
