"""Built-in procedural assets: name → function(**params) → URDF text."""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping

from .shapes import (
    bowl,
    box,
    capped_post,
    capsule,
    chain,
    clip,
    cup,
    ear,
    fish,
    gripper,
    hand,
    hook,
    peg_hook,
    plate,
    rail,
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
    "capped_post": capped_post,
    "ear": ear,
    "clip": clip,
    "rail": rail,
    "hand": hand,
}


#: The largest count (links, segments, rings) an asset may be built with.
MAX_COUNT = 256


#: Parameters whose default is > 0 but whose 0 the asset documents as meaning "none" (may be 0).
MAY_BE_ZERO: dict[str, frozenset[str]] = {"hook": frozenset({"barb_length"})}


def check_params(name: str, params: Mapping[str, object]) -> None:
    """Raise ValueError naming a parameter the asset does not take, or a value it cannot be built
    with: every parameter is a finite number, ≥ 0 — > 0 where its default is (sizes, masses,
    counts), except those of `MAY_BE_ZERO` — and an integer from 1 to `MAX_COUNT` where the asset
    counts something."""
    accepted = inspect.signature(ASSETS[name]).parameters
    for key, value in params.items():
        if key not in accepted:
            raise ValueError(f"unknown parameter '{key}' for asset '{name}' (takes: {', '.join(accepted)})")
        param = accepted[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ValueError(f"{key} = {value!r}: expected a finite number")
        if param.annotation in ("int", int):
            if value != int(value) or not 1 <= value <= MAX_COUNT:
                raise ValueError(f"{key} = {value!r}: expected a whole number from 1 to {MAX_COUNT}")
        positive = isinstance(param.default, (int, float)) and param.default > 0
        positive = positive and key not in MAY_BE_ZERO.get(name, frozenset())
        if value < 0 or (positive and value <= 0):
            need = "> 0" if positive else ">= 0"
            raise ValueError(f"{key} = {value!r}: must be {need} (SI units)")
        if param.default is None and value <= 0:
            raise ValueError(f"{key} = {value!r}: must be > 0 (SI units)")


def asset_urdf(name: str, params: dict[str, float]) -> str:
    """The URDF text of built-in asset `name` with `params` (SI units)."""
    check_params(name, params)
    return ASSETS[name](**params)
