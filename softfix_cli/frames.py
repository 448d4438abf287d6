"""The frames table: one row per recorded configuration ξᵢ of a simulated manipulation.

Columns: `frame`, `time` (s), `x`, `y`, `z` (m, base centre of mass), `qx`, `qy`, `qz`, `qw`
(base orientation), `joint_0` … `joint_{n-1}` (rad) and `energy_gravitational`,
`energy_elastic`, `energy_total` (J).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .energy import EnergyModel
from .errors import RunDirError

BASE_COLUMNS = ["x", "y", "z", "qx", "qy", "qz", "qw"]
ENERGY_COLUMNS = ["energy_gravitational", "energy_elastic", "energy_total"]


def joint_columns(n: int) -> list[str]:
    """Names of the joint-angle columns for n joints."""
    return [f"joint_{i}" for i in range(n)]


def obstacle_columns(index: int, n_joints: int) -> list[str]:
    """Columns of obstacle `index`'s base pose and joint angles: obstacle_0_x … obstacle_0_joint_2."""
    return [f"obstacle_{index}_{c}" for c in BASE_COLUMNS + joint_columns(n_joints)]


def frames_table(
    times: np.ndarray,
    configs: np.ndarray,
    energy: EnergyModel,
    obstacles: list[list[np.ndarray]] | None = None,
    numbers: np.ndarray | None = None,
) -> pd.DataFrame:
    """Build the frames table from frame times (s), object configurations (N, 7 + nj) and, per
    frame, every obstacle's configuration (base pose and joint angles); frames are numbered
    0, 1, … unless `numbers` are given."""
    nj = configs.shape[1] - len(BASE_COLUMNS)
    frame = np.arange(len(times), dtype=np.int64) if numbers is None else np.asarray(numbers, dtype=np.int64)
    data = {"frame": frame, "time": np.asarray(times, dtype=float)}
    for i, name in enumerate(BASE_COLUMNS + joint_columns(nj)):
        data[name] = configs[:, i]
    data.update(energy.parts(configs))
    obstacle_frames = obstacles or []
    for k in range(len(obstacle_frames[0]) if obstacle_frames else 0):
        values = np.array([frame[k] for frame in obstacle_frames])
        for i, name in enumerate(obstacle_columns(k, values.shape[1] - len(BASE_COLUMNS))):
            data[name] = values[:, i]
    return pd.DataFrame(data)


def frame_obstacles(frames: pd.DataFrame, count: int) -> list[list[np.ndarray]] | None:
    """Per row, the recorded configuration of each of `count` obstacles (None: not recorded)."""
    if count == 0 or "obstacle_0_x" not in frames.columns:
        return None
    per_obstacle = []
    for k in range(count):
        nj = sum(1 for c in frames.columns if c.startswith(f"obstacle_{k}_joint_"))
        cols = obstacle_columns(k, nj)
        missing = [c for c in cols if c not in frames.columns]
        if missing:
            raise RunDirError(f"frames table lacks columns {missing}")
        per_obstacle.append(_finite(frames, cols))
    return [[values[r] for values in per_obstacle] for r in range(len(frames))]


def frame_configurations(frames: pd.DataFrame) -> np.ndarray:
    """The configurations (N, 7 + nj) stored in a frames table, in row order; RunDirError for a
    missing column or a number that is not finite (naming the frame)."""
    nj = sum(1 for c in frames.columns if c.startswith("joint_"))  # the object's own joints
    cols = BASE_COLUMNS + joint_columns(nj)
    missing = [c for c in cols if c not in frames.columns]
    if missing:
        raise RunDirError(f"frames table lacks columns {missing}")
    return _finite(frames, cols)


def _finite(frames: pd.DataFrame, cols: list[str]) -> np.ndarray:
    """The columns as floats (N, len(cols)); RunDirError naming the first frame and column with a
    number that is not finite (a damaged or hand-edited table)."""
    try:
        values = frames[cols].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise RunDirError(f"frames table: columns {cols} must hold numbers") from None
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        row, col = bad[0]
        frame = frames["frame"].iloc[row] if "frame" in frames.columns else row
        raise RunDirError(f"frames table: frame {frame}, column {cols[col]} = {values[row, col]}: not finite")
    return values


def select_frames(spec: str | None, available: list[int]) -> list[int]:
    """Frame numbers chosen by a spec: None/'all', '7', '0,5,9', '10-20', 'last' (or mixes).

    Raises ValueError naming the part of the spec that is malformed or out of range.
    """
    if spec is None or spec.strip() in ("", "all"):
        return list(available)
    have = set(available)
    chosen: list[int] = []
    for part in spec.split(","):
        part = part.strip()
        if part == "last":
            picks = [max(available)]
        elif "-" in part:
            lo_s, _, hi_s = part.partition("-")
            if not (lo_s.isdigit() and hi_s.isdigit()) or int(lo_s) > int(hi_s):
                raise ValueError(f"'{part}' is not a range like 10-20")
            picks = [f for f in range(int(lo_s), int(hi_s) + 1) if f in have]
            if not picks:
                raise ValueError(f"range '{part}' holds no recorded frame (frames are 0-{max(available)})")
        elif part.isdigit():
            picks = [int(part)]
            if picks[0] not in have:
                raise ValueError(f"frame {part} does not exist (frames are 0-{max(available)})")
        else:
            raise ValueError(f"'{part}' is not a frame number, a range like 10-20, or 'last'")
        chosen += [f for f in picks if f not in chosen]
    return sorted(chosen)
