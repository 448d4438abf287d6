"""The pictures of a run: the drop preview, start beside critical configuration, escape animations.

- `write_preview(run)` (by `softfix simulate`): `preview/frames.png`, a contact sheet of six
  recorded frames, and `preview/drop.gif`, every recorded frame (at most `MAX_GIF_FRAMES`).
- `EscapePictures.of(run).critical(frames)` (by `softfix report`): per frame, the start
  configuration beside the critical configuration — the maximum-energy state of the frame's best
  escape path — labelled with its energy rise.
- `EscapePictures.of(run).animation(frame)` (`softfix report --animate FRAME`): a GIF of the best
  escape path.

A band is drawn as a tube (`BandWorld.show_tube`), its path's states taken along straight edges in
R³ᴺ as its planners take them (`band_space.straight`); the camera sees all its points.

Each frame is drawn with the obstacles where they were in that frame. Rendering: `render`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..files import atomic_write_bytes
from ..physics.band_world import BandWorld
from ..physics.configuration import interpolate, interpolate_path
from ..physics.world import World
from ..planning.band_space import straight
from ..runs.rundir import RunDir, read_frames, read_table
from ..runs.tasks import scene_world, state_names
from ..scene.frames import frame_configurations, frame_obstacles
from .render import (
    Camera,
    auto_camera,
    contact_sheet,
    evenly,
    gif_bytes,
    labelled,
    png_bytes,
    render,
    side_by_side,
)  # fmt: skip

PREVIEW_FRAMES = 6
MAX_GIF_FRAMES = 80
ANIMATION_FRAMES = 60


@dataclass
class Scenery:
    """A run's world and camera, able to show any recorded frame."""

    world: World | BandWorld
    camera: Camera
    frames: pd.DataFrame
    obstacles: list[list[np.ndarray]] | None

    @staticmethod
    def of(run: RunDir) -> Scenery:
        frames, scene, _ = read_frames(run)
        world = scene_world(scene, scene.analyze.collision_tolerance)
        return Scenery(
            world, auto_camera(world, scene.camera), frames, frame_obstacles(frames, len(scene.obstacles))
        )

    def row(self, frame: int) -> int:
        return int(np.flatnonzero(self.frames["frame"].to_numpy() == frame)[0])

    def show(self, frame: int, config: np.ndarray) -> np.ndarray:
        """The object at `config` among the obstacles as they were in `frame`."""
        if self.obstacles is not None:
            self.world.set_obstacles(self.obstacles[self.row(frame)])
        return render(self.world, config, self.camera)


def write_preview(run: RunDir) -> float:
    """Write the drop's contact sheet and GIF into `run/preview/`; returns the seconds it took."""
    t0 = time.perf_counter()
    scenery = Scenery.of(run)
    configs = frame_configurations(scenery.frames)
    numbers = scenery.frames["frame"].to_numpy()
    times = scenery.frames["time"].to_numpy()

    def picture(k: int) -> np.ndarray:
        when = f", t = {times[k]:.3f} s" if np.isfinite(times[k]) else ""
        return labelled(scenery.show(int(numbers[k]), configs[k]), f"frame {numbers[k]}{when}")

    out = run.path / "preview"
    atomic_write_bytes(
        out / "frames.png",
        png_bytes(contact_sheet([picture(k) for k in evenly(len(configs), PREVIEW_FRAMES)])),
    )
    picks = evenly(len(configs), MAX_GIF_FRAMES)
    spacing = float(np.median(np.diff(times[picks]))) if len(picks) > 1 else 0.1
    spacing = spacing if np.isfinite(spacing) and spacing > 0 else 0.1  # replayed poses may have no times
    atomic_write_bytes(out / "drop.gif", gif_bytes([picture(k) for k in picks], spacing))
    return time.perf_counter() - t0


def best_paths(run: RunDir) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The escape rows of each frame's lowest finite bound, and the paths table."""
    escape, _ = read_table(run.escape, "run `softfix analyze` first")
    paths, _ = read_table(run.paths, "run `softfix analyze` first")
    found = escape[np.isfinite(escape["escape_energy"].to_numpy(dtype=float))]
    best = found.sort_values(["frame", "escape_energy", "planner", "run"]).groupby("frame").head(1)
    return best.reset_index(drop=True), paths


