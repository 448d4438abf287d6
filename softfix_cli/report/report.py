"""The report stage: figures and an HTML summary of one run directory.

`write_report(run)` reads `frames.parquet`, `escape.parquet` and `convergence.parquet` and writes
into `run.report`:

- `energy_curves.png`: potential energy per frame (total, gravitational, elastic) and the escape
  energy per planner as mean ± std over runs (cf. Fig. 1 of the Soft Fixtures paper),
- `convergence.png`: the best escape-energy upper bound over time of every run for one frame
  (cf. Fig. 2 right),
- `index.html`: both figures and a summary table, one row per frame × planner.

Units are SI throughout (J, s, m) except the start shift, shown in mm. Standard deviations are
population standard deviations (ddof = 0) over the runs that found an escape path.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, SupportsInt, cast

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402 (the backend must be chosen first)
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from ..errors import RunDirError  # noqa: E402
from ..files import atomic_write_bytes  # noqa: E402
from ..perturb.crosscheck import escape_rates  # noqa: E402
from ..perturb.perturb import read_perturb  # noqa: E402
from ..physics.world import process_world  # noqa: E402
from ..planning.escape import STD_DDOF, escape_stats  # noqa: E402
from ..planning.planners import PLANNERS, REGISTRY  # noqa: E402
from ..runs.rundir import RunDir, read_frames, read_table  # noqa: E402
from ..runs.tasks import AnalyzeSettings  # noqa: E402
from ..stages.analyze import check_stored_results  # noqa: E402
from ..version import __version__  # noqa: E402
from .render import png_bytes  # noqa: E402

ENERGY_PNG = "energy_curves.png"
CONVERGENCE_PNG = "convergence.png"
INDEX_HTML = "index.html"
PERTURB_PNG = "perturbation.png"

DPI = 120
FIGSIZE = (9.0, 4.5)
NO_ESCAPE = "no escape found"
NO_ESCAPE_LEGEND = "no escape found within budget"

ENERGY_LINES = (
    ("energy_total", "total potential energy", "tab:green"),
    ("energy_gravitational", "gravitational potential energy", "tab:purple"),
    ("energy_elastic", "elastic potential energy", "tab:blue"),
)
PLANNER_COLOURS = {name: info.colour for name, info in REGISTRY.items()}
_SPARE_COLOURS = ("tab:brown", "tab:pink", "tab:olive", "tab:cyan", "tab:gray")

FRAMES_COLUMNS = ["frame", "energy_total", "energy_gravitational", "energy_elastic"]
ESCAPE_COLUMNS = [
    "frame", "planner", "run", "start_energy", "escape_energy",
    "time_to_first_solution", "time_used", "start_shift",
]  # fmt: skip
CONVERGENCE_COLUMNS = ["frame", "planner", "run", "time", "escape_energy"]


# ----------------------------------------------------------------------------- helpers


def _require(df: pd.DataFrame, columns: list[str], path: Path) -> None:
    """Raise RunDirError when `df` (read from `path`) lacks any of `columns`."""
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise RunDirError(f"{path}: table lacks columns {missing}")


def planner_order(planners: Any) -> list[str]:
    """Planner names in a stable order: the known planners first, then the rest sorted."""
    names = {str(p) for p in planners}
    return [p for p in PLANNERS if p in names] + sorted(names - set(PLANNERS))


def planner_colour(planner: str, order: list[str]) -> str:
    """The plot colour of a planner (from the registry; unknown ones from a spare list)."""
    if planner in PLANNER_COLOURS:
        return PLANNER_COLOURS[planner]
    others = [p for p in order if p not in PLANNER_COLOURS]
    return _SPARE_COLOURS[others.index(planner) % len(_SPARE_COLOURS)] if planner in others else "black"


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


def _save(fig: Figure, path: Path) -> None:
    """Save a figure as PNG (atomically, at DPI) and close it."""
    try:
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        atomic_write_bytes(path, buf.getvalue())
    finally:
        plt.close(fig)


def _interp(x: Any, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of (xp, fp) at x, extrapolated linearly beyond the ends."""
    x = np.asarray(x, dtype=float)
    y = np.interp(x, xp, fp)
    lo_slope = (fp[1] - fp[0]) / (xp[1] - xp[0])
    hi_slope = (fp[-1] - fp[-2]) / (xp[-1] - xp[-2])
    y = np.where(x < xp[0], fp[0] + (x - xp[0]) * lo_slope, y)
    extrapolated: np.ndarray = np.where(x > xp[-1], fp[-1] + (x - xp[-1]) * hi_slope, y)
    return extrapolated


