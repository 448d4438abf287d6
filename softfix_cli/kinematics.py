"""Forward kinematics of a tree of rigid links, vectorised over many configurations.

A `Chain` holds what the energy needs from a URDF: link masses, the joint tree and the frames
between links (as PyBullet reports them: each joint frame relative to its parent link's centre
of mass frame, each link's centre of mass relative to its joint frame). `link_com_positions`
maps N configurations to the N × n_links world positions of the links' centres of mass.
No PyBullet here: `world.chain_from_body` extracts a Chain from a loaded body.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .configuration import (
    JOINTS,
    POSITION,
    QUATERNION,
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


Frames = tuple[np.ndarray, np.ndarray]


def displacement_bounds(radii: np.ndarray, a: Frames, b: Frames) -> np.ndarray:
    """Upper bounds (m) on how far any point of the object moves between two configurations, one
    per pair of rows of their `link_com_frames` a and b ((N, n_links, 3) positions and
    (N, n_links, 4) orientations).

    A point of link l sits within `radii[l]` (m) of the link's centre of mass c, so it moves by at
    most |Δc| + 2 r sin(φ), with φ the half-angle (`rotation_angle`) the link turns by: the chord
    of its turn about c. The bound is the largest over the links.
    """
    moved = np.linalg.norm(b[0] - a[0], axis=-1) + 2.0 * radii * np.sin(rotation_angle(a[1], b[1]))
    bounds: np.ndarray = np.max(moved, axis=-1)
    return bounds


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
    inverse = turns[rows, link] * np.array([-1.0, -1.0, -1.0, 1.0])
    base = quat_multiply(orientation, inverse)
    held = configs.copy()
    held[:, QUATERNION] = base
    held[:, POSITION] = position - quat_rotate(base, offsets[rows, link])
    return held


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


def planar_link_frames(planar: PlanarChain, configs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`link_com_frames` of a planar chain, without walking it: link j + 1's centre is the base's
    plus the rotated sum of the steps of `planar_weighted_offset`, and its frame is the base's
    turned about the joint axis by the cumulative angle θ_j."""
    base, turn = configs[:, POSITION], configs[:, QUATERNION]
    theta = np.cumsum(configs[:, JOINTS], axis=1)
    before = np.concatenate([np.zeros((len(configs), 1)), theta[:, :-1]], axis=1)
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
    every link beyond it.
    """
    theta = np.cumsum(np.atleast_2d(angles), axis=1)
    before = np.concatenate([np.zeros((theta.shape[0], 1)), theta[:, :-1]], axis=1)
    steps = _rotate_about(planar.origin_terms, np.cos(before), np.sin(before))
    steps += _rotate_about(planar.com_terms, np.cos(theta), np.sin(theta))
    offset: np.ndarray = np.einsum("nj,njk->nk", np.broadcast_to(planar.tail_mass, theta.shape), steps)
    return offset
