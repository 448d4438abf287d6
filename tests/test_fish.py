"""The articulated fish falling into the bowl: physics, self-collision and the escape curve."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.kinematics import link_com_positions
from softfix_cli.physics.world import World
from softfix_cli.runs.rundir import read_frames
from softfix_cli.scene.config import load_scene
from softfix_cli.scene.frames import frame_configurations
from softfix_cli.stages.analyze import analyze_run
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import ROOT, make_scene


@pytest.fixture(scope="module")
def fish_run(tmp_path_factory):
    return simulate_scene(
        load_scene(ROOT / "configs" / "fish_bowl.yaml"), tmp_path_factory.mktemp("f") / "run"
    )


def test_fish_lands_in_the_bowl_without_penetrating_it(fish_run) -> None:
    frames, scene, _ = read_frames(fish_run)
    configs = frame_configurations(frames)
    assert configs.shape[1] == 7 + 11
    world = World(scene, tolerance=0.0)
    deepest = max(
        max((c.depth for c in world.penetrations(q, include_self=True)), default=0.0) for q in configs
    )
    assert deepest < 0.001  # m: less than the analysis' collision tolerance
    # Joint limits ±0.5 rad hold (PyBullet's limits are soft by a hair).
    assert np.abs(configs[:, 7:]).max() <= 0.5 + 0.005
    # At the end every link's centre is inside the bowl: within the rim's radius and below it.
    bowl = scene.obstacles[0].params
    rim = bowl["radius"] * math.sin(math.acos(1 - bowl["depth"] / bowl["radius"]))
    coms = link_com_positions(world.chain, configs[-1])[0]
    assert np.all(np.hypot(coms[:, 0], coms[:, 1]) < rim)
    assert np.all(coms[:, 2] < bowl["depth"]) and np.all(coms[:, 2] > 0)
    # It came to rest bent by the bowl: elastic energy > 0, and springs pull toward straight.
    assert frames["energy_elastic"].iloc[-1] > 0
    world.close()


def test_fish_joint_limits_rule_out_self_contact() -> None:
    world = World(load_scene(ROOT / "configs" / "fish_bowl.yaml"))
    assert world.self_pairs == []
    world.close()


def test_self_collision_counts_once_the_joint_limits_allow_it() -> None:
    # Six 5 cm links that may bend 2 rad each can curl onto themselves.
    scene = make_scene({"asset": "chain", "params": {"links": 6, "link_length": 0.05, "radius": 0.01,
                                                      "joint_limit": 2.0}}, [])  # fmt: skip
    world = World(scene)
    assert world.self_pairs
    straight = make_configuration([0, 0, 0], [0, 0, 0, 1], np.zeros(5))
    curled = make_configuration([0, 0, 0], [0, 0, 0, 1], np.full(5, 1.3))
    assert not world.in_collision(straight)
    assert world.in_collision(curled)
    assert any(c.obstacle == "itself" for c in world.penetrations(curled, include_self=True))
    world.close()


def test_escape_energy_is_zero_in_the_air_and_positive_in_the_bowl(fish_run) -> None:
    escape = analyze_run(fish_run, frames="0,last", jobs=2, runs=1, time_limit=3.0)
    first = escape[escape["frame"] == 0]
    assert (first["escape_energy"] == 0.0).all()  # above the bowl: slide sideways, fall
    last = escape[(escape["frame"] == escape["frame"].max()) & (escape["planner"] == "incremental")]
    assert (last["escape_energy"] > 0.02).all()  # in the bowl it must be lifted over the rim
    assert (last["probe_energy"] > 0).all()  # no free sideways slide