def _time_axis(ax: Axes, frames: pd.DataFrame) -> None:
    """A secondary top x axis in s, if the frames table has strictly increasing `time` (s)."""
    if "time" not in frames.columns or len(frames) < 2:
        return
    ordered = frames.sort_values("frame")
    f = ordered["frame"].to_numpy(dtype=float)
    t = ordered["time"].to_numpy(dtype=float)
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0) and np.all(np.diff(f) > 0)):
        return
    top = ax.secondary_xaxis("top", functions=(lambda x: _interp(x, f, t), lambda s: _interp(s, t, f)))
    top.set_xlabel("time [s]")


# ----------------------------------------------------------------------------- figures


def plot_energy_curves(frames: pd.DataFrame, escape: pd.DataFrame, path: Path, title: str = "") -> None:
    """Energy per frame: potential energies (J) and escape energy mean ± std (J) per planner.

    The escape energy is the energy rise above the start energy a path needs; it shares the J
    axis with the potential energies. Frames where every run of a planner is +inf (no escape
    path within the budget) get a "^" marker at the top of the plot area.
    """
    fig, ax = plt.subplots(figsize=FIGSIZE, layout="constrained")
    ordered = frames.sort_values("frame")
    x = ordered["frame"].to_numpy(dtype=float)
    for column, label, colour in ENERGY_LINES:
        ax.plot(x, ordered[column].to_numpy(dtype=float), color=colour, lw=1.6, label=label)

    stats = escape_stats(escape)
    order = planner_order(stats["planner"])
    none_found: list[tuple[str, np.ndarray]] = []
    for planner in order:
        s = stats[stats["planner"] == planner].sort_values("frame")
        colour = planner_colour(planner, order)
        # Reindex on all frames so frames without finite values break the line (NaN), never bridge it.
        s = s.set_index("frame").reindex(sorted(set(x.astype(int)) | set(s["frame"])))
        fx = s.index.to_numpy(dtype=float)
        mean = s["escape_energy_mean"].to_numpy(dtype=float)
        std = s["escape_energy_std"].to_numpy(dtype=float)
        label = f"escape energy, {planner} (mean ± std)"
        ax.plot(fx, mean, color=colour, lw=1.6, marker="o", ms=3, label=label)
        ax.fill_between(fx, mean - std, mean + std, color=colour, alpha=0.2, lw=0)
        all_inf = s[(s["runs"] > 0) & (s["runs_found"] == 0)].index.to_numpy(dtype=float)
        if len(all_inf):
            none_found.append((planner, all_inf))

    ax.set_xlabel("frame")
    ax.set_ylabel("energy [J]")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, steps=[1, 2, 5, 10]))
    if len(x):
        pad = 0.5 if len(x) < 10 else 0.0
        ax.set_xlim(x.min() - pad, x.max() + pad)
    if none_found:
        # Headroom so the markers (axes coordinates) do not sit on the curves.
        lo, hi = ax.get_ylim()
        ax.set_ylim(lo, hi + 0.15 * (hi - lo))
        for i, (planner, fx) in enumerate(none_found):
            ax.plot(
                fx,
                np.full(len(fx), 0.96 - 0.05 * i),
                transform=ax.get_xaxis_transform(),
                ls="none",
                marker="^",
                ms=8,
                color=planner_colour(planner, order),
                markeredgecolor="black",
                markeredgewidth=0.6,
                clip_on=False,
                label=f"{NO_ESCAPE_LEGEND} ({planner})",
            )
    ax.grid(True, alpha=0.3)
    _time_axis(ax, frames)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="small", frameon=False)
    if title:
        ax.set_title(title)
    _save(fig, path)


