"""The report's figures (matplotlib, headless): energy curves, convergence, perturbation trials.

- `plot_energy_curves`: potential energy per frame (total, gravitational, elastic), the escape
  energy per planner as mean ± std over runs (cf. Fig. 1 of the Soft Fixtures paper), and each
  frame's proven interval L ≤ escape energy ≤ U (`interval_band`);
- `plot_convergence`: the best escape-energy upper bound over time of every run for one frame
  (cf. Fig. 2 right);
- `plot_escape_probability`: the escape probability of random kicks against their kinetic energy.

Each writes one PNG. Planners keep their colours from the registry throughout. Energies in J,
times in s.
"""

from __future__ import annotations

import io
import math
from collections.abc import Iterable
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

from ..files import atomic_write_bytes  # noqa: E402
from ..perturb.crosscheck import escape_rates  # noqa: E402
from ..planning.escape import CAGED, NONE_FOUND, escape_stats, frame_intervals  # noqa: E402
from ..planning.planners import PLANNERS, REGISTRY  # noqa: E402

DPI = 120
FIGSIZE = (9.0, 4.5)
NO_ESCAPE_LEGEND = "no escape found within budget"
BAND_LEGEND = "proven interval: lower bound L to best upper bound U [J]"
CAGED_LEGEND = "caged (proven): no escape path exists"
LOWER_LEGEND = "no escape found: proven lower bound L [J]"
BAND_COLOUR, CAGED_COLOUR = "0.45", "0.3"
#: The width of a frame's band and cage column, in frames.
BAND_WIDTH = 0.9

ENERGY_LINES = (
    ("energy_total", "total potential energy", "tab:green"),
    ("energy_gravitational", "gravitational potential energy", "tab:purple"),
    ("energy_elastic", "elastic potential energy", "tab:blue"),
)
PLANNER_COLOURS = {name: info.colour for name, info in REGISTRY.items()}
#: Colours for planners the registry does not know (an old run's), none of the registry's.
_SPARE_COLOURS = tuple(c for c in ("tab:gray", "teal", "navy", "goldenrod", "magenta", "lime")
                       if c not in PLANNER_COLOURS.values())  # fmt: skip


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


def interval_band(escape: pd.DataFrame) -> pd.DataFrame:
    """What the energy-curve figure draws of each frame's interval (`frame_intervals`).

    Columns: `frame`; `band_lower`, `band_upper` (J: the shaded band from L up to the best upper
    bound U, NaN where none is drawn: no L, a trivial L — an articulated object's base-only 0 J,
    which says nothing about the frame — or no finite U); `mark`: `caged` (a shaded column: the
    frame is proven caged), `lower` (a marker at L, `marker_energy` J: no escape was found, L is
    finite) or empty;
    `label`, the frame's state as the figure and the page name it (`caged (proven)`, `no escape
    found, L = … J`, `bounded`, `trivial`, `not bounded`, `no escape found`).
    """
    rows = []
    r: Any  # (a row's fields are frame_intervals' columns, which pandas-stubs cannot know)
    for r in frame_intervals(escape).itertuples(index=False):
        band = r.state not in (CAGED, NONE_FOUND) and not r.trivial and math.isfinite(r.lower_bound)
        lower = r.state == NONE_FOUND and math.isfinite(r.lower_bound)
        rows.append({
            "frame": int(r.frame),
            "band_lower": float(r.lower_bound) if band else math.nan,
            "band_upper": float(r.upper_bound) if band else math.nan,
            "marker_energy": float(r.lower_bound) if lower else math.nan,
            "mark": "caged" if r.caged else "lower" if lower else "",
            "label": f"{NONE_FOUND}, L = {r.lower_bound:.4g} J" if lower else str(r.state),
        })  # fmt: skip
    return pd.DataFrame(rows, columns=["frame", "band_lower", "band_upper", "marker_energy", "mark", "label"])


def _draw_intervals(ax: Axes, escape: pd.DataFrame) -> None:
    """Each frame's interval (`interval_band`) under the curves: a grey band from L to U, a
    cross-hatched column over a proven cage, a bar marker at L where no escape was found."""
    band = interval_band(escape)
    shown = band[np.isfinite(band["band_lower"].to_numpy(dtype=float))]
    if len(shown):
        lo = shown["band_lower"].to_numpy(dtype=float)
        height = shown["band_upper"].to_numpy(dtype=float) - lo
        ax.bar(shown["frame"].to_numpy(dtype=float), height, bottom=lo, width=BAND_WIDTH, color=BAND_COLOUR,
               alpha=0.28, lw=0, zorder=0.5, label=BAND_LEGEND)  # fmt: skip
    for k, f in enumerate(band.loc[band["mark"] == "caged", "frame"]):
        ax.axvspan(f - BAND_WIDTH / 2, f + BAND_WIDTH / 2, facecolor="none", edgecolor=CAGED_COLOUR,
                   alpha=0.5, hatch="xx", lw=0, zorder=0.4, label=None if k else CAGED_LEGEND)  # fmt: skip
    found_none = band[band["mark"] == "lower"]
    if len(found_none):
        ax.plot(found_none["frame"].to_numpy(dtype=float), found_none["marker_energy"].to_numpy(dtype=float),
                ls="none", marker="_", ms=16, mew=2.5, color="black", label=LOWER_LEGEND)  # fmt: skip


def plot_energy_curves(frames: pd.DataFrame, escape: pd.DataFrame, path: Path, title: str = "") -> None:
    """Energy per frame: potential energies (J), escape energy mean ± std (J) per planner, and
    each frame's proven interval (`interval_band`: L to the best U, J).

    The escape energy is the energy rise above the start energy a path needs; it shares the J
    axis with the potential energies. Frames where every run of a planner is +inf (no escape
    path within the budget) get a "^" marker at the top of the plot area; a frame proven caged
    gets a cross-hatched column instead of a band. A table without bounds (`--no-bound`, or written
    before them) draws no band.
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
    _draw_intervals(ax, escape)  # (under the curves by its zorder, after them in the legend)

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
