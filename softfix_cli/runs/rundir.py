"""The run directory: the files one scene's stages write and read, written atomically.

```
runs/<scene name>/
  scene.yaml            the scene config as simulated (a readable copy)
  frames.parquet        simulate → one row per frame; the scene travels in its metadata
  preview/              simulate → frames.png (contact sheet) and drop.gif
  tasks/                analyze  → one file per finished task (see `taskstore`)
  escape.parquet        analyze  → one row per (frame, planner, run), rebuilt from tasks/
  convergence.parquet   analyze  → best upper bound over time per run
  paths.parquet         analyze  → the waypoints of every escape path found
  perturb_tasks/        perturb  → one file per finished perturbation trial
  perturb.parquet       perturb  → one row per trial (kick energy, escaped, …), rebuilt from them
  report/               report   → figures, critical-configuration renders, index.html
```
Every table carries JSON metadata under the key `softfix` (scene, settings, versions).
frames.parquet's also records the SHA-256 of every user file (URDF, mesh) the bodies were made
from (`sources`); every stage that reads the frames refuses them once one of those files has
changed: the frames were simulated with the old geometry.
"""

from __future__ import annotations

import json
import logging
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from ..errors import ConfigError, RunDirError
from ..files import atomic_write_bytes, file_digest
from ..scene.config import scene_from_dict
from ..scene.frames import check_frames
from ..scene.specs import Scene

RUNS_ROOT = Path("runs")
log = logging.getLogger("softfix")
META_KEY = b"softfix"


@dataclass(frozen=True)
class RunDir:
    """Paths inside one run directory."""

    path: Path

    @property
    def scene_yaml(self) -> Path:
        return self.path / "scene.yaml"

    @property
    def frames(self) -> Path:
        return self.path / "frames.parquet"

    @property
    def escape(self) -> Path:
        return self.path / "escape.parquet"

    @property
    def convergence(self) -> Path:
        return self.path / "convergence.parquet"

    @property
    def paths(self) -> Path:
        return self.path / "paths.parquet"

    @property
    def perturb(self) -> Path:
        return self.path / "perturb.parquet"

    @property
    def report(self) -> Path:
        return self.path / "report"


def write_table(df: pd.DataFrame, path: Path, meta: dict[str, Any]) -> None:
    """Write a DataFrame as Parquet with JSON metadata, atomically."""
    table = pa.Table.from_pandas(df, preserve_index=False)
    schema_meta = dict(table.schema.metadata or {})
    schema_meta[META_KEY] = json.dumps(meta).encode()
    table = table.replace_schema_metadata(schema_meta)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


def read_table(path: Path, what: str) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a Parquet table and its softfix metadata; RunDirError if it is missing or unreadable."""
    if not path.is_file():
        raise RunDirError(f"{path.parent}: no {path.name} ({what})")
    try:
        table = pq.read_table(path)
    except (pa.ArrowInvalid, OSError) as exc:
        raise RunDirError(f"{path}: not a readable Parquet file ({exc})") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    try:
        meta = json.loads(raw) if raw else {}
    except ValueError as exc:  # (JSONDecodeError and UnicodeDecodeError both are)
        raise RunDirError(f"{path}: its softfix metadata is not JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise RunDirError(f"{path}: its softfix metadata is not a JSON object (a {type(meta).__name__})")
    return table.to_pandas(), meta


def earlier_rows(
    path: Path, columns: list[str], redone: set[tuple[Any, ...]], source: str
) -> tuple[pd.DataFrame, pd.DataFrame] | None:
    """The rows of the table at `path` that a stage rewriting the keys `redone` (values of
    `columns`) keeps, and those it replaces; None when there is no such table (an unreadable one
    is said: it is written again from `source`)."""
    if not path.is_file():
        return None
    try:
        old, _ = read_table(path, "")
    except RunDirError as exc:
        log.warning("%s; writing it again from %s", exc, source)
        return None
    if old.empty or not set(columns) <= set(old.columns):
        return None
    keys = zip(*(old[c] for c in columns))
    replaced = pd.Series([key in redone for key in keys], index=old.index, dtype=bool)
    return old[~replaced], old[replaced]


def write_frames(
    run: RunDir, frames: pd.DataFrame, scene: Scene, extra: dict[str, Any], sources: dict[str, str]
) -> None:
    """Store the frames table with the scene inside it and `sources`, the digests of the user
    files the bodies were made from (`World.source_digests`), plus a readable scene.yaml.

    New frames make the run's tables and report of earlier frames stale: they are removed (the
    per-task results in tasks/ stay: they are keyed by their inputs, so frames recorded again
    unchanged find theirs on the next analysis)."""
    stale = [p for p in (run.escape, run.convergence, run.paths, run.perturb) if p.is_file()]
    for path in stale:
        path.unlink()
    if run.report.is_dir():
        shutil.rmtree(run.report)
        stale.append(run.report)
    if stale:
        log.info("new frames in %s: removed the analysis of the earlier ones (%s)", run.path,
                 ", ".join(p.name for p in stale))  # fmt: skip
    meta = {"scene": scene.to_dict(), **extra, "sources": sources}
    atomic_write_bytes(run.scene_yaml, yaml.safe_dump(scene.to_dict(), sort_keys=False).encode())
    write_table(frames, run.frames, meta)


def read_frames(run: RunDir) -> tuple[pd.DataFrame, Scene, dict[str, Any]]:
    """The frames table (checked: `frames.check_frames`), the scene it was simulated from, and
    the table's metadata."""
    frames, meta = read_table(run.frames, "run `softfix simulate SCENE.yaml` first")
    if "scene" not in meta:
        raise RunDirError(f"{run.frames}: no scene in its metadata (not written by softfix simulate?)")
    try:
        scene = scene_from_dict(meta["scene"], run.path, source=str(run.frames))
    except ConfigError as exc:
        raise RunDirError(str(exc)) from None
    check_sources(run, meta.get("sources"))
    return check_frames(frames, str(run.frames)), scene, meta


def check_sources(run: RunDir, sources: Any) -> None:
    """RunDirError naming the first user file of the bodies that is gone or no longer has the
    SHA-256 recorded in frames.parquet (`sources`: path → hex digest; None for a run directory
    written before softfix recorded them: nothing to check)."""
    if sources is None:
        return
    if not isinstance(sources, dict):
        raise RunDirError(f"{run.frames}: its metadata's sources is not a mapping of file digests")
    again = "run `softfix simulate` (or `softfix replay`) again to record frames of the geometry as it is now"
    for name, digest in sources.items():
        path = Path(name)
        try:
            now = file_digest(path)
        except OSError as exc:
            raise RunDirError(f"{path}: {exc.strerror or exc}: the frames in {run.frames} were made from "
                              f"it; restore it, or {again}") from None  # fmt: skip
        if now != digest:
            raise RunDirError(f"{path} has changed since the frames in {run.frames} were recorded from it "
                              f"(its SHA-256 is not the one recorded); {again}")  # fmt: skip


def resolve_run(run: str | Path | None, root: Path = RUNS_ROOT) -> RunDir:
    """The run directory given, or the most recently written one under `root`."""
    if run is not None:
        path = Path(run)
        if not path.is_dir():
            raise RunDirError(f"{path}: run directory not found")
        return RunDir(path)
    candidates = [p.parent for p in root.glob("*/frames.parquet")] if root.is_dir() else []
    if not candidates:
        raise RunDirError(
            f"no run directory under {root}/ (run `softfix simulate SCENE.yaml` first, or pass --run)"
        )
    return RunDir(max(candidates, key=lambda p: (p / "frames.parquet").stat().st_mtime))
