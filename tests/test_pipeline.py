"""End-to-end smoke run of the three commands on the ring-hook scene with a tiny budget."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pandas as pd

from tests.conftest import ROOT


def softfix(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "softfix_cli.cli", *args]
    return subprocess.run(
        cmd,
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_simulate_analyze_report(tmp_path) -> None:
    run = tmp_path / "ring"
    done = softfix(
        "simulate", "configs/ring_hook.yaml", "--out", str(run), "--frames", "3", "--duration", "2.0"
    )
    assert done.returncode == 0, done.stderr
    frames = pd.read_parquet(run / "frames.parquet")
    assert list(frames["frame"]) == [0, 1, 2]
    assert set(frames.columns) >= {"time", "x", "y", "z", "qx", "qy", "qz", "qw", "energy_total"}

    done = softfix("analyze", "--run", str(run), "--runs", "2", "--time-limit", "1", "--jobs", "2",
                   "--verify")  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "0 failed" in done.stdout  # every stored escape path re-checks at 10x resolution
    escape = pd.read_parquet(run / "escape.parquet")
    assert len(escape) == 3 * 2 * 2
    assert set(escape["planner"]) == {"bitstar", "incremental"}
    assert escape["seed"].nunique() == 3 * 2  # paired across planners, distinct across runs
    # Frame 0: the ring is above the hook and can slide off sideways: exactly 0 J.
    assert (escape.loc[escape["frame"] == 0, "escape_energy"] == 0.0).all()
    # Frame 2 (t = 2 s): the ring hangs in the bend; any escape needs lifting it over the tip.
    caught = escape[escape["frame"] == 2]
    assert (caught["escape_energy"] > 0.3).all()
    assert np.all(caught["probe_energy"] >= caught["escape_energy"])  # planners start from the probe
    convergence = pd.read_parquet(run / "convergence.parquet")
    assert set(convergence.columns) >= {"frame", "planner", "run", "time", "escape_energy"}
    paths = pd.read_parquet(run / "paths.parquet")
    assert (paths["kind"] == "critical").sum() == escape["found"].sum()

    for name in ("frames.png", "drop.gif"):  # the drop preview written by simulate
        assert (run / "preview" / name).stat().st_size > 1000

    done = softfix("report", "--run", str(run), "--animate", "2")
    assert done.returncode == 0, done.stderr
    for name in ("energy_curves.png", "convergence.png", "index.html", "critical_2.png", "escape_2.gif"):
        assert (run / "report" / name).stat().st_size > 1000
    page = (run / "report" / "index.html").read_text()
    assert 'src="data:image/gif;base64,' in page and "maximum-energy state of the best escape path" in page
    assert 'src="critical' not in page and 'src="energy' not in page  # images embedded, not linked
    assert "rendering_time_s" in page and "pybullet" in page  # settings and software versions

    # Analysing one frame again keeps the other frames' rows.
    done = softfix(
        "analyze",
        "--run",
        str(run),
        "--runs",
        "1",
        "--time-limit",
        "0.5",
        "--frames",
        "0",
        "--planner",
        "bitstar",
        "--jobs",
        "1",
    )
    assert done.returncode == 0, done.stderr
    again = pd.read_parquet(run / "escape.parquet")
    assert len(again) == len(escape) - 2 + 1
