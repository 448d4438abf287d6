"""The report stage on a tiny synthetic run directory (no simulation or planning involved)."""

from __future__ import annotations

import math
import re

import matplotlib.image as mpimg
import numpy as np
import pandas as pd
import pytest

from softfix_cli import __version__
from softfix_cli.errors import RunDirError
from softfix_cli.planning.escape import frame_intervals
from softfix_cli.report.figures import interval_band
from softfix_cli.report.page import summary_table
from softfix_cli.report.report import default_frame, write_report
from softfix_cli.runs.rundir import RunDir, read_frames, read_table, write_frames, write_table
from softfix_cli.scene.config import scene_from_dict

INF = math.inf

# (frame, planner, run) -> escape energy in J; frame 2 has no escape path in any run.
ESCAPE = {
    (0, "bitstar", 0): 0.10,
    (0, "bitstar", 1): 0.20,
    (0, "incremental", 0): 0.12,
    (0, "incremental", 1): INF,
    (1, "bitstar", 0): 0.30,
    (1, "bitstar", 1): 0.50,
    (1, "incremental", 0): 0.40,
    (1, "incremental", 1): 0.44,
    (2, "bitstar", 0): INF,
    (2, "bitstar", 1): INF,
    (2, "incremental", 0): INF,
    (2, "incremental", 1): INF,
}
SETTINGS = {"time_limit": 1.0, "note": "<b>&"}


def make_run(tmp_path, bounds: dict[int, dict] | None = None) -> RunDir:
    """A run directory of the frames and escape energies above; `bounds` (frame → bound columns,
    as `analyze` writes them on every row of the frame) adds the lower-bound columns."""
    run = RunDir(tmp_path / "t")
    scene = scene_from_dict({"name": "t", "object": {"asset": "sphere"}, "obstacles": [{"asset": "cup"}]})
    n = 3
    grav = np.array([0.30, 0.25, 0.22])
    elastic = np.array([0.0, 0.02, 0.05])
    frames = pd.DataFrame(
        {
            "frame": np.arange(n, dtype=np.int64),
            "time": np.linspace(0.0, 1.0, n),
            "x": np.zeros(n),
            "y": np.zeros(n),
            "z": np.linspace(0.1, 0.05, n),
            "qx": np.zeros(n),
            "qy": np.zeros(n),
            "qz": np.zeros(n),
            "qw": np.ones(n),
            "energy_gravitational": grav,
            "energy_elastic": elastic,
            "energy_total": grav + elastic,
        }
    )
    write_frames(run, frames, scene, {}, {})

    rows, conv = [], []
    for seed, ((frame, planner, r), energy) in enumerate(ESCAPE.items()):
        found = math.isfinite(energy)
        rows.append(
            {
                "frame": frame,
                "planner": planner,
                "run": r,
                "seed": seed,
                "start_energy": float(frames.energy_total[frame]),
                "escape_energy": energy,
                "found": found,
                "time_to_first_solution": 0.1 * (r + 1) if found else math.nan,
                "time_used": 1.0,
                "iterations": 100,
                "validity_checks": 1000,
                "improvements": 3 if found else 0,
                "probe_energy": INF,
                "start_shift": 0.001 * (r + 1),  # m
                "time_limit": 1.0,
                "collision_tolerance": 0.001,
            }
        )
        if bounds is not None:
            rows[-1].update(bounded(**bounds.get(frame, {})))
        if found:
            for k, t in enumerate((0.1 * (r + 1), 0.4, 0.7)):
                bound = energy * (3 - k)  # J, improving to `energy` at the last step
                conv.append({"frame": frame, "planner": planner, "run": r, "time": t, "escape_energy": bound})
    write_table(pd.DataFrame(rows), run.escape, {"settings": SETTINGS})
    write_table(pd.DataFrame(conv), run.convergence, {"settings": SETTINGS})
    return run


def bounded(lower: float = math.nan, caged: bool = False, trivial: bool = False,
            note: str = "not bounded") -> dict:  # fmt: skip
    """A frame's bound columns as `stages.bound` writes them."""
    made = not math.isnan(lower)
    return {"lower_bound": lower, "caged": caged, "bound_trivial": trivial,
            "bound_cells": 1000 if made else 0, "bound_seconds": 0.5 if made else 0.0,
            "bound_tolerance": 0.001 if made else math.nan, "bound_note": note}  # fmt: skip


