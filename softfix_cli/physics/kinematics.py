"""Forward kinematics of a tree of rigid links, vectorised over many configurations.

A `Chain` holds what the energy needs from a URDF: link masses, the joint tree and the frames
between links (as PyBullet reports them: each joint frame relative to its parent link's centre
of mass frame, each link's centre of mass relative to its joint frame). `link_com_positions`
maps N configurations to the N × n_links world positions of the links' centres of mass.
No PyBullet here: `body_chain.chain_from_body` extracts a Chain from a loaded body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .configuration import (
    JOINTS,
    POSITION,
    QUATERNION,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_rotate,
    rotation_angle,
)


@dataclass(frozen=True)
class Chain:
    """The mass and joint structure of an articulated object.

    Link 0 is the base; link i ≥ 1 hangs from joint i − 1. Arrays are indexed by joint:
    `parent[j]` is the link the joint attaches to, `origin_position[j]` / `origin_orientation[j]`
    the joint frame in that link's centre-of-mass frame (m, quaternion xyzw), `axis[j]` the unit
    rotation axis in the joint frame, `dof[j]` the index of the joint's angle in α (−1 for a
    fixed joint), `com_position[j]` / `com_orientation[j]` the child link's centre-of-mass frame
    in the joint frame. `masses` (kg) has one entry per link. `lower`/`upper` bound each joint
    angle α (rad).
    """

    masses: np.ndarray
    parent: np.ndarray
    origin_position: np.ndarray
    origin_orientation: np.ndarray
    axis: np.ndarray
    dof: np.ndarray
    com_position: np.ndarray
    com_orientation: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    link_names: tuple[str, ...] = ()

    @property
    def link_count(self) -> int:
        return int(len(self.masses))

    @property
    def dof_count(self) -> int:
        return int(np.count_nonzero(self.dof >= 0))

    @property
    def total_mass(self) -> float:
        return float(np.sum(self.masses))

    @cached_property
    def planar(self) -> PlanarChain | None:
        """The chain as a `PlanarChain` (one joint axis, no frame rotations), or None."""
        return planar_form(self)

    @staticmethod
    def rigid(mass: float) -> Chain:
        """A single rigid link of `mass` kg (no joints)."""
        empty3, empty4 = np.zeros((0, 3)), np.zeros((0, 4))
        return Chain(
            masses=np.array([float(mass)]),
            parent=np.zeros(0, dtype=int),
            origin_position=empty3,
            origin_orientation=empty4,
            axis=empty3,
            dof=np.zeros(0, dtype=int),
            com_position=empty3,
            com_orientation=empty4,
            lower=np.zeros(0),
            upper=np.zeros(0),
            link_names=("base",),
        )


def link_com_frames(chain: Chain, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World centre-of-mass frames of every link for a batch of configurations.

    `configs` is (N, 7 + nj); returns positions (N, n_links, 3) in m and orientations
    (N, n_links, 4) as quaternions (x, y, z, w).
    """
    configs = np.atleast_2d(configs)
    if chain.planar is not None:
        return planar_link_frames(chain.planar, configs)
    return tree_link_frames(chain, configs)


