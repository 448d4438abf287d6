"""Hostile input: a table of mistaken or malicious inputs, each ending in one line
`softfix: error: …` naming what is wrong and a non-zero exit — never a traceback, never a number.

The classes: settings that break the physics of the answer, physical nonsense in a scene or a
URDF, certificates that do not hold, the filesystem, and messages a user must be able to act on.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.rundir import read_table, write_table
from tests.conftest import MESHES, ROOT

runner = CliRunner()
SPHERE_CUP = ROOT / "configs" / "sphere_cup.yaml"
INERTIA = '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/>'


def run(*args: str):
    return runner.invoke(app, [str(a) for a in args])


def one_line_error(result, needle: str) -> str:
    """The error line; asserts exit code 1, exactly one `softfix: error:` line holding `needle`,
    no traceback and no escape-energy table."""
    text = result.output
    assert result.exit_code == 1, (result.exit_code, text)
    assert "Traceback" not in text and "escape energy [J]" not in text, text
    lines = [line for line in text.splitlines() if line.startswith("softfix: error:")]
    assert len(lines) == 1, text
    assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def sphere_run(tmp_path_factory) -> Path:
    """The static sphere-in-a-cup scene simulated (one frame), not analysed."""
    out = tmp_path_factory.mktemp("hostile") / "run"
    assert run("simulate", SPHERE_CUP, "--out", out, "--no-preview").exit_code == 0
    return out


@pytest.fixture(scope="module")
def analysed_run(tmp_path_factory) -> Path:
    """The same, analysed once (1 run of the baseline, 1 s)."""
    out = tmp_path_factory.mktemp("hostile") / "analysed"
    assert run("simulate", SPHERE_CUP, "--out", out, "--no-preview").exit_code == 0
    result = run(
        "analyze", "--run", out, "--planner", "incremental", "--runs", 1, "--time-limit", 1, "--jobs", 1
    )
    assert result.exit_code == 0, result.output
    return out


# ---- settings that break the physics of the answer (command line) ------------------------

ANALYZE_OPTIONS = [
    (["--tolerance", "nan"], "--tolerance = nan: expected a finite number"),
    (["--tolerance", "inf"], "--tolerance = inf: expected a finite number"),
    (["--tolerance", "0.5"], "--tolerance = 0.5: must be >= 0 and <= 0.05 m"),
    (["--tolerance", "-1"], "--tolerance = -1.0: must be >= 0"),
    (["--time-limit", "inf"], "--time-limit = inf: expected a finite number"),
    (["--time-limit", "1e300"], "--time-limit = 1e+300: must be > 0 and <= 86400 s"),
    (["--time-limit", "0"], "--time-limit = 0.0: must be > 0"),
    (["--time-limit", "nan"], "--time-limit = nan"),
    (["--runs", "0"], "--runs = 0: must be >= 1"),
    (["--runs", "1e9"], "Invalid value for '--runs'"),
    (["--runs", "100000"], "--runs = 100000: must be >= 1 and <= 10000"),
    (["--seed", "-1"], "--seed = -1: must be >= 0"),
    (["--jobs", "0"], "--jobs = 0: must be >= 1"),
    (["--frames", "99"], "frame 99 does not exist"),
    (["--frames", "a-b"], "'a-b' is not a range"),
    (["--planner", "astar"], "unknown planner 'astar'"),
    (["--backend", "mpi"], "--backend mpi: choose from loky, dask"),
    (["--bogus"], "No such option: --bogus"),
    (["--runs", "abc"], "Invalid value for '--runs'"),
    (["--planner-stall", "rrt=1"], "--planner-stall: unknown planner 'rrt'"),
    (["--planner-stall", "incremental=inf"], "--planner-stall.incremental = inf: expected a finite number"),
]


@pytest.mark.parametrize(
    ("options", "needle"), ANALYZE_OPTIONS, ids=[" ".join(o) for o, _ in ANALYZE_OPTIONS]
)
def test_bad_analyze_options(sphere_run, options, needle) -> None:
    one_line_error(run("analyze", "--run", sphere_run, "--jobs", 1, *options), needle)


SIMULATE_OPTIONS = [
    (["--frames", "0"], "--frames = 0: must be >= 1"),
    (["--frames", "2000000"], "--frames = 2000000: must be >= 1 and <= 1000000"),
    (["--duration", "inf"], "--duration = inf: expected a finite number"),
    (["--duration", "-1"], "--duration = -1.0: must be >= 0"),
    (["--duration", "nan"], "--duration = nan"),
    (["--duration", "1e9"], "--duration = 1e+09: must be >= 0 and <= 86400 s"),
]


@pytest.mark.parametrize(
    ("options", "needle"), SIMULATE_OPTIONS, ids=[" ".join(o) for o, _ in SIMULATE_OPTIONS]
)
def test_bad_simulate_options(tmp_path, options, needle) -> None:
    one_line_error(run("simulate", SPHERE_CUP, "--out", tmp_path / "r", *options), needle)


def test_bad_validate_options(tmp_path) -> None:
    one_line_error(run("validate", "--time-limit", "inf", "--out", tmp_path), "--time-limit = inf")
    one_line_error(run("validate", "--runs", "0", "--out", tmp_path), "--runs = 0")
    one_line_error(run("validate", "--descent", "maybe", "--out", tmp_path), "--descent maybe")


def test_python_api_checks_what_the_command_line_checks(sphere_run) -> None:
    from softfix_cli.analyze import AnalyzeSettings, analyze_run
    from softfix_cli.config import load_scene
    from softfix_cli.errors import SoftfixError
    from softfix_cli.rundir import RunDir

    with pytest.raises(SoftfixError, match="collision_tolerance = -1: must be >= 0"):
        analyze_run(RunDir(sphere_run), jobs=1, collision_tolerance=-1)
    with pytest.raises(SoftfixError, match="resolution = 5: must be > 0 and <= 0.1"):
        analyze_run(RunDir(sphere_run), jobs=1, resolution=5)
    settings = AnalyzeSettings.from_scene(load_scene(SPHERE_CUP))
    # Overrides apply to a given settings object too (they were silently dropped).
    with pytest.raises(SoftfixError, match="time_limit = inf"):
        analyze_run(RunDir(sphere_run), settings=settings, jobs=1, time_limit=math.inf)
    with pytest.raises(SoftfixError, match="unknown analysis setting"):
        analyze_run(RunDir(sphere_run), jobs=1, time_limt=3)


# ---- physical nonsense in a scene config ---------------------------------------------------

SCENE = "name: hostile\nobject: {object}\nobstacles: [{{asset: cup}}]\n{extra}"
SPHERE = "{asset: sphere, position: [0, 0, 0.05]}"
CONFIGS = [
    (
        SPHERE,
        "analyze: {collision_tolerance: 1.0}\n",
        "analyze.collision_tolerance = 1.0: must be >= 0 and <= 0.05 m",
    ),
    (SPHERE, "analyze: {collision_tolerance: .nan}\n", "analyze.collision_tolerance = nan"),
    (SPHERE, "analyze: {time_limit: .inf}\n", "analyze.time_limit = inf: expected a finite number"),
    (SPHERE, "analyze: {runs: 2.5}\n", "analyze.runs = 2.5: expected an integer"),
    (SPHERE, "analyze: {probe: 1}\n", "analyze.probe = 1: expected true or false"),
    (SPHERE, "analyze: {planner_stall: {rrt: 1}}\n", "analyze.planner_stall: unknown planner 'rrt'"),
    (SPHERE, "analyze: {planner_stall: 2}\n", "analyze.planner_stall = 2: expected a mapping"),
    (SPHERE, "simulate: {frames: 1e9}\n", "simulate.frames = 1e+09: must be >= 1 and <= 1000000"),
    (SPHERE, "simulate: {frames: 1000000000}\n", "simulate.frames = 1000000000: must be >= 1 and <= 1000000"),
    (SPHERE, "simulate: {duration: 0.001, time_step: 0.01}\n", "simulate.time_step = 0.01: longer than"),
    (SPHERE, "simulate: {time_step: 0}\n", "simulate.time_step = 0: must be > 0"),
    (SPHERE, "gravity: 1e300\n", "gravity = 1e+300: must be >= 0 and <= 1000 m/s²"),
    (SPHERE, "gravity: -9.81\n", "gravity = -9.81: must be >= 0"),
    ("{asset: chain, stiffness: 1e12}", "", "object.stiffness = 1e+12: must be >= 0 and <= 10000 N·m/rad"),
    ("{asset: chain, stiffness: [1, -1, 1]}", "", "object.stiffness[1] = -1: must be >= 0"),
    ("{asset: chain, joint_limit: 4}", "", "object.joint_limit = 4: must be > 0 and <= 3.14159"),
    ("{asset: sphere, params: {radius: -0.1}}", "", "radius = -0.1: must be > 0"),
    ("{asset: sphere, params: {mass: 0}}", "", "mass = 0: must be > 0"),
    ("{asset: chain, params: {links: 3.7}}", "", "links = 3.7: expected a whole number"),
    ("{asset: chain, params: {links: 100000}}", "", "links = 100000: expected a whole number from 1 to 256"),
    ("{asset: ring, params: {major_radius: .nan}}", "", "major_radius = nan: expected a finite number"),
    (SPHERE, "camera: {width: 5000}\n", "camera.width = 5000: must be >= 16 and <= 4096 pixels"),
    (SPHERE, "camera: {fov: 200}\n", "camera.fov = 200: must be > 0 and <= 179 degrees"),
    (SPHERE, "name: again\n", "key 'name' given twice"),
    ("{asset: sphere, position: [0, 0, .nan]}", "", "object.position[2]"),
    ("{asset: sphere, orientation: [0, 0, 0, 0]}", "", "unit quaternion"),
    (f"{{mesh: {MESHES / 'torus.obj'}}}", "", "missing required key 'object.mass'"),
    (f"{{mesh: {MESHES / 'torus.obj'}, mass: 0}}", "", "object.mass = 0: must be > 0"),
    (f"{{mesh: {MESHES / 'torus.obj'}, mass: 1, collision: {{resolution: 5}}}}", "",
     "object.collision.resolution = 5: must be >= 10000"),
    (SPHERE, "colour: red\n", "unknown key 'colour'"),
]  # fmt: skip


@pytest.mark.parametrize(("obj", "extra", "needle"), CONFIGS, ids=[n for _, _, n in CONFIGS])
def test_bad_scene_configs(tmp_path, obj, extra, needle) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE.format(object=obj, extra=extra))
    one_line_error(run("simulate", path, "--out", tmp_path / "r", "--no-preview"), needle)


def urdf(tmp_path: Path, inside: str, joints: str = "") -> Path:
    path = tmp_path / "body.urdf"
    path.write_text(f'<robot name="b">{inside}{joints}</robot>')
    return path


def link(name: str = "b", mass: str = "0.2", collision: bool = True) -> str:
    shape = '<collision><geometry><sphere radius="0.05"/></geometry></collision>' if collision else ""
    return f'<link name="{name}"><inertial><mass value="{mass}"/>{INERTIA}</inertial>{shape}</link>'


URDFS = [
    (link(mass="0"), "", "link 'b' has mass 0.0 kg"),
    (link(mass="-0.2"), "", "link 'b' has mass -0.2 kg"),
    (link(mass="1e30"), "", "has mass 1e+30 kg (expected > 0 and <= 10000 kg"),
    (link(collision=False), "", "the object has no collision geometry"),
    ('<link name="b">', "", "not valid URDF XML"),
    ('<link name="b"><collision><geometry><mesh filename="nope.obj"/></geometry></collision></link>', "",
     "mesh file nope.obj not found"),
    (link("a") + link("c"), '<joint name="j" type="revolute"><parent link="a"/><child link="c"/></joint>',
     "does not specify limits"),
    (link().replace('radius="0.05"', 'radius="-0.05"'), "",
     "link 'b' <sphere>: radius = '-0.05': must be >= 0 and <= 1000 m"),
    (link().replace('<mass value="0.2"/>', '<mass value="heavy"/>'), "",
     "<mass>: value = 'heavy': expected a"),
    (link().replace('ixx="1e-3"', 'ixx="-1e-3"'), "", "<inertia>: ixx = '-1e-3': must be >= 0 kg·m²"),
    (link().replace("<geometry>", '<origin xyz="nan 0 0"/><geometry>'), "", "<origin>: xyz = 'nan 0 0'"),
    (link("a") + link("c"), '<joint name="j" type="revolute"><parent link="a"/><child link="c"/>'
     '<axis xyz="0 0 0"/><limit lower="-1" upper="1"/></joint>', "joint 'j' <axis>: xyz = '0 0 0'"),
    (link("a") + link("c"), '<joint name="j" type="revolute"><parent link="a"/><child link="c"/>'
     '<limit lower="1" upper="-1"/></joint>', "lower = 1 rad is above upper = -1 rad"),
    # PyBullet crashes (exit 139) on these rather than refusing them:
    (link("a") + link("c"), '<joint name="j" type="fixed"><parent link="a"/><child link="c"/></joint>'
     '<joint name="k" type="fixed"><parent link="c"/><child link="a"/></joint>', "found none (every link"),
    (link("a") + link("b") + link("c"),
     '<joint name="j" type="fixed"><parent link="a"/><child link="c"/></joint>'
     '<joint name="k" type="fixed"><parent link="b"/><child link="c"/></joint>', "link 'c' is the child"),
    (link("a") + link("c"), "", "exactly one root link (one without a parent joint); found 'a', 'c'"),
    (link("a"), '<joint name="j" type="fixed"><parent link="a"/><child link="x"/></joint>',
     "joint 'j' <child> names link 'x', which the URDF lacks"),
    (link("a") + link("a"), "", "link 'a' is defined twice"),
    # PyBullet makes a floating joint fixed without a word; the object's model has no prismatic ones:
    (link("a") + link("c"), '<joint name="j" type="floating"><parent link="a"/><child link="c"/></joint>',
     "joint 'j' is floating: PyBullet would load it as a fixed joint without a word"),
    (link("a") + link("c"), '<joint name="j" type="prismatic"><parent link="a"/><child link="c"/>'
     '<limit lower="0" upper="1"/></joint>', "joint 'j' is prismatic: softfix's object is a tree"),
    (link("a") + link("c"), '<joint name="j" type="hinge"><parent link="a"/><child link="c"/></joint>',
     "type = 'hinge': expected one of revolute"),
    # Text where a number belongs (PyBullet reads 0), an unexpanded xacro expression:
    (link().replace('radius="0.05"', 'radius="big"'), "", "radius = 'big': expected a finite number"),
    (link("a") + link("c"), '<joint name="j" type="fixed"><parent link="a"/><child link="c"/>'
     '<origin xyz="$(arg x) 0 0"/></joint>', "(an unexpanded xacro expression: give softfix the .xacro"),
]  # fmt: skip


def test_an_obstacle_that_pybullet_would_crash_on_is_refused_too(tmp_path) -> None:
    body = urdf(tmp_path, link("a") + link("c"))
    path = tmp_path / "scene.yaml"
    path.write_text(
        f"name: s\nobject: {{asset: sphere, position: [0, 0, 0.3]}}\nobstacles: [{{urdf: {body}}}]\n"
    )
    line = one_line_error(run("simulate", path, "--out", tmp_path / "r"), "exactly one root link")
    assert "obstacles[0] (obstacle):" in line  # the role is named


@pytest.mark.parametrize(("inside", "joints", "needle"), URDFS, ids=[n for _, _, n in URDFS])
def test_bad_urdfs(tmp_path, inside, joints, needle) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE.format(object=f"{{urdf: {urdf(tmp_path, inside, joints)}, position: [0, 0, 0.3]}}",
                                 extra=""))  # fmt: skip
    one_line_error(run("simulate", path, "--out", tmp_path / "r", "--no-preview"), needle)


def test_a_directory_as_urdf_and_a_script_without_joints(tmp_path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text(SCENE.format(object=f"{{urdf: {tmp_path}}}", extra=""))
    one_line_error(run("simulate", path), "is a directory, not a file")
    path.write_text("name: s\nobject: {asset: sphere, position: [0, 0, 0.3]}\n"
                    "obstacles: [{asset: cup, motion: [{time: 0.5, joints: 0.3}]}]\n")  # fmt: skip
    one_line_error(
        run("simulate", path, "--out", tmp_path / "r"), "has no revolute or prismatic joints to move"
    )


def test_a_spring_too_stiff_for_the_time_step(tmp_path) -> None:
    path = tmp_path / "scene.yaml"
    path.write_text("name: s\nobject: {asset: chain, stiffness: 5000, position: [0, 0, 0.5]}\n"
                    "obstacles: [{asset: plate}]\nsimulate: {duration: 0.5, frames: 5}\n")  # fmt: skip
    one_line_error(run("simulate", path, "--out", tmp_path / "r"), "is too stiff for simulate.time_step")


# ---- certificates that do not hold ---------------------------------------------------------


def _copy(src: Path, dst: Path) -> Path:
    import shutil

    shutil.copytree(src, dst)
    return dst


def test_verify_refuses_a_nan_waypoint_and_a_missing_path(analysed_run, tmp_path) -> None:
    damaged = _copy(analysed_run, tmp_path / "nan")
    paths, meta = read_table(damaged / "paths.parquet", "")
    paths.loc[paths.index[paths["kind"] == "waypoint"][1], "x"] = math.nan
    write_table(paths, damaged / "paths.parquet", meta)
    assert "not finite" in run("verify", "--run", damaged).output
    one_line_error(run("verify", "--run", damaged), "failed verification")
    missing = _copy(analysed_run, tmp_path / "missing")
    write_table(paths.iloc[:0], missing / "paths.parquet", meta)
    result = run("verify", "--run", missing)
    assert "its path is not stored" in result.output
    one_line_error(result, "failed verification")


def test_verify_checks_with_the_scenes_tolerance(analysed_run, tmp_path) -> None:
    damaged = _copy(analysed_run, tmp_path / "tol")
    escape, meta = read_table(damaged / "escape.parquet", "")
    meta["settings"]["collision_tolerance"] = float("nan")
    escape["collision_tolerance"] = float("nan")
    write_table(escape, damaged / "escape.parquet", meta)
    result = run("verify", "--run", damaged)
    assert result.exit_code == 0 and "1 ok" in result.output, result.output


@pytest.mark.parametrize("damage", ["empty", "minus", "foreign", "garbage"])
def test_a_damaged_task_file_is_computed_again(analysed_run, tmp_path, damage) -> None:
    damaged = _copy(analysed_run, tmp_path / damage)
    (task,) = (damaged / "tasks").glob("*.json")
    data = json.loads(task.read_text())
    if damage == "empty":
        task.write_text("{}")
    elif damage == "minus":
        data["escape"]["escape_energy"] = -3.0
        task.write_text(json.dumps(data))
    elif damage == "foreign":
        data["escape"]["frame"] = 7
        task.write_text(json.dumps(data))
    else:
        task.write_bytes(b"\x00\xff not json")
    result = run(
        "analyze", "--run", damaged, "--planner", "incremental", "--runs", 1, "--time-limit", 1, "--jobs", 1
    )
    assert result.exit_code == 0, result.output
    assert "computing the task again" in result.output
    escape, _ = read_table(damaged / "escape.parquet", "")
    assert (escape["escape_energy"] > 0.2).all() and (escape["escape_energy"] < 0.31).all()


def test_a_nan_in_the_frames_table_names_its_frame(sphere_run, tmp_path) -> None:
    damaged = _copy(sphere_run, tmp_path / "frames")
    frames, meta = read_table(damaged / "frames.parquet", "")
    frames.loc[0, "z"] = math.nan
    write_table(frames, damaged / "frames.parquet", meta)
    one_line_error(run("analyze", "--run", damaged, "--jobs", 1), "frame 0, column z = nan: not finite")


def test_a_corrupt_escape_table_is_rebuilt(analysed_run, tmp_path) -> None:
    damaged = _copy(analysed_run, tmp_path / "corrupt")
    (damaged / "escape.parquet").write_bytes(b"not parquet at all")
    result = run(
        "analyze", "--run", damaged, "--planner", "incremental", "--runs", 1, "--time-limit", 1, "--jobs", 1
    )
    assert result.exit_code == 0 and "writing it again" in result.output, result.output
    assert len(read_table(damaged / "escape.parquet", "")[0]) == 1


def test_a_shorter_analysis_says_it_replaces_a_longer_one(analysed_run, tmp_path) -> None:
    again = _copy(analysed_run, tmp_path / "again")
    result = run(
        "analyze", "--run", again, "--planner", "incremental", "--runs", 1, "--time-limit", 0.5, "--jobs", 1
    )
    assert result.exit_code == 0 and "replacing 1 earlier results" in result.output, result.output
    assert "0.5" in result.output  # the summary's time-limit column


# ---- the filesystem ------------------------------------------------------------------------


def test_out_naming_an_existing_file(tmp_path) -> None:
    (tmp_path / "taken").write_text("mine")
    one_line_error(run("simulate", SPHERE_CUP, "--out", tmp_path / "taken"), "taken")
    assert (tmp_path / "taken").read_text() == "mine"


def test_a_full_disk_is_one_line(sphere_run, tmp_path, monkeypatch) -> None:
    import errno

    from softfix_cli import rundir

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(rundir, "atomic_write_bytes", full)
    monkeypatch.setattr("softfix_cli.taskstore.atomic_write_bytes", full)
    one_line_error(run("analyze", "--run", sphere_run, "--planner", "incremental", "--runs", 1,
                       "--time-limit", 0.2, "--jobs", 1), "No space left on device")  # fmt: skip


def test_files_follow_the_umask(sphere_run) -> None:
    import os

    from softfix_cli.rundir import FILE_MODE

    mode = os.stat(sphere_run / "frames.parquet").st_mode & 0o777
    assert mode == FILE_MODE and mode & 0o044  # readable by others under the usual umask 022


# ---- output people read correctly ---------------------------------------------------------


def test_help_shows_defaults_and_no_banner() -> None:
    result = run("analyze", "--help")
    assert result.exit_code == 0
    assert "[default: the most recently simulated under runs/]" in " ".join(result.output.split())
    assert "pybullet build time" not in result.output


def test_progress_is_plain_lines_off_a_terminal(sphere_run, tmp_path) -> None:
    again = _copy(sphere_run, tmp_path / "progress")
    result = run(
        "analyze", "--run", again, "--planner", "incremental", "--runs", 2, "--time-limit", 0.3, "--jobs", 1
    )
    assert result.exit_code == 0
    assert "planning: 2/2 tasks" in result.output and "s elapsed" in result.output


def test_a_frames_table_survives_as_csv(sphere_run, tmp_path) -> None:
    # (what `replay` takes: the table's own column names)
    frames, _ = read_table(sphere_run / "frames.parquet", "")
    frames.to_csv(tmp_path / "poses.csv", index=False)
    assert len(pd.read_csv(tmp_path / "poses.csv")) == 1
