"""Recorded poses in: a trajectory from another simulator, a motion-capture system or a robot.

`replay_poses(scene, poses)` turns a table of poses into the same run directory `simulate`
writes (frames.parquet with energies, scene.yaml), so `analyze`, `report` and `verify` work
unchanged. The table is CSV or Parquet with frames.parquet's column names:

- `x, y, z` (m) and `qx, qy, qz, qw` (unit quaternion) of the object's base, required;
- `joint_0 … joint_{n-1}` (rad), required for an object with n revolute joints;
- `obstacle_K_x … obstacle_K_qw` and `obstacle_K_joint_*` for obstacles that move (all of them or
  none: absent, every obstacle stays where the scene config puts it);
- `time` (s) and `frame` (distinct whole numbers ≥ 0: one pose per frame), optional (default: no
  times, frames 0, 1, …).

A band's table (`scene.is_band`) holds its control points `x_0, y_0, z_0 … x_{N-1}, y_{N-1},
z_{N-1}` (m) instead of the base pose and joints (required, all N of them), with the same optional
columns; an inextensible band's frame with a segment longer than ℓ₀ is refused, and a band has no
link frame (`origin="com"` only).

Other columns (energies, a recorder's timestamps) are ignored. Which point the poses mean:
`origin="com"` (default, as in frames.parquet: the base link's centre-of-mass frame) or
`origin="link"` (the URDF base link frame — what ROS tf, MuJoCo bodies or PyBullet's
`loadURDF` give); link-frame poses are moved to the centre-of-mass frame with the URDF's
base `<inertial><origin>`: r_com = r + R(q) p_inertial, q_com = q ⊗ q_inertial (obstacles
likewise). Every frame must be within `analyze.max_start_correction` of free (resting contact is
pushed out at analysis, as for simulated frames); the first that is not is an error naming it.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import numpy as np
import pandas as pd

from ..errors import ConfigError, SoftfixError
from ..physics.band_motion import free_band
from ..physics.band_world import BandWorld
from ..physics.configuration import POSITION, QUATERNION, compose_poses
from ..physics.start import resolve_start
from ..physics.world import World
from ..runs.rundir import RUNS_ROOT, RunDir, write_frames
from ..scene.frames import (
    BASE_COLUMNS,
    ENERGY_COLUMNS,
    QUATERNION_SLACK,
    band_columns,
    check_frame_numbers,
    frames_table,
    joint_columns,
    unit_quaternions,
)
from ..scene.specs import Scene
from ..version import __version__

log = logging.getLogger("softfix")

ORIGINS = ("com", "link")


def read_poses(path: str | Path) -> pd.DataFrame:
    """A poses table from a CSV or Parquet file; ConfigError naming the file otherwise."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: poses file not found")
    try:
        if path.suffix.lower() in (".parquet", ".pq"):
            return pd.read_parquet(path)
        if path.suffix.lower() in (".csv", ".txt"):
            return pd.read_csv(path, skipinitialspace=True)
    except Exception as exc:  # pandas/pyarrow raise many types for malformed files
        raise ConfigError(f"{path}: cannot read the poses table ({type(exc).__name__}: {exc})") from None
    raise ConfigError(f"{path}: expected a .csv or .parquet table of poses")


class _Poses:
    """Typed access to the columns of a poses table, with errors naming file, column and row."""

    def __init__(self, table: pd.DataFrame, source: str) -> None:
        if table.empty:
            raise ConfigError(f"{source}: the poses table has no rows")
        self.table, self.source = table, source

    def values(self, columns: list[str]) -> np.ndarray:
        missing = [c for c in columns if c not in self.table.columns]
        if missing:
            raise ConfigError(f"{self.source}: missing column(s) {', '.join(missing)}")
        try:
            values = self.table[columns].to_numpy(dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"{self.source}: columns {', '.join(columns)} must hold numbers") from None
        bad = np.argwhere(~np.isfinite(values))
        if len(bad):
            row, col = bad[0]
            raise ConfigError(f"{self.source}: row {row + 1}, column {columns[col]}: not a finite number")
        return values

    def pose(self, prefix: str) -> np.ndarray:
        """Base poses (N, 7) of columns `{prefix}x` … `{prefix}qw`, quaternions normalised (a norm
        off 1 by more than `frames.QUATERNION_SLACK` is an error naming the row)."""
        columns = [prefix + c for c in BASE_COLUMNS]
        values = self.values(columns)
        values[:, QUATERNION], bad = unit_quaternions(values[:, QUATERNION])
        if bad is not None:
            norm = float(np.linalg.norm(values[bad, QUATERNION]))
            raise ConfigError(
                f"{self.source}: row {bad + 1}: {', '.join(columns[3:])} is not a unit quaternion "
                f"(norm {norm:.4g}; off 1 by at most {QUATERNION_SLACK:g} is normalised)"
            )
        return values

    def joints(self, prefix: str, count: int, what: str) -> np.ndarray:
        """Joint angles (N, count) from `{prefix}joint_0 …`; an error if the table has more."""
        extra = [c for c in self.table.columns if c.startswith(f"{prefix}joint_")
                 and c not in {prefix + j for j in joint_columns(count)}]  # fmt: skip
        if extra:
            raise ConfigError(f"{self.source}: column {extra[0]}: {what} has {count} joints")
        return self.values([prefix + c for c in joint_columns(count)]).reshape(len(self.table), count)

    def optional(self, column: str) -> np.ndarray | None:
        return self.values([column])[:, 0] if column in self.table.columns else None