def assert_real_image(path) -> None:
    assert path.is_file()
    assert path.stat().st_size > 10_000
    pixels = mpimg.imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 300 and pixels.shape[1] > 600
    assert np.ptp(pixels[..., :3]) > 0.5  # not one colour


def test_write_report_creates_files(tmp_path):
    run = make_run(tmp_path)
    index = write_report(run)
    assert index == run.report / "index.html"
    assert_real_image(run.report / "energy_curves.png")
    assert_real_image(run.report / "convergence.png")

    page = index.read_text()
    assert "<title>softfix report: t</title>" in page
    # One self-contained file: every image is embedded.
    sources = re.findall(r'<img src="([^"]*)"', page)
    assert len(sources) == 2 and all(src.startswith("data:image/png;base64,") for src in sources)
    assert "frame 1." in page  # the default convergence frame is named in the caption
    assert f"softfix {__version__}" in page
    assert "<b>time_limit</b>: 1.0" in page
    assert "&lt;b&gt;&amp;" in page and "<b>&" not in page  # settings are escaped
    rows = re.findall(r"<tr><td>(\d+)</td><td>(\w+)</td>(.*?)</tr>", page)
    assert len(rows) == 6
    for frame, planner, rest in rows:
        assert ("no escape found" in rest) == (frame == "2"), (frame, planner)
        if frame == "2":
            assert "0 / 2" in rest


def test_summary_table_statistics(tmp_path):
    run = make_run(tmp_path)
    frames, _, _ = read_frames(run)
    escape, _ = read_table(run.escape, "")
    table = summary_table(frames, escape)
    assert list(zip(table.frame, table.planner, strict=True)) == [
        (f, p) for f in range(3) for p in ("bitstar", "incremental")
    ]
    row = table.set_index(["frame", "planner"])

    b0 = row.loc[(0, "bitstar")]
    assert b0.escape_energy_mean == pytest.approx(0.15)
    assert b0.escape_energy_std == pytest.approx(0.05)  # population std of 0.10 and 0.20
    assert (b0.runs_found, b0.runs) == (2, 2)
    assert b0.time_to_first_solution == pytest.approx(0.15)
    assert b0.time_used == pytest.approx(1.0)
    assert b0.start_shift_mm == pytest.approx(1.5)
    assert b0.time == pytest.approx(0.0)
    assert b0.start_energy == pytest.approx(0.30)

    i0 = row.loc[(0, "incremental")]  # one of two runs found a path: inf stays out of mean/std
    assert i0.escape_energy_mean == pytest.approx(0.12)
    assert i0.escape_energy_std == pytest.approx(0.0)
    assert (i0.runs_found, i0.runs) == (1, 2)
    assert i0.time_to_first_solution == pytest.approx(0.1)

    assert row.loc[(1, "incremental")].escape_energy_mean == pytest.approx(0.42)
    assert row.loc[(1, "incremental")].time == pytest.approx(0.5)

    for planner in ("bitstar", "incremental"):
        r2 = row.loc[(2, planner)]
        assert r2.runs_found == 0 and r2.runs == 2
        assert math.isnan(r2.escape_energy_mean) and math.isnan(r2.escape_energy_std)
        assert math.isnan(r2.time_to_first_solution)


def test_default_frame_and_explicit_frames(tmp_path):
    run = make_run(tmp_path)
    frames, _, _ = read_frames(run)
    escape, _ = read_table(run.escape, "")
    assert default_frame(frames, escape) == 1
    assert default_frame(frames, escape.assign(escape_energy=INF)) == 0

    write_report(run, frame=2)  # no convergence rows for frame 2: an empty, labelled plot
    assert_real_image(run.report / "convergence.png")
    assert "frame 2." in (run.report / "index.html").read_text()


def test_unknown_frame_raises(tmp_path):
    run = make_run(tmp_path)
    with pytest.raises(RunDirError, match=r"frame 7 .*0-2"):
        write_report(run, frame=7)
    assert not run.report.exists()  # nothing written before the check


# Frame 0 bounded (U = 0.10 J, the lowest of its four runs), frame 1 an articulated object's
# trivial bound, frame 2 (no run found a path) proven caged.
BOUNDS = {
    0: {"lower": 0.07, "note": "level 0.0712 J"},
    1: {"lower": 0.0, "trivial": True, "note": "base only"},
    2: {"lower": INF, "caged": True, "note": "caged"},
}


