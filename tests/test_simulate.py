"""The drop simulation and the frames table it writes."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from softfix_cli.errors import StartInCollisionError
from softfix_cli.runs.rundir import read_frames
from softfix_cli.scene.frames import frame_configurations, select_frames
from softfix_cli.scene.specs import SimulateSpec
from softfix_cli.stages.simulate import frame_steps, simulate_scene
from tests.conftest import make_scene

G = 9.81


def test_sphere_dropped_into_cup_comes_to_rest_on_the_floor(sphere_in_cup, tmp_path) -> None:
    scene = replace(sphere_in_cup, simulate=SimulateSpec(duration=1.5, frames=16))
    scene = replace(scene, object=replace(scene.object, position=(0.02, -0.03, 0.4)))
    run = simulate_scene(scene, tmp_path / "run")
    frames, stored, _ = read_frames(run)
    assert stored == scene.with_tolerance(0.001)  # (the automatic tolerance, stored)
    assert list(frames["frame"]) == list(range(16))
    assert frames["time"].iloc[-1] == pytest.approx(1.5, abs=1 / 240)
    # At rest the centre is one radius (0.05 m) above the floor's top (z = 0).
    assert frames["z"].iloc[-1] == pytest.approx(0.05, abs=1e-3)
    # Energies are m g z of the recorded base height, and there is no elastic part.
    assert np.allclose(frames["energy_gravitational"], 0.2 * G * frames["z"], rtol=1e-12)
    assert np.all(frames["energy_elastic"] == 0.0)
    assert np.allclose(frames["energy_total"], frames["energy_gravitational"])


def test_zero_duration_records_the_start_only(sphere_in_cup, tmp_path) -> None:
    scene = replace(sphere_in_cup, simulate=SimulateSpec(duration=0.0, frames=50))
    frames, _, _ = read_frames(simulate_scene(scene, tmp_path / "run"))
    assert len(frames) == 1
    assert np.allclose(frame_configurations(frames)[0], [0, 0, 0.05, 0, 0, 0, 1])


def test_start_in_collision_is_refused(tmp_path) -> None:
    scene = make_scene({"asset": "sphere", "position": [0, 0, 0.0]}, [{"asset": "cup"}])
    with pytest.raises(StartInCollisionError, match="cup"):
        simulate_scene(scene, tmp_path / "run")


def test_springs_act_in_simulation(tmp_path) -> None:
    # A chain bent at its joints and let go in zero gravity: the springs straighten it and the
    # damping settles it near α = 0.
    scene = make_scene(
        {"asset": "chain", "params": {"links": 3}, "joints": [0.4, -0.3], "stiffness": 0.05},
        [], gravity=0.0, simulate={"duration": 3.0, "frames": 4, "joint_damping": 0.002},
    )  # fmt: skip
    frames, _, _ = read_frames(simulate_scene(scene, tmp_path / "run"))
    assert frames["energy_elastic"].iloc[0] == pytest.approx(0.5 * 0.05 * (0.4**2 + 0.3**2))
    assert frames["energy_elastic"].iloc[-1] < 0.05 * frames["energy_elastic"].iloc[0]


def test_frame_steps_are_even() -> None:
    assert list(frame_steps(1.0, 5, 0.01)) == [0, 25, 50, 75, 100]
    assert list(frame_steps(0.0, 5, 0.01)) == [0]


@pytest.mark.parametrize(
    ("spec", "expected"),
    [(None, [0, 1, 2, 3, 4, 5]), ("all", [0, 1, 2, 3, 4, 5]), ("3", [3]), ("0,5,2", [0, 2, 5]),
     ("1-3", [1, 2, 3]), ("last", [5]), ("4-9,0", [0, 4, 5])],
)  # fmt: skip
def test_select_frames(spec, expected) -> None:
    assert select_frames(spec, list(range(6))) == expected


@pytest.mark.parametrize("spec", ["7", "a", "3-1", "8-9", "1,,2"])
def test_select_frames_rejects(spec) -> None:
    with pytest.raises(ValueError):
        select_frames(spec, list(range(6)))