def tree_link_frames(chain: Chain, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`link_com_frames` of any tree of links, walking it joint by joint ((N, 7 + nj) configs)."""
    n = configs.shape[0]
    positions = np.empty((n, chain.link_count, 3))
    orientations = np.empty((n, chain.link_count, 4))
    positions[:, 0] = configs[:, POSITION]
    orientations[:, 0] = configs[:, QUATERNION]
    angles = configs[:, JOINTS]
    for j in range(chain.link_count - 1):
        p = chain.parent[j]
        q_parent = orientations[:, p]
        joint_pos = positions[:, p] + quat_rotate(q_parent, chain.origin_position[j])
        joint_rot = quat_multiply(q_parent, np.broadcast_to(chain.origin_orientation[j], q_parent.shape))
        if chain.dof[j] >= 0:
            turn = quat_from_axis_angle(chain.axis[j], angles[:, chain.dof[j]])
            joint_rot = quat_multiply(joint_rot, turn)
        positions[:, j + 1] = joint_pos + quat_rotate(joint_rot, chain.com_position[j])
        orientations[:, j + 1] = quat_multiply(
            joint_rot, np.broadcast_to(chain.com_orientation[j], joint_rot.shape)
        )
    return positions, orientations


def link_com_positions(chain: Chain, configs: np.ndarray) -> np.ndarray:
    """World positions (N, n_links, 3) in m of every link's centre of mass."""
    if chain.link_count == 1:
        return np.atleast_2d(configs)[:, None, POSITION]
    return link_com_frames(chain, configs)[0]


@dataclass(frozen=True)
class Reach:
    """How far the object's points may move when its configuration changes, without forward
    kinematics: every point lies within `base` (m) of the base's centre of mass, and every point
    beyond joint j within `joints[j]` (m) of that joint's origin, at any joint angles (bounds by
    the triangle inequality along the chain). Turning the base by a half-angle φ about its centre,
    shifting it by Δr and turning each joint by Δα_j in turn moves no point further than
    |Δr| + 2 base sin φ + Σ joints_j |Δα_j|.
    """

    base: float
    joints: np.ndarray

    @staticmethod
    def of(chain: Chain, radii: np.ndarray) -> Reach:
        """The reach of `chain` whose link l's geometry lies within `radii[l]` (m) of its centre."""
        hop = np.linalg.norm(chain.origin_position, axis=1) + np.linalg.norm(chain.com_position, axis=1)
        depth = np.zeros(chain.link_count)  # a bound on |c_l − c_0| (m)
        for j in range(chain.link_count - 1):
            depth[j + 1] = depth[chain.parent[j]] + hop[j]
        joints = np.zeros(chain.dof_count)
        for j in np.flatnonzero(chain.dof >= 0).tolist():
            beyond = [j + 1, *_descendants(chain, j + 1)]
            # from joint j's origin to link l's centre: c_{j+1} − origin_j, then the hops below
            below = depth[beyond] - depth[j + 1] + radii[beyond]
            joints[chain.dof[j]] = float(np.linalg.norm(chain.com_position[j]) + np.max(below))
        return Reach(base=float(np.max(depth + radii)), joints=joints)

    def speed(self, a: np.ndarray, b: np.ndarray) -> float:
        """A bound (m) on how far any point moves per unit of t along the edge a → b (position and
        joints linear in t, the rotation at a constant rate): between the states at t and t' no
        point moves further than |t' − t| times this, |Δr| + 2 base φ + Σ joints_j |Δα_j| with φ the
        half-angle of the edge's turn (sin x ≤ x)."""
        linear = float(np.linalg.norm(b[POSITION] - a[POSITION]))
        linear += float(self.joints @ np.abs(b[JOINTS] - a[JOINTS]))
        return linear + 2.0 * self.base * float(rotation_angle(a[QUATERNION], b[QUATERNION]))

    def step_bounds(self, a: np.ndarray, b: np.ndarray, n: int, steps: np.ndarray) -> np.ndarray:
        """Upper bounds (m) on how far any point moves between two states of the edge a → b that are
        `steps` apart, in states k / n (position and joints change linearly along an edge, the
        rotation at a constant rate)."""
        linear = float(np.linalg.norm(b[POSITION] - a[POSITION]))
        linear += float(self.joints @ np.abs(b[JOINTS] - a[JOINTS]))
        turn = float(rotation_angle(a[QUATERNION], b[QUATERNION]))
        fraction = np.asarray(steps, dtype=float) / n
        chord = 2.0 * self.base * np.sin(np.minimum(fraction * turn, np.pi / 2))
        bounds: np.ndarray = fraction * linear + chord
        return bounds


@dataclass(frozen=True)
class MomentBound:
    """An upper bound `value` (kg·m) on the length of the mass moment Σ mₗ (cₗ − c₀) of a chain
    about its base's centre of mass over a box of joint angles, and whether it is `exact` (attained
    at a posture in the box)."""

    value: float
    exact: bool


def moment_bound(chain: Chain, lower: np.ndarray, upper: np.ndarray) -> MomentBound:
    """max |Σₗ mₗ (cₗ − c₀)| over joint angles α in the box [`lower`, `upper`] (rad), bounded in
    closed form link by link (M times it is how far below the base its centre of mass can hang).

    The moment is a sum over links of Gₗ turned by link l's frame: Gₗ = (mass of l and the links
    below it) × l's centre in its joint frame, plus (mass below each child joint) × that joint's
    origin — the vectors fixed in l's frame (a fixed joint's child joins its parent's term). So
    |Σ mₗ (cₗ − c₀)| ≤ Σₗ |Gₗ| (the triangle inequality), for any tree. For a planar chain (one
    joint axis a, no frame rotations) each Gₗ's part along a never turns, so the bound is
    √(|Σ Aₗ|² + (Σ |Pₗ|)²) with Aₗ, Pₗ the parts of Gₗ along and across a; it is exact when
    some posture in the box turns every Pₗ the same way: consecutive nonzero Pₖ, Pₗ (k < l) at
    angles φₖ, φₗ about a need αₖ₊₁ + … + αₗ ≡ φₖ − φₗ (mod 2π) inside the box's sum of their
    ranges. A straight chain or fish with limits about 0 is aligned at α = 0, so its bound is
    the moment of the straight posture. Otherwise (other planar boxes, trees, tilted frames)
    the bound is conservative, not exact."""
    n = chain.link_count
    if n == 1:
        return MomentBound(0.0, True)
    below = chain.masses.astype(float).copy()  # mass of each link and the links below it (kg)
    for j in reversed(range(n - 1)):
        below[chain.parent[j]] += below[j + 1]
    # Gₗ in link l's centre-of-mass frame: c in the joint frame, turned back by the com frame.
    inverse = quat_conjugate(chain.com_orientation)
    groups = np.zeros((n, 3))
    groups[1:] = below[1:, None] * quat_rotate(inverse, chain.com_position)
    for j in range(n - 1):
        groups[chain.parent[j]] += below[j + 1] * chain.origin_position[j]
    planar = chain.planar
    if planar is not None:
        return _planar_moment_bound(planar.axis, groups, lower, upper)
    alive = np.ones(n, dtype=bool)
    for j in reversed(range(n - 1)):  # (children come after their parents)
        if chain.dof[j] < 0:
            turn = quat_multiply(chain.origin_orientation[j], chain.com_orientation[j])
            groups[chain.parent[j]] += quat_rotate(turn, groups[j + 1])
            alive[j + 1] = False
    return MomentBound(float(np.sum(np.linalg.norm(groups[alive], axis=1))), False)


def _planar_moment_bound(axis: np.ndarray, groups: np.ndarray, lower: np.ndarray,
                         upper: np.ndarray) -> MomentBound:  # fmt: skip
    """`moment_bound` of a planar chain whose link l's term Gₗ (kg·m, in its frame) turns by the
    cumulative angle θₗ₋₁ = α₀ + … + αₗ₋₁ about `axis` (θ = 0 for the base)."""
    along = groups @ axis
    across = groups - np.outer(along, axis)
    sizes = np.linalg.norm(across, axis=1)
    value = math.hypot(float(np.sum(along)), float(np.sum(sizes)))
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.5:
        e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    angles = np.arctan2(across @ e2, across @ e1)
    nonzero = np.flatnonzero(sizes > 1e-12 * max(float(np.max(sizes)), 1e-300))
    exact = True
    for k, m in zip(nonzero, nonzero[1:]):
        low, high = float(np.sum(lower[k:m])), float(np.sum(upper[k:m]))  # θₘ₋₁ − θₖ₋₁ = αₖ + … + αₘ₋₁
        wanted = float(angles[k] - angles[m])
        # some wanted + 2πm in [low, high]
        exact &= math.floor((high - wanted) / (2 * math.pi)) >= math.ceil((low - wanted) / (2 * math.pi))
    return MomentBound(value, exact)


def _descendants(chain: Chain, link: int) -> list[int]:
    """The links below `link` in the tree."""
    out, frontier = [], [link]
    while frontier:
        children = [j + 1 for j in range(chain.link_count - 1) if chain.parent[j] in frontier]
        out += children
        frontier = children
    return out


def hold_link(
    chain: Chain, configs: np.ndarray, link: np.ndarray, position: np.ndarray, orientation: np.ndarray
) -> np.ndarray:
    """`configs` (N, 7 + nj) with their base pose moved so that link `link[i]`'s centre-of-mass
    frame is at `position[i]` (m) with `orientation[i]` (quaternion xyzw), the joints unchanged:
    the configurations that bend the chain about that link instead of about the base."""
    n = len(configs)
    relative = configs.copy()
    relative[:, POSITION] = 0.0
    relative[:, QUATERNION] = (0.0, 0.0, 0.0, 1.0)
    offsets, turns = link_com_frames(chain, relative)  # (the link's frame in the base's)
    rows = np.arange(n)
    inverse = quat_conjugate(turns[rows, link])
    base = quat_multiply(orientation, inverse)
    held = configs.copy()
    held[:, QUATERNION] = base
    held[:, POSITION] = position - quat_rotate(base, offsets[rows, link])
    return held


def highest_link(chain: Chain, configs: np.ndarray) -> np.ndarray:
    """Index (N,) of the link whose centre of mass is highest (largest world z, m) in each of
    `configs` (N, 7 + nj); the lowest index among equals. A chain lying across an edge (a bowl's
    rim) is highest where it crosses it, so this is the link to turn about to put each side of the
    chain on the other side of the edge (`turn_about_vertical`)."""
    heights = link_com_positions(chain, np.atleast_2d(configs))[:, :, 2]
    return np.asarray(np.argmax(heights, axis=1))


def turn_about_vertical(chain: Chain, configs: np.ndarray, link: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """`configs` (N, 7 + nj) with the whole object turned by `angle[i]` (rad, right-handed about
    +z) about the vertical line through link `link[i]`'s centre of mass, the joints unchanged.

    A rigid motion about a vertical axis keeps every point's height, so gravitational energy is
    unchanged, and it keeps the joint angles, so elastic energy is too: E of the turned
    configuration equals E of the original exactly (up to rounding). The held link's centre stays
    where it was; every other point's (x, y) turns by the angle about it."""
    configs = np.atleast_2d(configs)
    n = len(configs)
    pivot = link_com_positions(chain, configs)[np.arange(n), link]
    cos, sin = np.cos(angle), np.sin(angle)
    dx, dy = configs[:, 0] - pivot[:, 0], configs[:, 1] - pivot[:, 1]
    turned = configs.copy()
    turned[:, 0] = pivot[:, 0] + cos * dx - sin * dy
    turned[:, 1] = pivot[:, 1] + sin * dx + cos * dy
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), (n, 3))
    quaternion = quat_multiply(quat_from_axis_angle(up, angle), configs[:, QUATERNION])
    turned[:, QUATERNION] = quaternion / np.linalg.norm(quaternion, axis=1, keepdims=True)
    return turned


