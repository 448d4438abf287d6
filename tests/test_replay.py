"""Poses recorded elsewhere: replay into a run directory, resting contact pushed out at analysis."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from softfix_cli.errors import ConfigError, StartInCollisionError
from softfix_cli.runs.rundir import read_frames
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.replay import replay_poses
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import make_scene

G = 9.81
CUP = {"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}


def sphere_at(z: float) -> dict:
    return {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.02, -0.01, z]}


def test_simulated_frames_written_as_csv_replay_to_the_same_frames(tmp_path) -> None:
    scene = make_scene(sphere_at(0.3), [CUP], simulate={"duration": 0.6, "frames": 6})
    simulated = simulate_scene(scene, tmp_path / "sim")
    frames, _, _ = read_frames(simulated)
    frames.to_csv(tmp_path / "poses.csv", index=False)
    replayed = replay_poses(scene, tmp_path / "poses.csv", tmp_path / "replay")
    again, _, meta = read_frames(replayed)
    assert list(again.columns) == list(frames.columns)
    assert np.allclose(again.to_numpy(float), frames.to_numpy(float), rtol=0, atol=1e-12)
    assert meta["pose_origin"] == "com"


def test_replayed_pose_in_resting_contact_is_analysed_with_its_start_shift(tmp_path) -> None:
    # The sphere rests 3 mm inside the cup's floor (as a contact solver leaves it): the analysis
    # pushes it straight up until 0.5 mm remain (2.5 mm) and escapes over the wall: m g H.
    scene = make_scene(sphere_at(0.05), [CUP], analyze={"planners": ["incremental"], "runs": 1})
    pose = {"x": 0.02, "y": -0.01, "z": 0.047, "qx": 0, "qy": 0, "qz": 0, "qw": 1}
    pd.DataFrame([pose]).to_csv(tmp_path / "pose.csv", index=False)
    run = replay_poses(scene, tmp_path / "pose.csv", tmp_path / "run")
    frames, _, _ = read_frames(run)
    assert frames["z"].iloc[0] == 0.047 and math.isnan(frames["time"].iloc[0])
    escape = analyze_run(run, jobs=1, time_limit=3.0)
    row = escape.iloc[0]
    assert row.start_shift == pytest.approx(0.0025, abs=1e-5)
    assert row.start_energy == pytest.approx(0.2 * G * 0.0495, abs=1e-6)
    truth = 0.2 * G * (0.20 - 0.0495)  # the centre rises from 0.0495 m to r above the wall top
    assert truth - 0.2 * G * 0.001 - 1e-9 <= row.escape_energy <= 1.05 * truth


def test_static_scene_in_resting_contact_is_simulated_and_analysed(tmp_path) -> None:
    scene = make_scene(sphere_at(0.047), [CUP], simulate={"duration": 0.0},
                       analyze={"planners": ["incremental"], "runs": 1})  # fmt: skip
    run = simulate_scene(scene, tmp_path / "static")
    escape = analyze_run(run, jobs=1, time_limit=2.0)
    assert escape.iloc[0].start_shift == pytest.approx(0.0025, abs=1e-5) and escape.iloc[0].found


def test_link_frame_poses_are_moved_to_the_centre_of_mass(tmp_path) -> None:
    # A body whose centre of mass sits 0.1 m along its link frame's x axis; the recorded link frame
    # is turned 90° about z, so the centre of mass is 0.1 m along world y from it.
    urdf = tmp_path / "offset.urdf"
    urdf.write_text(
        '<robot name="b"><link name="b"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>'
        '<inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
        '<collision><origin xyz="0.1 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>'
        "</link></robot>"
    )
    scene = make_scene({"urdf": str(urdf)}, [])
    s = math.sqrt(0.5)
    pd.DataFrame([{"x": 1.0, "y": 2.0, "z": 3.0, "qx": 0, "qy": 0, "qz": s, "qw": s}]).to_csv(
        tmp_path / "link.csv", index=False
    )
    frames, _, _ = read_frames(replay_poses(scene, tmp_path / "link.csv", tmp_path / "run", origin="link"))
    assert frames[["x", "y", "z"]].iloc[0].tolist() == pytest.approx([1.0, 2.1, 3.0])
    assert frames["energy_total"].iloc[0] == pytest.approx(0.3 * G * 3.0)


@pytest.mark.parametrize(
    ("rows", "needle"),
    [
        ([{"x": 0, "y": 0, "z": 0.1, "qx": 0, "qy": 0, "qz": 0}], "missing column(s) qw"),
        ([{"x": 0, "y": 0, "z": 0.1, "qx": 0, "qy": 0, "qz": 0, "qw": 2}], "qx, qy, qz, qw is not a unit"),
        ([{"x": 0, "y": 0, "z": float("nan"), "qx": 0, "qy": 0, "qz": 0, "qw": 1}], "row 1, column z"),
        ([{"x": 0, "y": 0, "z": 0.1, "qx": 0, "qy": 0, "qz": 0, "qw": 1, "joint_0": 0.1}], "column joint_0"),
    ],
)
def test_bad_poses_are_config_errors(tmp_path, rows, needle) -> None:
    pd.DataFrame(rows).to_csv(tmp_path / "bad.csv", index=False)
    with pytest.raises(ConfigError) as info:
        replay_poses(make_scene(sphere_at(0.1), [CUP]), tmp_path / "bad.csv", tmp_path / "run")
    assert needle in str(info.value) and "bad.csv" in str(info.value)


def test_a_pose_deep_in_an_obstacle_names_its_frame(tmp_path) -> None:
    rows = [{"frame": f, "x": 0, "y": 0, "z": z, "qx": 0, "qy": 0, "qz": 0, "qw": 1}
            for f, z in ((10, 0.3), (11, 0.049), (12, 0.0))]  # fmt: skip
    pd.DataFrame(rows).to_parquet(tmp_path / "poses.parquet")
    with pytest.raises(StartInCollisionError, match=r"frame 12 \(row 3\)"):
        replay_poses(make_scene(sphere_at(0.1), [CUP]), tmp_path / "poses.parquet", tmp_path / "run")


def test_new_frames_remove_the_analysis_of_the_old_ones(tmp_path) -> None:
    scene = make_scene(sphere_at(0.05), [CUP], simulate={"duration": 0.0},
                       analyze={"planners": ["incremental"], "runs": 1})  # fmt: skip
    run = simulate_scene(scene, tmp_path / "run")
    analyze_run(run, jobs=1, time_limit=1.0)
    assert run.escape.is_file() and run.paths.is_file()
    rows = [{"x": 0.02, "y": -0.01, "z": z, "qx": 0, "qy": 0, "qz": 0, "qw": 1} for z in (0.05, 0.3)]
    pd.DataFrame(rows).to_csv(tmp_path / "poses.csv", index=False)
    replay_poses(scene, tmp_path / "poses.csv", run.path)
    assert not run.escape.is_file() and not run.paths.is_file() and not run.convergence.is_file()
    # Frame 0 is unchanged: its stored task is found again; frame 1 (in the air) is new.
    escape = analyze_run(run, jobs=1, time_limit=1.0)
    assert sorted(escape["frame"]) == [0, 1] and escape.set_index("frame").loc[1, "escape_energy"] == 0.0
