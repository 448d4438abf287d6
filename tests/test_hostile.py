"""Hostile input: a table of mistaken or malicious inputs, each ending in one line
`softfix: error: …` naming what is wrong and a non-zero exit — never a traceback, never a number.

The classes: settings that break the physics of the answer, physical nonsense in a scene or a
URDF, certificates that do not hold, the filesystem, and messages a user must be able to act on.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.runs.rundir import read_table, write_table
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
    (["--backend", "dask"], "--backend dask needs --scheduler tcp://HOST:PORT"),
    (["--backend", "dask", "--scheduler", "not-an-address"],
     "--scheduler not-an-address: not a scheduler address like tcp://HOST:PORT (missing port number"),
    (["--backend", "dask", "--scheduler", "foo://x:1"], "--scheduler foo://x:1: not a scheduler address"),
    (["--backend", "dask", "--scheduler", "tcp://x:99999"], "--scheduler tcp://x:99999: port 99999 is not"),
    (["--backend", "dask", "--scheduler", "tcp://no-such-host.invalid:8786"],
     "host 'no-such-host.invalid' not found"),
    (["--backend", "dask", "--scheduler", "tcp://127.0.0.1:1"], "no scheduler answers at 127.0.0.1:1"),
]  # fmt: skip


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
    from softfix_cli.errors import SoftfixError
    from softfix_cli.runs.rundir import RunDir
    from softfix_cli.runs.tasks import AnalyzeSettings
    from softfix_cli.scene.config import load_scene
    from softfix_cli.stages.analyze import analyze_run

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


def _drop(tmp_path: Path, obj: str, obstacle: str, extra: str = "") -> Path:
    path = tmp_path / "drop.yaml"
    path.write_text(f"name: drop\ngravity: 1000\nobject: {obj}\nobstacles: [{obstacle}]\n"
                    f"simulate: {{duration: 0.3, frames: 6{extra}}}\n")  # fmt: skip
    return path


def test_a_drop_that_tunnels_through_the_bowl_is_refused(tmp_path) -> None:
    """At 1000 m/s² the box falls 0.19 m per 1/240 s step when it meets the bowl, 1 cm thick: it
    went through it and on to z = -44.7 m, and read 0 J. Refused before a frame is written; the
    time step the message suggests lands the box in the bowl."""
    import re

    box, bowl = "{asset: box, position: [0, 0, 1.0]}", "{asset: bowl}"
    out = tmp_path / "tunnel"
    through = "into obstacle 'bowl' and out again within one time step: it passed through it"
    line = one_line_error(run("simulate", _drop(tmp_path, box, bowl), "--out", out, "--no-preview"), through)
    assert "between frames 0 and 1" in line and "the time step is too long" in line
    assert not (out / "frames.parquet").exists()
    shorter = re.search(r"use one of at most ([0-9.e-]+) s", line).group(1)
    again = run(
        "simulate", _drop(tmp_path, box, bowl, f", time_step: {shorter}"), "--out", out, "--no-preview"
    )
    assert again.exit_code == 0, again.output
    frames, _ = read_table(out / "frames.parquet", "")
    # Resting in the bowl: its centre half the box's 0.04 m height above the bowl's lowest point.
    assert 0.0 < frames["z"].iloc[-1] < 0.1


def test_a_fast_fall_past_every_obstacle_is_physics(tmp_path) -> None:
    """The same speeds beside the cup, touching nothing: the sphere falls on, and that is recorded
    (with a note at the first frame that finds it below the cup)."""
    sphere, cup = "{asset: sphere, position: [0.3, 0, 1.0]}", "{asset: cup}"
    out = tmp_path / "past"
    result = run("simulate", _drop(tmp_path, sphere, cup), "--out", out, "--no-preview")
    assert result.exit_code == 0, result.output
    assert result.output.count("the object is below every obstacle") == 1  # (said once, not refused)
    frames, _ = read_table(out / "frames.parquet", "")
    # Free fall (PyBullet caps speeds at 100 m/s): far below the cup, straight down.
    assert frames["z"].iloc[-1] < -10 and np.allclose(frames["x"], 0.3)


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


#: Damages of the one task file of `analysed_run`, and what `report` and `analyze` say of each.
TASK_DAMAGES = {
    "empty": "without its key and digest",
    "minus": "edited after it was written",  # (a negative bound)
    "other frame": "edited after it was written",
    "garbage": "unreadable (UnicodeDecodeError)",
    "lowered bound": "edited after it was written",
    # A forger who recomputes the digest: the bound no longer follows from the stored path.
    "forged": "its escape energy 0.01 J is not its critical configuration's rise",
    "forged energies": "a path state's stored energy",
    "other key": "a foreign file: its key 0123456789abcdef is not",
}


def _damage_task(task: Path, damage: str) -> None:
    from softfix_cli.runs.taskstore import _digest

    data = json.loads(task.read_text())
    if damage == "empty":
        task.write_text("{}")
        return
    if damage == "garbage":
        task.write_bytes(b"\x00\xff not json")
        return
    if damage == "minus":
        data["escape"]["escape_energy"] = -3.0
    elif damage == "other frame":
        data["escape"]["frame"] = 7
    elif damage in ("lowered bound", "forged"):
        data["escape"]["escape_energy"] = 0.01
    elif damage == "forged energies":
        for row in data["paths"]:
            row["energy"] *= 0.5
    elif damage == "other key":
        data["key"] = "0123456789abcdef"
    if damage.startswith("forged") or damage == "other key":
        data.pop("digest")
        data["digest"] = _digest(data)
    task.write_text(json.dumps(data))


@pytest.mark.parametrize("damage", list(TASK_DAMAGES))
def test_a_damaged_task_file_is_refused_by_report_and_computed_again(analysed_run, tmp_path, damage) -> None:
    damaged = _copy(analysed_run, tmp_path / damage.replace(" ", "_"))
    (task,) = (damaged / "tasks").glob("*.json")
    _damage_task(task, damage)
    line = one_line_error(run("report", "--run", damaged, "--no-pictures"), TASK_DAMAGES[damage])
    assert task.name in line and "run `softfix analyze` again" in line
    result = run(
        "analyze", "--run", damaged, "--planner", "incremental", "--runs", 1, "--time-limit", 1, "--jobs", 1
    )
    assert result.exit_code == 0, result.output
    assert f"{TASK_DAMAGES[damage]}" in result.output and "computing the task again" in result.output
    escape, _ = read_table(damaged / "escape.parquet", "")
    assert (escape["escape_energy"] > 0.2).all() and (escape["escape_energy"] < 0.31).all()
    assert run("report", "--run", damaged, "--no-pictures").exit_code == 0


def test_a_task_file_of_other_settings_under_this_name_is_foreign(analysed_run, tmp_path) -> None:
    again = _copy(analysed_run, tmp_path / "seeds")
    analyse = [
        "analyze",
        "--run",
        again,
        "--planner",
        "incremental",
        "--runs",
        1,
        "--time-limit",
        1,
        "--jobs",
        1,
    ]
    (mine,) = (again / "tasks").glob("*.json")
    assert run(*analyse, "--seed", 1).exit_code == 0
    (other,) = set((again / "tasks").glob("*.json")) - {mine}
    assert run(*analyse).exit_code == 0  # (the seed-0 result again, from its file)
    mine.write_bytes(other.read_bytes())  # the seed-1 result under the seed-0 name
    one_line_error(run("report", "--run", again, "--no-pictures"), f"{mine.name}: a foreign file")
    result = run(*analyse)
    assert result.exit_code == 0 and "a foreign file" in result.output, result.output


def test_an_edited_escape_table_is_refused_by_report(analysed_run, tmp_path) -> None:
    edited = _copy(analysed_run, tmp_path / "edited")
    escape, meta = read_table(edited / "escape.parquet", "")
    escape["escape_energy"] = 0.01
    write_table(escape, edited / "escape.parquet", meta)
    one_line_error(
        run("report", "--run", edited, "--no-pictures"), "escape_energy = 0.01 differs from its task file"
    )


def test_a_nan_in_the_frames_table_names_its_frame(sphere_run, tmp_path) -> None:
    damaged = _copy(sphere_run, tmp_path / "frames")
    frames, meta = read_table(damaged / "frames.parquet", "")
    frames.loc[0, "z"] = math.nan
    write_table(frames, damaged / "frames.parquet", meta)
    one_line_error(run("analyze", "--run", damaged, "--jobs", 1), "frame 0, column z = nan: not finite")


FRAMES_TABLES = [
    ("zero quaternion", lambda f: f.assign(qx=0.0, qy=0.0, qz=0.0, qw=0.0),
     "frame 0: qx, qy, qz, qw = 0, 0, 0, 0 is not a unit quaternion (norm 0; off 1 by at most 0.01"),
    ("quaternion of norm 2", lambda f: f.assign(qw=2.0), "qw = 0, 0, 0, 2 is not a unit quaternion (norm 2;"),
    ("obstacle quaternion", lambda f: f.assign(obstacle_0_qw=0.0),
     "frame 0: obstacle_0_qx, obstacle_0_qy, obstacle_0_qz, obstacle_0_qw = 0, 0, 0, 0 is not a unit"),
    ("nan quaternion", lambda f: f.assign(qx=math.nan), "frame 0, column qx = nan: not finite"),
    ("no frame column", lambda f: f.drop(columns=["frame"]), "no column 'frame' (the frame numbers)"),
    ("no rows", lambda f: f.iloc[:0], "frames.parquet: the frames table has no rows"),
    ("negative frame", lambda f: f.assign(frame=-3), "row 1: frame = -3: frame numbers must be whole"),
    ("fractional frame", lambda f: f.assign(frame=0.5), "row 1: frame = 0.5: frame numbers must be whole"),
    ("one frame twice", lambda f: pd.concat([f, f.assign(z=0.06)], ignore_index=True),
     "frame 0 appears in 2 rows (rows 1, 2): one pose per frame number"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("edit", "needle"), [t[1:] for t in FRAMES_TABLES], ids=[t[0] for t in FRAMES_TABLES]
)
def test_a_bad_frames_table_is_refused_by_every_stage(analysed_run, tmp_path, edit, needle) -> None:
    damaged = _copy(analysed_run, tmp_path / "frames")
    frames, meta = read_table(damaged / "frames.parquet", "")
    write_table(edit(frames), damaged / "frames.parquet", meta)
    for command in (
        ["analyze", "--jobs", 1],
        ["verify"],
        ["report", "--no-pictures"],
        ["perturb", "--jobs", 1],
    ):
        line = one_line_error(run(*command, "--run", damaged), needle)
        assert str(damaged / "frames.parquet") in line


@pytest.mark.parametrize(
    ("raw", "needle"),
    [
        (b"{not json", "its softfix metadata is not JSON ("),
        (b"[1, 2]", "its softfix metadata is not a JSON object (a list)"),
    ],
)
def test_frames_metadata_that_is_not_json(sphere_run, tmp_path, raw, needle) -> None:  # fmt: skip
    import pyarrow.parquet as pq

    damaged = _copy(sphere_run, tmp_path / "meta")
    table = pq.read_table(damaged / "frames.parquet")
    pq.write_table(table.replace_schema_metadata({**table.schema.metadata, b"softfix": raw}),
                   damaged / "frames.parquet")  # fmt: skip
    one_line_error(run("analyze", "--run", damaged, "--jobs", 1), f"frames.parquet: {needle}")


def test_a_nearly_unit_quaternion_is_normalised_not_refused(sphere_run, tmp_path) -> None:
    from softfix_cli.runs.rundir import RunDir, read_frames
    from softfix_cli.runs.tasks import frame_inputs

    rounded = _copy(sphere_run, tmp_path / "rounded")
    frames, meta = read_table(rounded / "frames.parquet", "")
    write_table(
        frames.assign(qw=1.004), rounded / "frames.parquet", meta
    )  # (off by 0.4 %: a float32 recorder)
    table, scene, _ = read_frames(RunDir(rounded))
    assert np.array_equal(frame_inputs(table, scene)[0].start[3:7], [0, 0, 0, 1])
    result = run("analyze", "--run", rounded, "--planner", "incremental", "--runs", 1, "--time-limit", 0.5,
                 "--jobs", 1)  # fmt: skip
    assert result.exit_code == 0, result.output
    escape, _ = read_table(rounded / "escape.parquet", "")
    assert 0.2 < escape["escape_energy"].iloc[0] < 0.31  # m g H = 0.2943 J, from above


def test_verify_refuses_a_path_state_that_is_no_orientation(analysed_run, tmp_path) -> None:
    damaged = _copy(analysed_run, tmp_path / "zero")
    paths, meta = read_table(damaged / "paths.parquet", "")
    second = paths.index[paths["kind"] == "waypoint"][1]
    paths.loc[second, ["qx", "qy", "qz", "qw"]] = 0.0
    write_table(paths, damaged / "paths.parquet", meta)
    result = run("verify", "--run", damaged)
    assert "state 1 of the path has a quaternion of norm 0: no orientation" in result.output
    one_line_error(result, "failed verification")


REPLAYED = [
    ("one frame twice", lambda f: pd.concat([f, f], ignore_index=True), "frame 0 appears in 2 rows (rows 1,"),
    ("negative frame", lambda f: f.assign(frame=-1), "row 1: frame = -1: frame numbers must be whole"),
    ("zero quaternion", lambda f: f.assign(qx=0.0, qy=0.0, qz=0.0, qw=0.0),
     "row 1: qx, qy, qz, qw is not a unit quaternion (norm 0;"),
]  # fmt: skip


@pytest.mark.parametrize(("edit", "needle"), [t[1:] for t in REPLAYED], ids=[t[0] for t in REPLAYED])
def test_bad_poses_to_replay(sphere_run, tmp_path, edit, needle) -> None:
    frames, _ = read_table(sphere_run / "frames.parquet", "")
    edit(frames).to_csv(tmp_path / "poses.csv", index=False)
    result = run("replay", SPHERE_CUP, tmp_path / "poses.csv", "--out", tmp_path / "r", "--no-preview")
    line = one_line_error(result, needle)
    assert "poses.csv" in line and not (tmp_path / "r").exists()


def test_geometry_edited_after_simulate_is_refused(tmp_path) -> None:
    import shutil

    for name in ("sphere.urdf", "cup.urdf"):
        shutil.copy(ROOT / "scenes" / "sphere_cup" / name, tmp_path / name)
    scene = tmp_path / "scene.yaml"
    scene.write_text(SPHERE_CUP.read_text().replace("../scenes/sphere_cup/", "./"))
    out = tmp_path / "run"
    assert run("simulate", scene, "--out", out, "--no-preview").exit_code == 0
    assert run("analyze", "--run", out, "--jobs", 1, "--planner", "incremental", "--runs", 1,
               "--time-limit", 0.3).exit_code == 0  # fmt: skip
    cup = tmp_path / "cup.urdf"
    cup.write_text(cup.read_text().replace("0.34 0.15", "0.34 0.25"))  # higher walls
    for command in (["analyze", "--jobs", 1], ["verify"], ["report", "--no-pictures"]):
        changed = f"{cup} has changed since the frames in {out / 'frames.parquet'} were recorded from it"
        one_line_error(run(*command, "--run", out), changed)
    assert "run `softfix simulate`" in run("verify", "--run", out).output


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


def test_sigterm_stops_an_analysis_like_ctrl_c(sphere_run, tmp_path) -> None:
    """SIGTERM (`kill`, a cluster's scheduler) to `softfix analyze`: the finished tasks stay and
    make the tables, the workers are stopped, one line says how to resume, exit code 128 + 15."""
    import os
    import signal
    import subprocess
    import sys
    import time

    psutil = pytest.importorskip("psutil")
    from softfix_cli.runs.taskstore import file_count

    stopped = _copy(sphere_run, tmp_path / "stopped")
    args = [sys.executable, "-m", "softfix_cli.cli", "analyze", "--run", str(stopped), "--planner", "all",
            "--runs", "4", "--time-limit", "2", "--jobs", "2"]  # fmt: skip
    workers: list = []

    def alive() -> list:
        out = []
        for p in workers:
            try:
                if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                    out.append(p)
            except psutil.NoSuchProcess:
                pass
        return out

    with open(tmp_path / "stderr.txt", "w") as err:
        proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=err, cwd=ROOT)
        try:
            deadline = time.monotonic() + 120
            while file_count(stopped / "tasks") < 1 and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            assert proc.poll() is None, "the analysis ended before it could be stopped"
            workers = psutil.Process(proc.pid).children(recursive=True)
            assert workers  # (the loky workers, and their resource trackers)
            os.kill(proc.pid, signal.SIGTERM)  # (the parent only, as `kill PID` does)
            proc.wait(timeout=60)
            deadline = time.monotonic() + 30
            while alive() and time.monotonic() < deadline:
                time.sleep(0.1)
            left = [p.cmdline() for p in alive()]
        finally:  # (a failing test leaves nothing running)
            if proc.poll() is None:
                proc.kill()
            for p in alive():
                p.kill()
    said = (tmp_path / "stderr.txt").read_text()
    assert proc.returncode == 128 + signal.SIGTERM, said
    assert not left, left
    assert "Traceback" not in said
    lines = [line for line in said.splitlines() if line.startswith("softfix: error:")]
    assert len(lines) == 1 and "stopped by SIGTERM: " in lines[0], said
    assert (
        "of 8 tasks are done and stored in" in lines[0] and "run the same command again to resume" in lines[0]
    )
    done = int(lines[0].split("SIGTERM: ")[1].split()[0])
    assert 1 <= done < 8 and file_count(stopped / "tasks") >= done
    assert len(read_table(stopped / "escape.parquet", "")[0]) == done


# ---- the filesystem ------------------------------------------------------------------------


def test_out_naming_an_existing_file(tmp_path) -> None:
    (tmp_path / "taken").write_text("mine")
    one_line_error(run("simulate", SPHERE_CUP, "--out", tmp_path / "taken"), "taken")
    assert (tmp_path / "taken").read_text() == "mine"


def test_a_full_disk_is_one_line(sphere_run, tmp_path, monkeypatch) -> None:
    import errno

    from softfix_cli.runs import rundir

    def full(path, data):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(rundir, "atomic_write_bytes", full)
    monkeypatch.setattr("softfix_cli.runs.taskstore.atomic_write_bytes", full)
    one_line_error(run("analyze", "--run", sphere_run, "--planner", "incremental", "--runs", 1,
                       "--time-limit", 0.2, "--jobs", 1), "No space left on device")  # fmt: skip


def test_files_follow_the_umask(sphere_run) -> None:
    import os

    from softfix_cli.files import FILE_MODE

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
