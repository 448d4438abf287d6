"""The frames table: one row per recorded configuration ξᵢ of a simulated manipulation.

Columns: `frame`, `time` (s), `x`, `y`, `z` (m, base centre of mass), `qx`, `qy`, `qz`, `qw`
(base orientation), `joint_0` … `joint_{n-1}` (rad) and `energy_gravitational`,
`energy_elastic`, `energy_total` (J). A band's frames hold its free control points instead of
the base and joints: `x_0`, `y_0`, `z_0` … `x_{N-1}`, `y_{N-1}`, `z_{N-1}` (m).

A table read back (`check_frames`) must have at least one row, a `frame` column of distinct
whole numbers ≥ 0 (one pose per frame), and unit quaternions: a quaternion whose norm is within
`QUATERNION_SLACK` of 1 is normalised, any other (zero, non-finite, a hand-edited 2) is refused
naming its frame and columns — it is no orientation, and an analysis of it means nothing.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
import pandas as pd

from ..errors import RunDirError, SoftfixError

BASE_COLUMNS = ["x", "y", "z", "qx", "qy", "qz", "qw"]
QUATERNION_COLUMNS = BASE_COLUMNS[3:]
ENERGY_COLUMNS = ["energy_gravitational", "energy_elastic", "energy_total"]
#: How far (relative) a stored or recorded quaternion's norm may be off 1 and still be taken as an
#: orientation (float32 recorders, a table rounded to a few digits); such a one is normalised.
QUATERNION_SLACK = 1e-2


def joint_columns(n: int) -> list[str]:
    """Names of the joint-angle columns for n joints."""
    return [f"joint_{i}" for i in range(n)]


def band_columns(n: int) -> list[str]:
    """Names of the coordinate columns of a band's n control points: x_0, y_0, z_0, x_1, …"""
    return [f"{axis}_{i}" for i in range(n) for axis in "xyz"]


def is_band_table(frames: pd.DataFrame) -> bool:
    """True when a frames table holds a band's control points (`band_columns`)."""
    return "x_0" in frames.columns


def obstacle_columns(index: int, n_joints: int) -> list[str]:
    """Columns of obstacle `index`'s base pose and joint angles: obstacle_0_x … obstacle_0_joint_2."""
    return [f"obstacle_{index}_{c}" for c in BASE_COLUMNS + joint_columns(n_joints)]