@dataclass
class EscapePictures:
    """Pictures of a run's best escape paths: its scenery, each frame's best escape row and the
    paths table, read once."""

    scenery: Scenery
    best: pd.DataFrame
    paths: pd.DataFrame

    @staticmethod
    def of(run: RunDir) -> EscapePictures:
        """The run's pictures, their camera seeing the start and every frame's critical
        configuration too (a band's every control point; a scene's `camera:` overrides)."""
        pictures = EscapePictures(Scenery.of(run), *best_paths(run))
        world = pictures.scenery.world
        critical = [pictures._path(int(f), "critical")[1] for f in pictures.best["frame"]]
        shown = [c for c in critical if len(c)]
        if shown:
            pictures.scenery.camera = auto_camera(world, world.scene.camera, np.concatenate(shown))
        return pictures

    def informative_frames(self, count: int = 4) -> list[int]:
        """The frame of highest escape energy and evenly spaced others (first and last
        included), among the frames with a positive escape energy when there are any."""
        if self.best.empty:
            return []
        positive = self.best[self.best["escape_energy"] > 0]
        pool = positive if len(positive) else self.best
        numbers = pool["frame"].tolist()
        top = int(pool["frame"].at[pool["escape_energy"].idxmax()])
        spread = [numbers[k] for k in evenly(len(numbers), count - 1)]
        return sorted({top, *spread})

    def _path(self, frame: int, kind: str) -> tuple[pd.Series | None, np.ndarray]:
        """The frame's best escape row and the states of kind 'waypoint' or 'critical' of its path."""
        rows = self.best[self.best["frame"] == frame]
        if rows.empty:
            return None, np.empty((0, 0))
        row = rows.iloc[0]
        p = self.paths
        mine = p[(p["frame"] == row.frame) & (p["planner"] == row.planner) & (p["run"] == row.run)]
        mine = mine[mine["kind"] == kind].sort_values("index")
        return row, mine[state_names(self.scenery.world)].to_numpy(dtype=float)

    def critical(self, frames: list[int]) -> list[tuple[int, np.ndarray, str]]:
        """(frame, picture, caption) for each frame: start beside the critical configuration."""
        out = []
        for frame in frames:
            row, waypoints = self._path(frame, "waypoint")
            _, critical = self._path(frame, "critical")
            if row is None or len(waypoints) == 0 or len(critical) == 0:
                continue
            rise = float(row.escape_energy)
            start = labelled(
                self.scenery.show(frame, waypoints[0]), f"frame {frame}: start\nE = {row.start_energy:.4f} J"
            )
            peak = labelled(
                self.scenery.show(frame, critical[0]),
                f"critical configuration ({row.planner}, run {row.run})\nE - E(start) = {rise:.4f} J",
            )
            caption = (
                f"Frame {frame}: the start configuration and the maximum-energy state of the best "
                f"escape path found ({row.planner}, run {row.run}); escape energy {rise:.4f} J."
            )
            out.append((frame, side_by_side([start, peak]), caption))
        return out

    def animation(self, frame: int) -> bytes | None:
        """A GIF of the frame's best escape path (None if no path was found for it)."""
        row, waypoints = self._path(frame, "waypoint")
        if row is None or len(waypoints) == 0:
            return None
        # Spread the pictures along the path by length (m + rad; a band's: m in R³ᴺ), not by waypoint.
        lengths = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
        counts = np.maximum(1, np.ceil(ANIMATION_FRAMES * 4 * lengths / max(lengths.sum(), 1e-12)))
        along = straight if isinstance(self.scenery.world, BandWorld) else interpolate  # (a band's edges)
        dense = interpolate_path(waypoints, counts.astype(int), along)
        energy = self.scenery.world.energy.total(dense) - row.start_energy
        pictures = [
            labelled(self.scenery.show(frame, dense[k]), f"frame {frame}, {row.planner} run {row.run}: "
                     f"E - E(start) = {energy[k]:+.4f} J (peak {row.escape_energy:.4f} J)")
            for k in evenly(len(dense), ANIMATION_FRAMES)
        ]  # fmt: skip
        return gif_bytes(pictures, 0.08)
