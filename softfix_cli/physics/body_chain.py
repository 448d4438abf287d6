"""A loaded PyBullet body read into a `kinematics.Chain`: masses, joint tree, frames and limits.

`kinematics` computes with the chain and imports no PyBullet; this is where the chain is read
from PyBullet (`chain_from_body`, used by `loading` for the object). Lengths in m, angles in rad,
masses in kg.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from .bullet import pb
from .kinematics import Chain

REVOLUTE, PRISMATIC, FIXED = pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC, pb.JOINT_FIXED


def chain_from_body(body: int, client: int, joint_limit: float | None = None) -> Chain:
    """Read masses, joint tree and frames of a loaded PyBullet body into a `Chain`.

    Revolute joints become degrees of freedom (in joint order), fixed joints rigid links;
    any other joint type is a ConfigError (the URDF check names it first). `joint_limit` (rad)
    overrides the URDF limits; a joint without limits (a URDF `continuous` joint, which PyBullet
    reads as revolute with lower > upper) turns within [−π, π] — every angle it can take, as an
    interval: an escape that must wind past ±π is not searched for, so the bound stays an upper
    bound.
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
            why = "softfix's objects have revolute, continuous and fixed joints"
            raise ConfigError(f"object: joint '{info[1].decode()}' is not revolute or fixed ({why})")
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
            if lo > hi:
                lo, hi = -math.pi, math.pi
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                why = (
                    f"its limits [{lo:g}, {hi:g}] rad leave no range; set object.joint_limit or make it fixed"
                )
                raise ConfigError(f"object: joint '{info[1].decode()}': {why}")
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
