"""The command line: bad input ends with one clear line and a non-zero exit, never a traceback."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from tests.conftest import ROOT

runner = CliRunner()


def run(*args: str):
    return runner.invoke(app, list(args))


def assert_one_line_error(result, needle: str) -> None:
    assert result.exit_code != 0
    text = result.output.strip()
    assert "Traceback" not in text
    lines = [line for line in text.splitlines() if line.startswith("softfix: error:")]
    assert len(lines) == 1, text
    assert needle in lines[0], text


@pytest.fixture
def scene_file(tmp_path: Path):
    def write(text: str) -> str:
        path = tmp_path / "scene.yaml"
        path.write_text(text)
        return str(path)

    return write


def test_missing_yaml(tmp_path) -> None:
    assert_one_line_error(run("simulate", str(tmp_path / "nope.yaml")), "not found")


def test_malformed_yaml(scene_file) -> None:
    assert_one_line_error(run("simulate", scene_file("name: [unclosed\n")), "malformed YAML")


def test_unknown_key(scene_file) -> None:
    assert_one_line_error(run("simulate", scene_file("name: a\nobject: {asset: ring}\nfoo: 1\n")), "'foo'")


def test_missing_urdf(scene_file) -> None:
    path = scene_file("name: a\nobject: {urdf: meshes/missing.urdf}\n")
    assert_one_line_error(run("simulate", path), "missing.urdf")


def test_start_pose_in_collision(scene_file, tmp_path) -> None:
    text = "name: a\nobject: {asset: sphere, position: [0, 0, 0]}\nobstacles: [{asset: cup}]\n"
    result = run("simulate", scene_file(text), "--out", str(tmp_path / "run"))
    assert_one_line_error(result, "in collision")


def test_unknown_planner(tmp_path) -> None:
    out = tmp_path / "run"
    assert run("simulate", str(ROOT / "configs" / "sphere_cup.yaml"), "--out", str(out)).exit_code == 0
    assert_one_line_error(run("analyze", "--run", str(out), "--planner", "astar"), "unknown planner")
    assert_one_line_error(run("analyze", "--run", str(out), "--frames", "9"), "frame 9")
    assert_one_line_error(run("analyze", "--run", str(out), "--runs", "0"), "--runs")


def test_run_directory_without_frames(tmp_path) -> None:
    assert_one_line_error(run("analyze", "--run", str(tmp_path)), "frames.parquet")
    assert_one_line_error(run("analyze", "--run", str(tmp_path / "missing")), "not found")
    assert_one_line_error(run("report", "--run", str(tmp_path)), "frames.parquet")


def test_report_before_analyze(tmp_path) -> None:
    out = tmp_path / "run"
    run("simulate", str(ROOT / "configs" / "sphere_cup.yaml"), "--out", str(out))
    assert_one_line_error(run("report", "--run", str(out)), "escape.parquet")


def test_help_mentions_units() -> None:
    result = run("analyze", "--help")
    assert result.exit_code == 0
    assert "in s" in result.output and "(J)" in result.output


def test_replay_errors_are_one_line(tmp_path) -> None:
    config = str(ROOT / "configs" / "sphere_cup.yaml")
    assert_one_line_error(run("replay", config, str(tmp_path / "none.csv")), "poses file not found")
    (tmp_path / "poses.csv").write_text("x,y,z\n0,0,0.05\n")
    assert_one_line_error(run("replay", config, str(tmp_path / "poses.csv")), "missing column(s) qx")
    (tmp_path / "ok.csv").write_text("x,y,z,qx,qy,qz,qw\n0,0,0.05,0,0,0,1\n")
    assert_one_line_error(run("replay", config, str(tmp_path / "ok.csv"), "--origin", "tip"), "--origin")


def test_missing_mesh_and_concave_object_are_one_line(scene_file) -> None:
    path = scene_file("name: a\nobject: {mesh: nowhere.obj, mass: 1}\n")
    assert_one_line_error(run("simulate", path), "nowhere.obj")
    mesh = ROOT / "scenes" / "meshes" / "torus.obj"
    path = scene_file(f"name: a\nobject: {{mesh: {mesh}, mass: 1, collision: {{mode: concave}}}}\n")
    assert_one_line_error(run("simulate", path), "object.collision.mode")
    path = scene_file(f"name: a\nobject: {{mesh: {mesh}}}\n")
    assert_one_line_error(run("simulate", path), "object.mass")
