"""The report stage: figures and an HTML summary of one run directory.

`write_report(run)` reads `frames.parquet`, `escape.parquet` and `convergence.parquet` and writes
into `run.report`:

- `energy_curves.png`: potential energy per frame (total, gravitational, elastic), the escape
  energy per planner as mean ± std over runs (cf. Fig. 1 of the Soft Fixtures paper) and each
  frame's proven interval: a band from the certified lower bound L to the best upper bound U, a
  cross-hatched column over a frame proven caged (`figures.interval_band`),
- `convergence.png`: the best escape-energy upper bound over time of every run for one frame
  (cf. Fig. 2 right),
- `index.html`: the figures, a summary table (one row per frame × planner) and the proven bounds
  per frame (L, U, the gap (U − L)/U and the state: `page.intervals_html`).

The figures are drawn by `figures`, the page laid out by `page`.

Units are SI throughout (J, s, m) except the start shift, shown in mm. Standard deviations are
population standard deviations (ddof = 0) over the runs that found an escape path.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import SupportsInt, cast

import numpy as np
import pandas as pd

from ..errors import RunDirError
from ..files import atomic_write_bytes
from ..perturb.perturb import read_perturb
from ..runs.rundir import RunDir, read_frames, read_table
from ..runs.tasks import AnalyzeSettings, scene_world
from ..stages.analyze import check_stored_results
from .figures import plot_convergence, plot_energy_curves, plot_escape_probability
from .page import cross_check_html, data_uri, intervals_html, render_html, summary_table
from .render import png_bytes

ENERGY_PNG = "energy_curves.png"
CONVERGENCE_PNG = "convergence.png"
INDEX_HTML = "index.html"
PERTURB_PNG = "perturbation.png"

FRAMES_COLUMNS = ["frame", "energy_total", "energy_gravitational", "energy_elastic"]
ESCAPE_COLUMNS = [
    "frame", "planner", "run", "start_energy", "escape_energy",
    "time_to_first_solution", "time_used", "start_shift",
]  # fmt: skip
CONVERGENCE_COLUMNS = ["frame", "planner", "run", "time", "escape_energy"]


def _require(df: pd.DataFrame, columns: list[str], path: Path) -> None:
    """Raise RunDirError when `df` (read from `path`) lacks any of `columns`."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise RunDirError(f"{path}: table lacks columns {missing}")


def default_frame(frames: pd.DataFrame, escape: pd.DataFrame) -> int:
    """The frame with the highest mean finite escape energy (J) pooled over all planners.

    Falls back to frame 0 (or the first recorded frame if there is no frame 0) when no escape
    energy is finite.
    """
    energies = escape["escape_energy"].astype(float)
    finite = escape[np.isfinite(energies)]
    if len(finite):
        means = finite.groupby("frame")["escape_energy"].mean()
        return int(cast(SupportsInt, means.idxmax()))  # (a frame number; the stubs say Hashable)
    available = [int(f) for f in frames["frame"]]
    return 0 if 0 in available or not available else min(available)


def check_frame(frames: pd.DataFrame, frame: int) -> int:
    """`frame` itself if the frames table holds it, else RunDirError naming the available range."""
    available = sorted(int(f) for f in frames["frame"])
    if not available:
        raise RunDirError(f"frame {frame} does not exist (the frames table is empty)")
    if int(frame) not in available:
        raise RunDirError(f"frame {frame} does not exist (frames are {available[0]}-{available[-1]})")
    return int(frame)


def write_report(
    run: RunDir, frame: int | None = None, animate: int | None = None, pictures: bool = True
) -> Path:
    """Write the figures and index.html of a run into `run.report`; returns the index.html path.

    `frame` selects the convergence plot's frame (default: the highest mean finite escape
    energy). With `pictures`, renders start-beside-critical pictures of a few informative frames
    (`critical_<frame>.png`); `animate` also writes `escape_<frame>.gif`, the best escape path of
    that frame. index.html embeds every image, so it is one self-contained file. Raises
    RunDirError for a missing table or column, a frame not in the frames table, or a result that
    does not stand on its task file (foreign, edited or damaged: `analyze.check_stored_results`).
    """
    frames, scene, _ = read_frames(run)
    escape, meta = read_table(run.escape, "run `softfix analyze` first")
    conv, _ = read_table(run.convergence, "run `softfix analyze` first")
    _require(frames, FRAMES_COLUMNS, run.frames)
    _require(escape, ESCAPE_COLUMNS, run.escape)
    _require(conv, CONVERGENCE_COLUMNS, run.convergence)
    tolerance = AnalyzeSettings.from_scene(scene).tolerance
    check_stored_results(run, escape, scene_world(scene, tolerance).energy)
    chosen = default_frame(frames, escape) if frame is None else check_frame(frames, frame)

    out = run.report
    out.mkdir(parents=True, exist_ok=True)
    plot_energy_curves(frames, escape, out / ENERGY_PNG, title=scene.name)
    conv_title = f"{scene.name}: convergence, frame {chosen}"
    plot_convergence(conv, escape, chosen, out / CONVERGENCE_PNG, title=conv_title)
    if animate is not None:
        check_frame(frames, animate)
    settings = meta.get("settings", {})
    settings = dict(settings) if isinstance(settings, Mapping) else {"settings": settings}
    for key in ("softfix_version", "versions"):
        if key in meta:
            settings[key] = meta[key]
    images = [
        (data_uri((out / ENERGY_PNG).read_bytes()),
         "Potential energies and escape energy (mean ± std over runs) per frame; grey: the proven "
         "interval from the lower bound L to the best upper bound U; cross-hatched: proven caged."),
        (data_uri((out / CONVERGENCE_PNG).read_bytes()),
         f"Best escape-energy upper bound over time, frame {chosen}."),
    ]  # fmt: skip
    for stale in [*out.glob("critical_*.png"), *out.glob("escape_*.gif")]:
        stale.unlink()  # pictures of an earlier report whose frames may no longer be chosen
    if (pictures or animate is not None) and run.paths.is_file():
        from .pictures import EscapePictures

        t0 = time.perf_counter()
        escapes = EscapePictures.of(run)
        for number, image, caption in escapes.critical(escapes.informative_frames()) if pictures else []:
            data = png_bytes(image)
            atomic_write_bytes(out / f"critical_{number}.png", data)
            images.append((data_uri(data), caption))
        if animate is not None:
            gif = escapes.animation(animate)
            if gif is None:
                raise RunDirError(f"--animate {animate}: no escape path was found for frame {animate}")
            atomic_write_bytes(out / f"escape_{animate}.gif", gif)
            images.append((data_uri(gif), f"The best escape path of frame {animate}."))
        settings["rendering_time_s"] = round(time.perf_counter() - t0, 2)
    extra = intervals_html(escape)
    perturbed = read_perturb(run)
    if perturbed is not None and len(perturbed[0]):
        trials, check = perturbed
        plot_escape_probability(trials, check, out / PERTURB_PNG, title=f"{scene.name}: perturbation trials")
        images.append((data_uri((out / PERTURB_PNG).read_bytes()),
                       "Escape probability of random kicks against their kinetic energy (95 % intervals); "
                       "dashed: the frame's escape-energy bound."))  # fmt: skip
        extra += "\n" + cross_check_html(check)
    page = render_html(scene.name, summary_table(frames, escape), settings, images, extra=extra)
    index = out / INDEX_HTML
    atomic_write_bytes(index, page.encode())
    return index
