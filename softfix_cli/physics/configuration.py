"""Configurations ξ = (r, q, α) of an object as flat NumPy arrays, and their interpolation.

A configuration is a float array `[x, y, z, qx, qy, qz, qw, α_0, …, α_{nj-1}]`: the base link's
centre of mass r in m, its orientation q as a unit quaternion (x, y, z, w — PyBullet's order)
and the joint angles α in rad. Batches are arrays of shape (N, 7 + nj). Interpolation follows
OMPL's SE(3) × Rⁿ geodesic (linear in r and α, spherical-linear in q along the shorter arc),
so that energies evaluated here lie on the same edges OMPL checks for collision.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

POSITION = slice(0, 3)
QUATERNION = slice(3, 7)
JOINTS = slice(7, None)
BASE_DIMENSION = 7


def make_configuration(
    position: np.ndarray | Sequence[float],
    quaternion: np.ndarray | Sequence[float],
    joints: np.ndarray | Sequence[float] = (),
) -> np.ndarray:
    """One configuration array from its parts (the quaternion is normalised)."""
    q = np.asarray(quaternion, dtype=float)
    q = q / np.linalg.norm(q)
    return np.concatenate([np.asarray(position, dtype=float), q, np.asarray(joints, dtype=float)])


def joint_count(config: np.ndarray) -> int:
    """Number of joint angles in a configuration (or a batch of them)."""
    return int(np.shape(config)[-1]) - BASE_DIMENSION


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of (…, 4) quaternions in (x, y, z, w) order."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The conjugates (…, 4) of quaternions q: the inverse rotations of unit ones."""
    conjugate: np.ndarray = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return conjugate


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate (…, 3) vectors v by (…, 4) unit quaternions q."""
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * _cross(u, v)
    rotated: np.ndarray = v + w * t + _cross(u, t)
    return rotated


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of broadcastable (…, 3) vectors (np.cross costs more than the products here)."""
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def quat_from_axis_angle(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Unit quaternions (…, 4) for rotations by `angle` (rad) about unit `axis` (…, 3)."""
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.asarray(axis, dtype=float) * np.sin(half), np.cos(half)], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (…, 3, 3) of unit quaternions (…, 4)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def rotation_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """OMPL's SO(3) distance between unit quaternions: acos(|a·b|), in [0, π/2] rad."""
    dot = np.abs(np.sum(a * b, axis=-1))
    angle: np.ndarray = np.arccos(np.clip(dot, 0.0, 1.0))
    return angle


def distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """OMPL's distance in SE(3) × Rⁿ with unit weights: |Δr| (m) + SO(3) angle + |Δα| (rad)."""
    d: np.ndarray = np.linalg.norm(b[..., POSITION] - a[..., POSITION], axis=-1)
    d += rotation_angle(a[..., QUATERNION], b[..., QUATERNION])
    if joint_count(a):
        d += np.linalg.norm(b[..., JOINTS] - a[..., JOINTS], axis=-1)
    return d


def interpolate(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Configurations at fractions t ∈ [0, 1] (shape (N,)) along the geodesic from a to b.

    Returns an (N, 7 + nj) array: r and α linear in t, q by slerp along the shorter arc.
    """
    t = np.asarray(t, dtype=float)[:, None]
    out: np.ndarray = a[None, :] + t * (b - a)[None, :]
    qa, qb = a[QUATERNION], b[QUATERNION]
    dot = float(np.dot(qa, qb))
    if dot < 0.0:
        qb, dot = -qb, -dot
    theta = np.arccos(min(dot, 1.0))
    if theta < 1e-9:
        out[:, QUATERNION] = qa
    else:
        s = np.sin(theta)
        out[:, QUATERNION] = (np.sin((1.0 - t) * theta) * qa + np.sin(t * theta) * qb) / s
    # The ends exactly (a + 1·(b − a) can differ from b in the last bit): paths keep their endpoints.
    out[t[:, 0] == 0.0] = a
    out[t[:, 0] == 1.0] = b
    return out


def interpolate_path(
    waypoints: np.ndarray,
    counts: list[int] | np.ndarray,
    along: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = interpolate,
) -> np.ndarray:
    """All configurations of a piecewise-geodesic path, edge i split into counts[i] segments.

    The result starts at waypoints[0], ends at waypoints[-1] and holds each waypoint once. `along`
    interpolates one edge (default: this module's SE(3) × Rⁿ geodesic; a band's straight line).
    """
    pieces = [waypoints[:1]]
    for i, n in enumerate(counts):
        n = max(int(n), 1)
        pieces.append(along(waypoints[i], waypoints[i + 1], np.arange(1, n + 1) / n))
    return np.concatenate(pieces, axis=0)


def compose_poses(
    position: np.ndarray, quaternion: np.ndarray, offset_position: np.ndarray, offset_quaternion: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Poses (…, 3) m and (…, 4) of frames given in the frames (position, quaternion) as a fixed
    offset (offset_position m, offset_quaternion): p + R(q) p_off and q ⊗ q_off."""
    q = np.asarray(quaternion, dtype=float)
    offset_q = np.broadcast_to(np.asarray(offset_quaternion, dtype=float), q.shape)
    offset_p = np.broadcast_to(np.asarray(offset_position, dtype=float), q.shape[:-1] + (3,))
    return np.asarray(position, dtype=float) + quat_rotate(q, offset_p), quat_multiply(q, offset_q)


def segment_counts(
    a: np.ndarray, b: np.ndarray, position_step: float, rotation_step: float, joint_step: float
) -> np.ndarray:
    """OMPL's number of checked segments (≥ 1) on the geodesics a → b (batched (…, 7 + nj)) of a
    compound SE(3) × Rⁿ space: the largest of each part's distance over its longest valid segment
    (position in m, rotation angle and joint distance in rad)."""
    n = np.ceil(np.linalg.norm(b[..., POSITION] - a[..., POSITION], axis=-1) / position_step)
    n = np.maximum(n, np.ceil(rotation_angle(a[..., QUATERNION], b[..., QUATERNION]) / rotation_step))
    if joint_count(a):
        n = np.maximum(n, np.ceil(np.linalg.norm(b[..., JOINTS] - a[..., JOINTS], axis=-1) / joint_step))
    counts: np.ndarray = np.maximum(n, 1).astype(int)
    return counts


def segment_count(a: np.ndarray, b: np.ndarray, position_step: float, rotation_step: float,
                  joint_step: float) -> int:  # fmt: skip
    """`segment_counts` of one edge in plain floats (a planner's inner loop: no array overhead)."""
    ax, ay, az, aqx, aqy, aqz, aqw, *aj = a.tolist()
    bx, by, bz, bqx, bqy, bqz, bqw, *bj = b.tolist()
    n = math.ceil(math.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2) / position_step)
    dot = min(abs(aqx * bqx + aqy * bqy + aqz * bqz + aqw * bqw), 1.0)
    n = max(n, math.ceil(math.acos(dot) / rotation_step))
    if aj:
        n = max(n, math.ceil(math.sqrt(sum((q - p) ** 2 for p, q in zip(aj, bj))) / joint_step))
    return max(n, 1)