def replay_poses(
    scene: Scene, poses: str | Path, out: str | Path | None = None, origin: str = "com"
) -> RunDir:
    """Write a run directory (default runs/<scene name>) whose frames are the poses of a table."""
    if origin not in ORIGINS:
        raise SoftfixError(f"--origin {origin}: choose from {', '.join(ORIGINS)}")
    table = read_poses(poses)
    source = str(poses)
    run = RunDir(Path(out) if out is not None else RUNS_ROOT / scene.name)
    if scene.is_band and origin != "com":
        raise SoftfixError(f"--origin {origin}: a band's poses are its control points (x_0, y_0, z_0, …), "
                           "which have no link frame: leave --origin out")  # fmt: skip
    world: World | BandWorld
    if scene.is_band:
        world = BandWorld(scene, tolerance=scene.analyze.collision_tolerance)
    else:
        world = World(scene, tolerance=scene.analyze.collision_tolerance)
    scene = scene.with_tolerance(world.tolerance)
    try:
        if isinstance(world, BandWorld):
            frames = _band_frames(world, _Poses(table, source), scene.analyze.max_start_correction)
        else:
            frames = _frames(world, _Poses(table, source), origin, scene.analyze.max_start_correction)
        sources = world.source_digests()
    finally:
        world.close()
    ignored = sorted(set(table.columns) - set(frames.columns) - set(ENERGY_COLUMNS))
    if ignored:
        log.info("%s: ignored column(s) %s", source, ", ".join(map(str, ignored)))
    meta = {
        "softfix_version": __version__,
        "replayed_from": str(Path(poses).resolve()),
        "pose_origin": origin,
    }
    write_frames(run, frames, scene, meta, sources)
    return run


def _frames(world: World, poses: _Poses, origin: str, max_correction: float) -> pd.DataFrame:
    """The frames table of a poses table, each frame checked to be free up to resting contact."""
    n = len(poses.table)
    base = poses.pose("")
    configs = np.concatenate([base, poses.joints("", world.chain.dof_count, "the object")], axis=1)
    if origin == "link":
        configs[:, POSITION], configs[:, QUATERNION] = compose_poses(
            configs[:, POSITION], configs[:, QUATERNION], *world.base_inertial_offset(world.body)
        )
    per_frame = _obstacle_frames(world, poses, origin)
    numbers = _frame_numbers(poses)
    for r in range(n):
        if per_frame[r]:
            world.set_obstacles(per_frame[r])
        try:
            resolve_start(world, configs[r], max_correction)
        except SoftfixError as exc:
            raise type(exc)(f"{poses.source}: frame {numbers[r]} (row {r + 1}): {exc}") from None
    times = poses.optional("time")
    times = np.full(n, np.nan) if times is None else times
    return frames_table(times, configs, world.energy.parts(configs), per_frame or None, numbers=numbers)


def _obstacle_frames(world: World | BandWorld, poses: _Poses, origin: str) -> list[list[np.ndarray]]:
    """Per row, every obstacle's configuration: the table's `obstacle_K_*` columns (link-frame
    poses moved to the centre-of-mass frame with `origin="link"`), or where the scene puts them."""
    n = len(poses.table)
    moving = any(str(c).startswith("obstacle_") for c in poses.table.columns)
    obstacles = []
    for k, body in enumerate(world.obstacles):
        if moving:
            count = len(world.obstacle_joints[k])
            pose = poses.pose(f"obstacle_{k}_")
            if origin == "link" and isinstance(world, World):
                pose[:, POSITION], pose[:, QUATERNION] = compose_poses(
                    pose[:, POSITION], pose[:, QUATERNION], *world.base_inertial_offset(body)
                )
            values = np.concatenate([pose, poses.joints(f"obstacle_{k}_", count, f"obstacle {k}")], axis=1)
        else:
            values = np.repeat(world.obstacle_configurations()[k][None], n, axis=0)
        obstacles.append(values)
    return [[o[r] for o in obstacles] for r in range(n)]


def _frame_numbers(poses: _Poses) -> np.ndarray:
    """The table's frame numbers (its `frame` column, checked), or 0, 1, … without one."""
    given = poses.table["frame"] if "frame" in poses.table.columns else None
    return (
        np.arange(len(poses.table))
        if given is None
        else check_frame_numbers(given, poses.source, ConfigError)
    )


def _band_frames(world: BandWorld, poses: _Poses, max_correction: float) -> pd.DataFrame:
    """The frames table of a band's poses table (`x_0, y_0, z_0, …` per control point, m), each
    frame checked to be a state of the band (an inextensible one's segments within ℓ₀) and free
    up to resting contact (`band_motion.free_band`)."""
    n, count = len(poses.table), world.model.point_count
    extra = [
        c for c in poses.table.columns if re.fullmatch(r"[xyz]_\d+", str(c)) and int(str(c)[2:]) >= count
    ]
    if extra:
        raise ConfigError(f"{poses.source}: column {extra[0]}: the band has {count} control points "
                          f"(x_0 … z_{count - 1})")  # fmt: skip
    configs = poses.values(band_columns(count))
    per_frame = _obstacle_frames(world, poses, "com")
    numbers = _frame_numbers(poses)
    for r in range(n):
        if per_frame[r]:
            world.set_obstacles(per_frame[r])
        try:
            free_band(world.model, world, configs[r], max_correction)
        except SoftfixError as exc:
            raise type(exc)(f"{poses.source}: frame {numbers[r]} (row {r + 1}): {exc}") from None
    times = poses.optional("time")
    times = np.full(n, np.nan) if times is None else times
    parts = world.model.parts(configs)
    return frames_table(times, configs, parts, per_frame or None, numbers=numbers, band=True)
