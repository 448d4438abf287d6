"""Escape-path certificates: stored paths re-check at a finer resolution; corrupted ones fail."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from softfix_cli.analyze import analyze_run
from softfix_cli.cli import app
from softfix_cli.config import load_scene
from softfix_cli.rundir import read_table, write_table
from softfix_cli.simulate import simulate_scene
from softfix_cli.verify import verify_run
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def analysed_run(tmp_path_factory):
    scene = load_scene(ROOT / "configs" / "sphere_cup.yaml")
    run = simulate_scene(scene, tmp_path_factory.mktemp("v") / "run")
    analyze_run(run, jobs=1, planners=("incremental",), runs=1, time_limit=1.0)
    return run


def test_stored_paths_verify(analysed_run) -> None:
    verdicts = verify_run(analysed_run)
    assert len(verdicts) == 1
    assert verdicts["ok"].all(), verdicts["reason"].tolist()
    # The re-evaluated peak equals the reported bound, which is the sphere-in-cup escape energy.
    assert verdicts["peak_rise"].iloc[0] == pytest.approx(verdicts["reported"].iloc[0], abs=1e-9)
    assert verdicts["states_checked"].iloc[0] > 100


def test_corrupted_path_fails_verification(analysed_run, tmp_path) -> None:
    paths, meta = read_table(analysed_run.paths, "")
    waypoints = paths.index[paths["kind"] == "waypoint"]
    middle = waypoints[len(waypoints) // 2]
    # Move one waypoint into the cup's +x wall (inner face at x = 0.15 m, 0.02 m thick).
    paths.loc[middle, ["x", "y", "z"]] = [0.16, 0.0, 0.08]
    write_table(paths, analysed_run.paths, meta)
    verdicts = verify_run(analysed_run)
    assert not verdicts["ok"].iloc[0]
    assert "penetrates obstacle 'cup'" in verdicts["reason"].iloc[0]
    result = CliRunner().invoke(app, ["verify", "--run", str(analysed_run.path)])
    assert result.exit_code == 1
    assert "failed verification" in result.output and "penetrates obstacle 'cup'" in result.output
