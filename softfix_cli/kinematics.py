"""Forward kinematics of a tree of rigid links, vectorised over many configurations.

A `Chain` holds what the energy needs from a URDF: link masses, the joint tree and the frames
between links (as PyBullet reports them: each joint frame relative to its parent link's centre
of mass frame, each link's centre of mass relative to its joint frame). `link_com_positions`
maps N configurations to the N × n_links world positions of the links' centres of mass.
No PyBullet here: `world.chain_from_body` extracts a Chain from a loaded body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .configuration import JOINTS, POSITION, QUATERNION, quat_from_axis_angle, quat_multiply, quat_rotate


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