def frames_table(
    times: np.ndarray,
    configs: np.ndarray,
    energies: Mapping[str, np.ndarray],
    obstacles: list[list[np.ndarray]] | None = None,
    numbers: np.ndarray | None = None,
    band: bool = False,
) -> pd.DataFrame:
    """Build the frames table from frame times (s), object configurations (N, 7 + nj; a band's
    (N, 3 n) with `band`), their energies (`ENERGY_COLUMNS` → (N,) J, as `EnergyModel.parts`
    gives them) and, per frame, every obstacle's configuration (base pose and joint angles);
    frames are numbered 0, 1, … unless `numbers` are given."""
    if band:
        columns = band_columns(configs.shape[1] // 3)
    else:
        columns = BASE_COLUMNS + joint_columns(configs.shape[1] - len(BASE_COLUMNS))
    frame = np.arange(len(times), dtype=np.int64) if numbers is None else np.asarray(numbers, dtype=np.int64)
    data = {"frame": frame, "time": np.asarray(times, dtype=float)}
    for i, name in enumerate(columns):
        data[name] = configs[:, i]
    data.update({name: energies[name] for name in ENERGY_COLUMNS})
    obstacle_frames = obstacles or []
    for k in range(len(obstacle_frames[0]) if obstacle_frames else 0):
        values = np.array([frame[k] for frame in obstacle_frames])
        for i, name in enumerate(obstacle_columns(k, values.shape[1] - len(BASE_COLUMNS))):
            data[name] = values[:, i]
    return pd.DataFrame(data)


def unit_quaternions(values: np.ndarray) -> tuple[np.ndarray, int | None]:
    """The (N, 4) quaternions `values` scaled to unit length, and the first row that is no
    orientation (None: every one is): its norm is off 1 by more than `QUATERNION_SLACK` (a zero
    quaternion included) or not finite."""
    norms = np.linalg.norm(values, axis=1)
    bad = np.flatnonzero(~(np.abs(norms - 1.0) <= QUATERNION_SLACK))  # (NaN norms are bad too)
    if len(bad):
        return values, int(bad[0])
    return values / norms[:, None], None


def check_frame_numbers(values: pd.Series, source: str, error: type[SoftfixError]) -> np.ndarray:
    """The frame numbers of a table's `frame` column as int64; `error` naming `source` and the
    first offending row (1-based) for a number that is not a whole number ≥ 0, and the frame for
    one that appears twice (two poses under one frame number)."""
    try:
        numbers = values.to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise error(f"{source}: column frame must hold whole numbers >= 0") from None
    bad = np.flatnonzero(~(np.isfinite(numbers) & (numbers >= 0) & (numbers == np.round(numbers))))
    if len(bad):
        row = int(bad[0])
        value = values.iloc[row]
        shown = value.item() if isinstance(value, np.generic) else value
        raise error(f"{source}: row {row + 1}: frame = {shown!r}: frame numbers must be whole numbers >= 0")
    frames = numbers.astype(np.int64)
    unique, counts = np.unique(frames, return_counts=True)
    if np.any(counts > 1):
        twice = int(np.argmax(counts > 1))
        rows = np.flatnonzero(frames == unique[twice])
        raise error(f"{source}: frame {unique[twice]} appears in {counts[twice]} rows (rows "
                    f"{', '.join(str(r + 1) for r in rows[:5])}): one pose per frame number")  # fmt: skip
    return frames


def check_frames(frames: pd.DataFrame, source: str) -> pd.DataFrame:
    """A frames table read back from `source`, checked (see the module docstring): RunDirError
    naming the file and what is wrong; the table returned has its quaternions normalised and its
    `frame` column as int64."""
    if "frame" not in frames.columns:
        raise RunDirError(f"{source}: no column 'frame' (the frame numbers): not a frames table")
    if frames.empty:
        raise RunDirError(f"{source}: the frames table has no rows")
    checked = frames.copy()
    checked["frame"] = check_frame_numbers(frames["frame"], source, RunDirError)
    points = band_columns(sum(1 for c in frames.columns if str(c).startswith("x_")))
    poses = [c for c in frames.columns if c in BASE_COLUMNS or c in points
             or str(c).startswith(("joint_", "obstacle_"))]  # fmt: skip
    _finite(checked, poses, source)
    prefixes = [""] + sorted({c[: -len("qw")] for c in frames.columns if c.startswith("obstacle_")
                              and c.endswith("_qw")})  # fmt: skip
    for prefix in prefixes:
        cols = [prefix + c for c in QUATERNION_COLUMNS]
        if not set(cols) <= set(frames.columns):
            continue  # (said by frame_configurations / frame_obstacles, which need them)
        values, bad = unit_quaternions(checked[cols].to_numpy(dtype=float))
        if bad is not None:
            norm = float(np.linalg.norm(values[bad]))
            raise RunDirError(
                f"{source}: frame {checked['frame'].iloc[bad]}: {', '.join(cols)} = "
                f"{', '.join(f'{v:g}' for v in values[bad])} is not a unit quaternion (norm {norm:.4g}; "
                f"off 1 by at most {QUATERNION_SLACK:g} is normalised)"
            )
        checked[cols] = values
    return checked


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


def state_columns(columns: Iterable[object]) -> list[str]:
    """The configuration columns of a table (frames, paths) or row whose columns are `columns`: a
    band's `band_columns` (as many points as there are x_ columns) when x_0 is among them, else
    the base pose and the object's joints (`BASE_COLUMNS` + `joint_columns`)."""
    names = [str(c) for c in columns]
    if "x_0" in names:
        return band_columns(sum(1 for c in names if c.startswith("x_")))
    return BASE_COLUMNS + joint_columns(sum(1 for c in names if c.startswith("joint_")))


def frame_configurations(frames: pd.DataFrame) -> np.ndarray:
    """The configurations (N, 7 + nj) stored in a frames table (a band's: (N, 3 n), its control
    points), in row order; RunDirError for a missing column or a number that is not finite
    (naming the frame)."""
    cols = state_columns(frames.columns)  # (the object's own joints: obstacles' are obstacle_k_joint_)
    missing = [c for c in cols if c not in frames.columns]
    if missing:
        raise RunDirError(f"frames table lacks columns {missing}")
    return _finite(frames, cols)


def _finite(frames: pd.DataFrame, cols: list[str], source: str = "frames table") -> np.ndarray:
    """The columns as floats (N, len(cols)); RunDirError naming the first frame and column with a
    number that is not finite (a damaged or hand-edited table)."""
    try:
        values = frames[cols].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise RunDirError(f"{source}: columns {cols} must hold numbers") from None
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        row, col = bad[0]
        frame = frames["frame"].iloc[row] if "frame" in frames.columns else row
        raise RunDirError(f"{source}: frame {frame}, column {cols[col]} = {values[row, col]}: not finite")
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
