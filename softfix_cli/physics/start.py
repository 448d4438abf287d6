"""Starts in resting contact: free a recorded configuration that sits slightly inside an obstacle.

A configuration recorded from a contact solver — softfix's own simulation, another simulator, a
motion-capture system — rests on the obstacles with small penetrations, which the collision
check (tolerance 1 mm by default) would call collision. `resolve_start` pushes such a start out
by the smallest translation that frees it and says how far it moved (`start_shift`); a start
that needs more than `max_start_correction` is an error, since no contact solver explains it.
The same `push_out` repairs certificate states (`planning.refine.certify`).
"""

from __future__ import annotations

import numpy as np

from ..errors import StartInCollisionError
from .configuration import JOINTS, POSITION
from .world import Contact, World

#: How far (rad) a recorded joint angle may overshoot its limit (PyBullet's limits are soft).
JOINT_OVERSHOOT = 0.01


def resolve_start(world: World, config: np.ndarray, max_correction: float) -> tuple[np.ndarray, float]:
    """Move a start that penetrates obstacles by the smallest translation that frees it.

    While some contact is deeper than the collision tolerance, the base is pushed along the
    deepest contact's normal until that contact is half the tolerance deep. Joint angles that
    PyBullet's soft joint limits let overshoot by up to `JOINT_OVERSHOOT` rad are clamped to the
    limits first. Returns the freed configuration and the length (m) of the total move; raises
    StartInCollisionError when more than `max_correction` m is needed.
    """
    config = np.array(config, dtype=float)
    lo, hi = world.chain.lower, world.chain.upper
    joints = config[JOINTS]
    if np.any(joints < lo - JOINT_OVERSHOOT) or np.any(joints > hi + JOINT_OVERSHOOT):
        j = int(np.argmax(np.maximum(lo - joints, joints - hi)))
        raise StartInCollisionError(
            f"start joint {j} = {joints[j]:.4g} rad is outside its limits [{lo[j]:.4g}, {hi[j]:.4g}] rad"
        )
    config[JOINTS] = np.clip(joints, lo, hi)
    origin = config[POSITION].copy()
    config, contacts = push_out(world, config, max_correction)
    shift = float(np.linalg.norm(config[POSITION] - origin))
    if contacts or shift > max_correction:
        unmoved = config.copy()
        unmoved[POSITION] = origin
        deepest = max(world.penetrations(unmoved), key=lambda c: c.depth, default=None)
        depth, name = (deepest.depth, deepest.obstacle) if deepest else (0.0, "?")
        raise StartInCollisionError(
            f"start configuration penetrates obstacle '{name}' by {depth:.4g} m; freeing it needs more "
            f"than max_start_correction = {max_correction:g} m (more than a resting contact explains)"
        )
    return config, shift


def push_out(world: World, config: np.ndarray, max_move: float) -> tuple[np.ndarray, list[Contact]]:
    """Translate a configuration's base out of the obstacles: while some contact is deeper than
    the collision tolerance, push along the deepest contact's normal until it is half the
    tolerance deep, moving at most about `max_move` m in all. Returns the moved configuration and
    the contacts still deeper than the tolerance (empty: freed)."""
    config = np.array(config, dtype=float)
    origin = config[POSITION].copy()
    target = 0.5 * world.tolerance
    contacts = world.penetrations(config)
    for _ in range(200):
        if not contacts or np.linalg.norm(config[POSITION] - origin) > max_move:
            break
        deepest = max(contacts, key=lambda c: c.depth)
        config[POSITION] += deepest.normal * (deepest.depth - target)
        contacts = world.penetrations(config)
    return config, contacts