#: The matrices (nj, 3) that multiply cos θ and sin θ (N, nj) in a sum over joints.
CosSin = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PlanarChain:
    """A serial chain whose joints all turn about one fixed axis: each link hangs from the
    previous one, with no rotation in the joint origins or centre-of-mass frames (chains, fish).

    For such a chain the mass-weighted sum of link centres relative to the base centre is a sum
    of terms in cos/sin of the cumulative joint angles, evaluated without walking the tree.
    `axis` is the common joint axis, `origin[j]` / `com[j]` the joint origin in the parent's
    centre-of-mass frame and the child's centre in the joint frame (m), `tail_mass[j]` the mass
    (kg) of all links beyond joint j.
    """

    axis: np.ndarray
    origin: np.ndarray
    com: np.ndarray
    tail_mass: np.ndarray

    @cached_property
    def origin_terms(self) -> np.ndarray:
        """`rodrigues_terms` of the joint origins (3, nj, 3)."""
        return rodrigues_terms(self.axis, self.origin)

    @cached_property
    def com_terms(self) -> np.ndarray:
        """`rodrigues_terms` of the centres of mass (3, nj, 3)."""
        return rodrigues_terms(self.axis, self.com)

    @cached_property
    def weighted_terms(self) -> tuple[CosSin, CosSin, np.ndarray]:
        """The joint origins' and centres' terms weighted by the mass beyond each joint, as the
        matrices (nj, 3) that multiply cos θ and sin θ, and the constant part (3,), in kg·m:
        m R(θ) v = m (v − (v·a) a) cos θ + m (a × v) sin θ + m (v·a) a."""
        out = []
        fixed = np.zeros(3)
        for v, cross, along in (self.origin_terms, self.com_terms):
            m = self.tail_mass[:, None]
            out.append((m * (v - along), m * cross))
            fixed += np.sum(m * along, axis=0)
        return out[0], out[1], fixed