def plot_convergence(
    conv: pd.DataFrame, escape: pd.DataFrame, frame: int, path: Path, title: str = ""
) -> None:
    """Best escape-energy upper bound (J) so far vs. time (s) of every run for one frame.

    One thin step curve per run (extended to the run's `time_used`, s), a colour per planner and
    a dashed line per planner at the mean terminal bound over its runs that found a path.
    """
    fig, ax = plt.subplots(figsize=FIGSIZE, layout="constrained")
    rows = conv[(conv["frame"] == frame) & np.isfinite(conv["escape_energy"].astype(float))]
    at_frame = escape[escape["frame"] == frame]
    used = {
        (str(r.planner), int(r.run)): float(r.time_used)
        # (rows typed Any: their fields are the table's columns, which pandas-stubs cannot know)
        for r in cast("Iterable[Any]", at_frame[["planner", "run", "time_used"]].itertuples(index=False))
    }
    if rows.empty:
        ax.text(
            0.5, 0.5, f"no escape path found for frame {frame}", transform=ax.transAxes,
            ha="center", va="center", fontsize="large", color="0.3",
        )  # fmt: skip
        limits = [t for t in used.values() if math.isfinite(t) and t > 0]
        ax.set_xlim(0, max(limits) if limits else 1.0)
    else:
        order = planner_order(set(rows["planner"]) | set(at_frame["planner"]))
        t_max = 0.0
        for planner in order:
            colour = planner_colour(planner, order)
            mine = rows[rows["planner"] == planner]
            runs_total = int((at_frame["planner"] == planner).sum()) or mine["run"].nunique()
            runs_found = mine["run"].nunique()
            terminal = []
            for k, (run, trace) in enumerate(mine.groupby("run", sort=True)):
                trace = trace.sort_values("time")
                t = trace["time"].to_numpy(dtype=float)
                e = np.minimum.accumulate(trace["escape_energy"].to_numpy(dtype=float))
                end = used.get((planner, int(cast(SupportsInt, run))), math.nan)
                if math.isfinite(end) and end > t[-1]:
                    t, e = np.append(t, end), np.append(e, e[-1])
                t_max = max(t_max, float(t[-1]))
                terminal.append(e[-1])
                label = f"{planner}: {runs_found}/{runs_total} runs found a path" if k == 0 else None
                ax.plot(t, e, drawstyle="steps-post", color=colour, lw=0.9, alpha=0.75, label=label)
            if terminal:
                mean = float(np.mean(terminal))
                label = f"{planner}: mean final bound {mean:.4g} J"
                ax.axhline(mean, color=colour, ls="--", lw=1.3, label=label)
        ax.set_xlim(0, t_max if t_max > 0 else 1.0)
        ax.legend(loc="upper right", fontsize="small")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("escape energy upper bound [J]")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or f"convergence, frame {frame}")
    _save(fig, path)


# ----------------------------------------------------------------------------- summary and HTML


def wilson(escapes: np.ndarray, trials: np.ndarray, z: float = 1.96) -> tuple[np.ndarray, np.ndarray]:
    """The Wilson score interval (95 %) of an escape probability: lower and upper ends."""
    n = np.maximum(trials, 1)
    p = escapes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def plot_escape_probability(trials: pd.DataFrame, check: pd.DataFrame, path: Path, title: str = "") -> None:
    """Escape probability (with 95 % Wilson intervals) against the kick's kinetic energy: in J
    (left, each frame's escape-energy bound marked by a dashed line) and relative to that bound
    (right, the bound at 1); a violation of the cross-check is marked with a red cross."""
    rates = escape_rates(trials)
    bounds = dict(zip(check["frame"], check["bound"])) if len(check) else {}
    fig, (left, right) = plt.subplots(1, 2, figsize=(FIGSIZE[0] * 1.25, FIGSIZE[1]), layout="constrained")
    colours = plt.get_cmap("viridis")
    frames = sorted(rates["frame"].unique())
    for i, frame in enumerate(frames):
        r = rates[rates["frame"] == frame].sort_values("energy")
        colour = colours(i / max(len(frames) - 1, 1))
        lo, hi = wilson(r["escapes"].to_numpy(dtype=float), r["trials"].to_numpy(dtype=float))
        prob = r["probability"].to_numpy(dtype=float)
        for ax, column in ((left, "energy"), (right, "relative")):
            ax.errorbar(r[column].to_numpy(dtype=float), prob, yerr=[prob - lo, hi - prob], color=colour,
                        marker="o", ms=4, lw=1.4, capsize=2, label=f"frame {frame}")  # fmt: skip
        bound = bounds.get(frame, math.nan)
        if math.isfinite(bound):
            left.axvline(bound, color=colour, ls="--", lw=1)
    right.axvline(1.0, color="black", ls="--", lw=1, label="escape energy (bound)")
    if len(check):
        for row in check[check["verdict"] == "violation"].itertuples():
            left.plot([row.smallest_escape], [0.02], marker="x", color="red", ms=10, mew=2, clip_on=False)
    left.set_xlabel("kinetic energy of the kick [J]")
    right.set_xlabel("kick energy / escape energy")
    for ax in (left, right):
        ax.set_ylabel("escape probability")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(True, alpha=0.3)
    right.legend(loc="upper left", fontsize="small", frameon=False)
    if title:
        fig.suptitle(title)
    _save(fig, path)


