"""The report's HTML page: one self-contained index.html (images as data: URIs).

`render_html` lays out the title, the images, the summary table (`summary_table`: one row per
frame × planner, J and s, the start shift in mm), each frame's proven interval (`intervals_html`:
L, U in J, the gap, the state), the perturbation cross-check (`cross_check_html`) and the
settings. Standard deviations are population standard deviations
(ddof = 0) over the runs that found an escape path.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping
from typing import Any

import pandas as pd

from ..planning.escape import CAGED, STD_DDOF, escape_stats, frame_intervals
from ..version import __version__
from .figures import planner_order

NO_ESCAPE = "no escape found"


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


def interval_table(escape: pd.DataFrame) -> pd.DataFrame:
    """One row per frame: `frame_intervals` (L, U in J, gap, caged, trivial, state, note) with the
    bound's `bound_seconds` (s) and `bound_cells` (NaN for a table without bounds)."""
    out = frame_intervals(escape)
    for column in ("bound_seconds", "bound_cells"):
        if column in escape.columns:
            firsts = escape.groupby("frame", sort=True)[column].first()
            out[column] = out["frame"].map(firsts.astype(float)).to_numpy(dtype=float)
        else:
            out[column] = math.nan
    return out


def _energy(value: float) -> str:
    """An energy bound (J) for the HTML table: '+∞' for +inf, '–' for NaN."""
    return "+∞" if value == math.inf else _num(value)


def intervals_html(escape: pd.DataFrame) -> str:
    """Each frame's interval L ≤ escape energy ≤ U as an HTML table (`interval_table`), with what
    each state means; for a table without bounds (`--no-bound`, or written before them) a line
    saying so."""
    e = html.escape
    title = "<h2>Proven bounds per frame</h2>\n"
    if "lower_bound" not in escape.columns:
        return title + (
            "<p>This run has no lower bounds: it was analysed with <code>--no-bound</code> or by a "
            "softfix before them. Every escape energy above is an upper bound.</p>"
        )
    head = ["frame", "lower bound L [J]", "best upper bound U [J]", "gap (U − L) / U", "state",
            "bound time [s]", "cells", "note"]  # fmt: skip
    rows = []
    r: Any
    for r in interval_table(escape).itertuples(index=False):
        kind = "caged" if r.state == CAGED else "none" if r.upper_bound == math.inf else "bounded"
        gap = "–" if math.isnan(r.gap) else f"{100 * r.gap:.3g} %"
        cells = "–" if math.isnan(r.bound_cells) else f"{r.bound_cells:.0f}"
        rows.append(
            f'<tr class="interval {kind}"><td>{int(r.frame)}</td>'
            f"<td>{_energy(r.lower_bound)}</td><td>{_energy(r.upper_bound)}</td>"
            f"<td>{gap}</td><td>{e(str(r.state))}</td><td>{_num(r.bound_seconds, '.3g')}</td><td>{cells}</td>"
            f"<td>{e(str(r.note))}</td></tr>"
        )
    return (
        title + "<p>L is a certified lower bound on the frame's escape energy, U the lowest escape energy "
        "any run found (an upper bound): L ≤ escape energy ≤ U. <i>caged (proven)</i>: no escape path "
        "exists in the model at any energy (L = +∞). <i>no escape found</i>: no run found a path within "
        "its budget — the planners' failure, not a cage (L may still be finite). <i>trivial</i>: an "
        "articulated object's base-only bound, which could only be 0 J. <i>not bounded</i>: no bound "
        "was made (the note says why).</p>\n<table>\n<thead><tr>"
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
tr.interval.caged td {{ background: #fde8e8; font-weight: bold; }}
tr.interval.none td {{ color: #a00; font-style: italic; }}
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