def planar_form(chain: Chain) -> PlanarChain | None:
    """The chain as a PlanarChain, or None when it is not one."""
    nj = chain.link_count - 1
    if nj == 0 or chain.dof_count != nj:
        return None
    identity = np.array([0.0, 0.0, 0.0, 1.0])
    serial = np.array_equal(chain.parent, np.arange(nj)) and np.array_equal(chain.dof, np.arange(nj))
    aligned = np.allclose(chain.origin_orientation, identity) and np.allclose(chain.com_orientation, identity)
    if not (serial and aligned and np.allclose(chain.axis, chain.axis[0])):
        return None
    tail = np.cumsum(chain.masses[::-1])[::-1][1:]
    return PlanarChain(axis=chain.axis[0].copy(), origin=chain.origin_position.copy(),
                       com=chain.com_position.copy(), tail_mass=tail)  # fmt: skip


def cumulative_angles(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A planar chain's cumulative angles (rad, (N, nj) each) before and after each joint:
    θ_{j−1} (0 for the first) and θ_j = α_0 + … + α_j."""
    theta = np.cumsum(np.atleast_2d(angles), axis=1)
    before = np.concatenate([np.zeros((theta.shape[0], 1)), theta[:, :-1]], axis=1)
    return before, theta


def planar_link_frames(planar: PlanarChain, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`link_com_frames` of a planar chain, without walking it: link j + 1's centre is the base's
    plus the rotated sum of the steps of `planar_weighted_offset`, and its frame is the base's
    turned about the joint axis by the cumulative angle θ_j."""
    base, turn = configs[:, POSITION], configs[:, QUATERNION]
    before, theta = cumulative_angles(configs[:, JOINTS])
    steps = _rotate_about(planar.origin_terms, np.cos(before), np.sin(before))
    steps += _rotate_about(planar.com_terms, np.cos(theta), np.sin(theta))
    turns = np.broadcast_to(turn[:, None], (*theta.shape, 4))
    beyond = base[:, None] + quat_rotate(turns, np.cumsum(steps, axis=1))
    positions = np.concatenate([base[:, None], beyond], axis=1)
    frames = quat_multiply(turns, quat_from_axis_angle(planar.axis, theta))
    return positions, np.concatenate([turn[:, None], frames], axis=1)


def rodrigues_terms(axis: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v (nj, 3), a × v and (v · a) a for unit `axis` a, stacked (3, nj, 3): the parts of Rodrigues'
    formula that do not depend on the angle (computed once per chain, not once per call)."""
    return np.stack([v, np.cross(axis, v), np.outer(v @ axis, axis)])


def _rotate_about(terms: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """Rodrigues: v (nj, 3) turned about a unit axis by angles given as cos, sin (N, nj), from
    the axis's `rodrigues_terms` of v."""
    v, cross, along = terms
    turned: np.ndarray = v * cos[..., None] + cross * sin[..., None] + along * (1.0 - cos)[..., None]
    return turned


def planar_weighted_offset(planar: PlanarChain, angles: np.ndarray) -> np.ndarray:
    """Σ_i m_i (c_i − c_0) over the non-base links, in the base link's frame, (N, 3) in kg·m.

    With θ_j the cumulative angle after joint j, link j+1's centre sits
    R(θ_{j−1}) o_j + R(θ_j) c_j beyond link j's, so each joint's step counts with the mass of
    every link beyond it. By Rodrigues' formula the sum is linear in the cosines and sines of the
    angles: a few (N, nj) × (nj, 3) products with `PlanarChain.weighted_terms`.
    """
    before, theta = cumulative_angles(angles)
    (o_cos, o_sin), (c_cos, c_sin), fixed = planar.weighted_terms
    offset: np.ndarray = np.cos(before) @ o_cos + np.sin(before) @ o_sin
    offset += np.cos(theta) @ c_cos + np.sin(theta) @ c_sin + fixed
    return offset