def cross_check_html(check: pd.DataFrame) -> str:
    """The cross-check table as HTML: one row per frame, violations and suspects marked."""
    e = html.escape
    head = ["frame", "escape energy bound [J]", "kicks", "escapes", "unphysical",
            "smallest escaping kick [J]", "verdict", "detail (trial, seed)"]  # fmt: skip
    rows = []
    r: Any
    for r in check.itertuples(index=False):
        mark = {"violation": ' class="bad"', "suspect": ' class="warn"'}.get(r.verdict, "")
        named = f" (trial {r.trial}, level {r.level}, seed {r.seed})" if r.trial >= 0 else ""
        rows.append(
            f"<tr{mark}><td>{r.frame}</td><td>{_num(r.bound)}</td><td>{r.trials}</td><td>{r.escapes}</td>"
            f"<td>{r.unphysical}</td>"
            f"<td>{_num(r.smallest_escape)}</td><td>{e(r.verdict)}</td><td>{e(r.detail + named)}</td></tr>"
        )
    return (
        "<h2>Perturbation cross-check</h2>\n<p>A kick of kinetic energy k that escapes proves the escape "
        "energy is at most k (energy is conserved or dissipated); a kick that does not escape "
        "proves nothing. A violation: a kick below the bound by more than m g × tolerance escaped along a "
        "path that certifies (collision-free within the tolerance). Unphysical: trials whose energy rose "
        "above what the kick gave (left out).</p>\n<table>\n<thead><tr>"
        + "".join(f"<th>{e(h)}</th>" for h in head)
        + "</tr></thead>\n<tbody>\n"
        + "\n".join(rows)
        + "\n</tbody>\n</table>"
    )


def summary_table(frames: pd.DataFrame, escape: pd.DataFrame) -> pd.DataFrame:
    """One row per frame × planner in the escape table.

    Columns: `frame`, `planner`, `time` (s, NaN if the frames table has none), `time_limit` (the
    runs' budget, s), `budget_states` (their work budget, states; 0: none), `start_energy` (J),
    `escape_energy_mean`, `escape_energy_std` (J, finite runs only; NaN when no run found a path),
    `runs_found`, `runs`, `time_to_first_solution` (s, mean over runs that found one),
    `time_used` (s, mean), `start_shift_mm` (mm, mean).
    """
    stats = escape_stats(escape)
    means = (
        escape.groupby(["frame", "planner"], sort=True)[
            ["start_energy", "time_to_first_solution", "time_used", "start_shift"]
        ]
        .mean()
        .reset_index()
    )
    means["frame"] = means["frame"].astype(int)
    means["planner"] = means["planner"].astype(str)
    out = stats.merge(means, on=["frame", "planner"], how="left")
    times = frames[["frame", "time"]] if "time" in frames.columns else frames[["frame"]]
    times = times.assign(frame=times["frame"].astype(int))
    out = out.merge(times, on="frame", how="left")
    if "time" not in out.columns:
        out["time"] = math.nan
    out["start_shift_mm"] = out["start_shift"] * 1e3
    rank = {p: i for i, p in enumerate(planner_order(out["planner"]))}
    out = out.sort_values(["frame", "planner"], key=lambda c: c.map(rank) if c.name == "planner" else c)
    columns = [
        "frame", "planner", "time", "time_limit", "budget_states", "start_energy", "escape_energy_mean",
        "escape_energy_std", "runs_found", "runs", "time_to_first_solution", "time_used", "start_shift_mm",
    ]  # fmt: skip
    return out[columns].reset_index(drop=True)