def test_the_band_is_the_stored_lower_bound_up_to_the_best_upper_bound(tmp_path):
    escape, _ = read_table(make_run(tmp_path, BOUNDS).escape, "")
    band = interval_band(escape).set_index("frame")
    assert band.loc[0, "band_lower"] == 0.07 and band.loc[0, "band_upper"] == 0.10
    assert band.loc[0, "label"] == "bounded" and band.loc[0, "mark"] == ""
    # The trivial 0 J is not drawn as if it said something; the cage is a column, not a band.
    assert math.isnan(band.loc[1, "band_lower"]) and band.loc[1, "label"] == "trivial"
    assert math.isnan(band.loc[2, "band_lower"]) and math.isnan(band.loc[2, "band_upper"])
    assert (band.loc[2, "mark"], band.loc[2, "label"]) == ("caged", "caged (proven)")

    intervals = frame_intervals(escape).set_index("frame")
    assert intervals.loc[0, "upper_bound"] == 0.10 and intervals.loc[0, "lower_bound"] == 0.07
    assert intervals.loc[0, "gap"] == pytest.approx((0.10 - 0.07) / 0.10)
    assert intervals.loc[1, "gap"] == pytest.approx(1.0) and intervals.loc[1, "upper_bound"] == 0.30
    assert intervals.loc[2, "caged"] and intervals.loc[2, "gap"] == 0.0  # L = U = +inf: exact
    assert list(intervals["state"]) == ["bounded", "trivial", "caged (proven)"]


def test_no_escape_found_is_not_called_caged(tmp_path):
    bounds = {**BOUNDS, 2: {"lower": 0.15, "note": "time"}}  # frame 2: no path, and no cage proof
    escape, _ = read_table(make_run(tmp_path, bounds).escape, "")
    band = interval_band(escape).set_index("frame")
    assert (band.loc[2, "mark"], band.loc[2, "label"]) == ("lower", "no escape found, L = 0.15 J")
    assert band.loc[2, "marker_energy"] == 0.15 and math.isnan(band.loc[2, "band_lower"])
    row = frame_intervals(escape).set_index("frame").loc[2]
    assert not row.caged and row.state == "no escape found" and row.upper_bound == INF
    assert math.isnan(row.gap)

    page = write_report(run=RunDir(tmp_path / "t"), pictures=False).read_text()
    assert_real_image(tmp_path / "t" / "report" / "energy_curves.png")
    assert '<tr class="interval none"><td>2</td><td>0.15</td><td>+∞</td><td>–</td><td>no escape found' in page
    assert "interval caged" not in page


def test_the_page_lists_each_frames_interval(tmp_path):
    index = write_report(make_run(tmp_path, BOUNDS), pictures=False)
    page = index.read_text()
    assert "<h2>Proven bounds per frame</h2>" in page
    rows = re.findall(r'<tr class="interval (\w+)"><td>(\d+)</td><td>(.*?)</td><td>(.*?)</td><td>(.*?)</td>'
                      r"<td>(.*?)</td>", page)  # fmt: skip
    assert rows == [
        ("bounded", "0", "0.07", "0.1", "30 %", "bounded"),
        ("bounded", "1", "0", "0.3", "100 %", "trivial"),
        ("caged", "2", "+∞", "+∞", "0 %", "caged (proven)"),
    ]
    # The summary table is unchanged by the bounds: frame 2 is still "no escape found" per planner.
    summary = re.findall(r"<tr><td>(\d+)</td><td>(\w+)</td>(.*?)</tr>", page)
    assert len(summary) == 6 and all(("no escape found" in rest) == (f == "2") for f, _, rest in summary)


def test_a_table_without_bounds_reports_without_a_band(tmp_path):
    run = make_run(tmp_path)  # (as an escape.parquet of softfix ≤ 0.3.12 or `--no-bound`)
    escape, _ = read_table(run.escape, "")
    band = interval_band(escape)
    assert band["band_lower"].isna().all() and set(band["mark"]) == {""}
    assert list(band["label"]) == ["not bounded", "not bounded", "no escape found"]
    page = write_report(run, pictures=False).read_text()
    assert "This run has no lower bounds" in page and "interval bounded" not in page
