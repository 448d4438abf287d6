"""Built-in procedural assets: name → function(**params) → URDF text."""

from __future__ import annotations

import inspect
from collections.abc import Callable

from .shapes import (
    bowl,
    box,
    capsule,
    chain,
    cup,
    fish,
    gripper,
    hook,
    peg_hook,
    plate,
    ring,
    sphere,
    starfish,
)

ASSETS: dict[str, Callable[..., str]] = {
    "ring": ring,
    "hook": hook,
    "peg_hook": peg_hook,
    "sphere": sphere,
    "capsule": capsule,
    "box": box,
    "cup": cup,
    "plate": plate,
    "chain": chain,
    "fish": fish,
    "bowl": bowl,
    "starfish": starfish,
    "gripper": gripper,
}


def check_params(name: str, params: dict[str, object]) -> None:
    """Raise ValueError naming any parameter the asset does not take."""
    accepted = inspect.signature(ASSETS[name]).parameters
    for key in params:
        if key not in accepted:
            raise ValueError(f"unknown parameter '{key}' for asset '{name}' (takes: {', '.join(accepted)})")


def asset_urdf(name: str, params: dict[str, float]) -> str:
    """The URDF text of built-in asset `name` with `params` (SI units)."""
    check_params(name, params)
    return ASSETS[name](**params)