def _num(value: Any, fmt: str = ".4g") -> str:
    """A number for the HTML table ('–' for NaN/None)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return format(float(value), fmt)


def _work(value: Any) -> str:
    """A work budget for the HTML table: states, 'none' for 0, '–' for mixed (NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{float(value):.0f}" if value else "none"


def _setting(value: Any) -> str:
    """A metadata setting value as text."""
    if isinstance(value, str):
        return value
    try:
        return json.dumps(value)
    except (TypeError, ValueError):
        return str(value)


def data_uri(data: bytes) -> str:
    """Image bytes (PNG or GIF) as a data: URI, so the page needs no other file."""
    kind = "gif" if data[:3] == b"GIF" else "png"
    return f"data:image/{kind};base64,{base64.b64encode(data).decode()}"


def render_html(
    scene_name: str,
    summary: pd.DataFrame,
    settings: Mapping[str, Any],
    images: list[tuple[str, str]],
    version: str = __version__,
    extra: str = "",
) -> str:
    """A self-contained HTML page: title, images (src — a data: URI or a file name — and caption),
    summary, `extra` HTML (the perturbation cross-check), settings.

    `summary` is a `summary_table` frame (J, s; start shift in mm).
    """
    e = html.escape
    head = [
        "frame", "planner", "time [s]", "time limit [s]", "work budget [states]", "start energy [J]",
        "escape energy mean [J]", "escape energy std [J]", "runs found / runs",
        "mean time to first solution [s]", "mean time used [s]", "mean start shift [mm]",
    ]  # fmt: skip
    body_rows = []
    r: Any  # (a row's fields are the summary's columns, which pandas-stubs cannot know)
    for r in summary.itertuples(index=False):
        if r.runs_found == 0:
            mean_cell = f'<td class="none" colspan="2">{e(NO_ESCAPE)}</td>'
        else:
            mean_cell = f"<td>{_num(r.escape_energy_mean)}</td><td>{_num(r.escape_energy_std)}</td>"
        cells = (
            f"<td>{int(r.frame)}</td><td>{e(str(r.planner))}</td><td>{_num(r.time)}</td><td>{_num(r.time_limit)}</td>"
            f"<td>{_work(r.budget_states)}</td><td>{_num(r.start_energy)}</td>{mean_cell}"
            f"<td>{int(r.runs_found)} / {int(r.runs)}</td>"
            f"<td>{_num(r.time_to_first_solution)}</td><td>{_num(r.time_used)}</td>"
            f"<td>{_num(r.start_shift_mm, '.3g')}</td>"
        )
        body_rows.append(f"<tr>{cells}</tr>")
    figures = "\n".join(
        f'<figure><img src="{e(src, quote=True)}" alt="{e(caption, quote=True)}">'
        f"<figcaption>{e(caption)}</figcaption></figure>"
        for src, caption in images
    )
    items = "\n".join(f"<li><b>{e(str(k))}</b>: {e(_setting(v))}</li>" for k, v in settings.items())
    name = e(scene_name)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>softfix report: {name}</title>
<style>
body {{ font-family: sans-serif; margin: 2em auto; max-width: 1150px; color: #222; }}
img {{ max-width: 100%; }}
figure {{ margin: 1em 0; }}
figcaption {{ color: #555; font-size: 0.9em; }}
table {{ border-collapse: collapse; font-size: 0.9em; }}
th, td {{ border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }}
th {{ background: #f0f0f0; }}
td.none {{ text-align: center; color: #a00; font-style: italic; }}
tr.bad td {{ background: #fdd; color: #a00; font-weight: bold; }}
tr.warn td {{ background: #ffe9c4; }}
tbody tr:nth-child(even) {{ background: #fafafa; }}
footer {{ margin-top: 2em; color: #777; font-size: 0.85em; }}
</style>
</head>
<body>
<h1>Escape energies: {name}</h1>
{figures}
<h2>Summary</h2>
<p>Escape energy statistics are over the runs that found an escape path (std with ddof = {STD_DDOF});
time to first solution is averaged over those runs as well.</p>
<table>
<thead><tr>{"".join(f"<th>{e(h)}</th>" for h in head)}</tr></thead>
<tbody>
{chr(10).join(body_rows)}
</tbody>
</table>
{extra}
<h2>Settings</h2>
<ul>
{items or "<li>(none recorded)</li>"}
</ul>
<footer>softfix {e(version)}</footer>
</body>
</html>
"""


# ----------------------------------------------------------------------------- entry point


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
    check_stored_results(run, escape, process_world(scene, tolerance).energy)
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
         "Potential energies and escape energy (mean ± std over runs) per frame."),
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
    extra = ""
    perturbed = read_perturb(run)
    if perturbed is not None and len(perturbed[0]):
        trials, check = perturbed
        plot_escape_probability(trials, check, out / PERTURB_PNG, title=f"{scene.name}: perturbation trials")
        images.append((data_uri((out / PERTURB_PNG).read_bytes()),
                       "Escape probability of random kicks against their kinetic energy (95 % intervals); "
                       "dashed: the frame's escape-energy bound."))  # fmt: skip
        extra = cross_check_html(check)
    page = render_html(scene.name, summary_table(frames, escape), settings, images, extra=extra)
    index = out / INDEX_HTML
    atomic_write_bytes(index, page.encode())
    return index
