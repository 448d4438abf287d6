"""Scripted obstacles: the gripper's motion is recorded per frame and restored in analysis."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from softfix_cli.errors import ConfigError
from softfix_cli.physics.motion import scripted_angles
from softfix_cli.physics.world import World
from softfix_cli.runs.rundir import read_frames
from softfix_cli.runs.tasks import AnalyzeSettings, frame_inputs, frame_problem
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.specs import SimulateSpec
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import ROOT


@pytest.fixture(scope="module")
def gripper_run(tmp_path_factory):
    scene = load_scene(ROOT / "configs" / "starfish_gripper.yaml")
    scene = replace(scene, simulate=SimulateSpec(duration=2.2, frames=5))
    return simulate_scene(scene, tmp_path_factory.mktemp("g") / "run")


def test_scripted_angles_interpolate_and_hold() -> None:
    start = np.zeros(2)
    keys = [(1.0, np.array([1.0, 2.0])), (3.0, np.array([3.0, 2.0]))]
    assert np.allclose(scripted_angles(start, keys, 0.5), [0.5, 1.0])
    assert np.allclose(scripted_angles(start, keys, 2.0), [2.0, 2.0])
    assert np.allclose(scripted_angles(start, keys, 9.0), [3.0, 2.0])


def test_obstacle_configurations_round_trip(gripper_run) -> None:
    frames, scene, _ = read_frames(gripper_run)
    assert {"obstacle_0_x", "obstacle_0_qw", "obstacle_0_joint_8"} <= set(frames.columns)
    # The fingers closed as scripted: C1 goes from -1.55 to 0 rad and A2 from 0 to 1.571 rad
    # (position control lags a hair).
    assert frames["obstacle_0_joint_6"].iloc[0] == -1.55
    assert frames["obstacle_0_joint_6"].iloc[-1] == pytest.approx(0.0, abs=0.01)
    assert frames["obstacle_0_joint_1"].iloc[-1] == pytest.approx(1.571, abs=0.01)
    inputs = frame_inputs(frames, scene)
    settings = AnalyzeSettings.from_scene(scene)
    for frame in inputs.values():
        world, _ = frame_problem(scene, frame, settings)
        for placed, recorded in zip(world.obstacle_configurations(), frame.obstacles):
            assert np.allclose(placed, recorded, atol=1e-12)


def test_open_gripper_frame_escapes_for_free_and_closed_one_does_not(gripper_run) -> None:
    escape = analyze_run(gripper_run, frames="0,last", jobs=2, runs=1, time_limit=2.0)
    assert (escape.loc[escape["frame"] == 0, "escape_energy"] == 0.0).all()
    closed = escape[escape["frame"] == escape["frame"].max()]
    # Enclosed: no finite number is reported; the searched budget is.
    assert (~closed["found"]).all() and np.isinf(closed["escape_energy"]).all()
    assert (closed["time_used"] >= 2.0).all()


def test_motion_keyframes_are_validated(tmp_path) -> None:
    base = "name: a\nobject: {asset: sphere, position: [0, 0, 0.5]}\nobstacles:\n  - asset: gripper\n"
    bad_time = base + "    motion: [{time: 1.0, joints: 0}, {time: 0.5, joints: 0}]\n"
    path = tmp_path / "s.yaml"
    path.write_text(bad_time)
    with pytest.raises(ConfigError, match="keyframe times must increase"):
        load_scene(path)
    path.write_text(base + "    joints: [0.1, 0.2]\n")
    with pytest.raises(ConfigError, match="2 values given, obstacle 0 has 9 movable joints"):
        World(load_scene(path))


def test_kicks_with_the_fingers_held_or_following_their_script(gripper_run) -> None:
    """`perturb --obstacles hold` keeps the fingers where the frame recorded them; `script` lets
    them go on closing (frame 1 at 0.55 s; 0.2 s later the script has them further in)."""
    from softfix_cli.perturb.trial import PerturbSettings, Trial, simulate_trial
    from softfix_cli.physics.motion import scene_scripts

    frames, scene, _ = read_frames(gripper_run)
    frame = frame_inputs(frames, scene)[1]
    t_frame = float(frames["time"].iloc[1])
    settings = AnalyzeSettings.from_scene(scene)
    trial = Trial(1, 0, 0.001, float("nan"), 0, 5, -float("inf"))
    moved = {}
    for mode in ("hold", "script"):
        world, problem = frame_problem(scene, frame, settings)
        simulate_trial(problem, frame, t_frame, trial, PerturbSettings(obstacles=mode, duration=0.2), 0.0)
        moved[mode] = world.obstacle_configurations()[0][7:] - frame.obstacles[0][7:]
    assert np.max(np.abs(moved["hold"])) < 0.01
    world = World(scene)
    script = scene_scripts(world, scene)[0]
    world.close()
    expected = scripted_angles(script.start, script.keys, t_frame + 0.2) - frame.obstacles[0][7:]
    assert np.max(np.abs(moved["script"])) > 0.05
    assert np.allclose(moved["script"], expected, atol=0.05)


def test_the_closed_grip_holds_against_every_kick(gripper_run) -> None:
    from softfix_cli.perturb.perturb import perturb_run

    result = perturb_run(gripper_run, frames="last", energies=[0.05, 0.5], trials=3, jobs=2)
    assert not result.trials["escaped"].any()
    assert result.check["verdict"].tolist() == ["no escape"]
