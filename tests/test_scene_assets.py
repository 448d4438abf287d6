"""The procedural assets of the issue-35 scenes that are not bands' (the snap lock's clip and
rail, the hand): each loads in PyBullet and has the geometry its parameters say, and every new
config loads and simulates."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet as pb
import pytest

from softfix_cli.runs.rundir import read_frames
from softfix_cli.scene.assets import asset_urdf
from softfix_cli.scene.config import load_scene
from softfix_cli.stages.simulate import simulate_scene
from tests.conftest import ROOT

SCENES = ["snap_lock", "cube_two_grippers", "starfish_hand_bowl"]


@pytest.fixture
def client() -> Iterator[int]:
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


def load(client: int, name: str, params: dict[str, float], fixed: bool = True) -> int:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"{name}.urdf"
        path.write_text(asset_urdf(name, params))
        body = pb.loadURDF(str(path), useFixedBase=fixed, physicsClientId=client)
    for link in range(-1, pb.getNumJoints(body, physicsClientId=client)):
        pb.changeDynamics(body, link, collisionMargin=0.0, physicsClientId=client)
    return int(body)


def sphere_probe(client: int, radius: float, position: tuple[float, float, float]) -> int:
    shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=radius, physicsClientId=client)
    return int(pb.createMultiBody(0, shape, basePosition=position, physicsClientId=client))


def distance(client: int, a: int, b: int, link_a: int | None = None) -> float:
    kwargs = {} if link_a is None else {"linkIndexA": link_a}
    return min(c[8] for c in pb.getClosestPoints(a, b, 1.0, physicsClientId=client, **kwargs))


def test_the_clip_is_an_inverted_u_whose_nubs_narrow_its_mouth(client: int) -> None:
    params = {"half_span": 0.0135, "leg_length": 0.025, "radius": 0.003, "nub_radius": 0.003,
              "nub_reach": 0.006, "mass": 0.02, "open_limit": 1.0, "close_limit": 0.1}  # fmt: skip
    body = load(client, "clip", params, fixed=False)
    assert pb.getNumJoints(body, physicsClientId=client) == 2
    masses = [pb.getDynamicsInfo(body, k, physicsClientId=client)[0] for k in (-1, 0, 1)]
    assert sum(masses) == pytest.approx(0.02)
    for joint in (0, 1):
        info = pb.getJointInfo(body, joint, physicsClientId=client)
        assert (info[8], info[9]) == pytest.approx((-0.1, 1.0))
    pb.resetBasePositionAndOrientation(body, (0, 0, 0), (0, 0, 0, 1), physicsClientId=client)
    # The legs hang at x = ±0.0135 m (radius 3 mm): a bar of radius 0.01 m between them, touching the
    # clip's own bar (radius 3 mm) from below, is 0.5 mm clear of them.
    bar = sphere_probe(client, 0.01, (0.0, 0.0, -0.013))
    assert distance(client, body, bar, -1) == pytest.approx(0.0, abs=1e-9)
    for leg in (0, 1):
        assert distance(client, body, bar, leg) == pytest.approx(0.0005, abs=1e-7)
    # The mouth: the nubs' centres are 0.0135 − 0.006 = 0.0075 m from the middle, 0.025 m down;
    # a ball of 4 mm there is 0.0075 − 0.003 − 0.004 = 0.5 mm from each nub.
    pb.resetBasePositionAndOrientation(bar, (0, 0, 10), (0, 0, 0, 1), physicsClientId=client)
    mouth = sphere_probe(client, 0.004, (0.0, 0.0, -0.025))
    for leg in (0, 1):
        assert distance(client, body, mouth, leg) == pytest.approx(0.0005, abs=1e-7)
    # Opened by θ* = 0.2160960 rad, each nub's centre is 0.013 m out (a − d cos θ + L sin θ) at
    # z = −L cos θ − d sin θ: a 0.01 m bar level with the nubs touches both.
    theta = 0.2160960
    pb.resetBasePositionAndOrientation(mouth, (0, 0, 10), (0, 0, 0, 1), physicsClientId=client)
    z = -0.025 * math.cos(theta) - 0.006 * math.sin(theta)
    pb.resetBasePositionAndOrientation(bar, (0, 0, z), (0, 0, 0, 1), physicsClientId=client)
    for leg in (0, 1):
        pb.resetJointState(body, leg, theta, physicsClientId=client)
    for leg in (0, 1):
        assert distance(client, body, bar, leg) == pytest.approx(0.0, abs=1e-6)


def test_the_rail_is_a_bar_between_two_posts_on_a_plate(client: int) -> None:
    body = load(client, "rail", {})
    low, high = pb.getAABB(body, -1, physicsClientId=client)
    assert low == pytest.approx((-0.15, -0.15, -0.02), abs=1e-9)
    assert high == pytest.approx((0.15, 0.15, 0.17), abs=1e-9)  # the posts' rounded tops: 0.15 + 0.02
    # The bar: radius 0.01 m at z = 0.15 m, along y.
    for y in (-0.03, 0.0, 0.03):
        probe = sphere_probe(client, 0.005, (0.0, y, 0.15 + 0.01 + 0.005 + 0.002))
        assert distance(client, probe, body) == pytest.approx(0.002, abs=1e-9)


def test_the_hand_has_its_fingers_and_thumb_where_its_params_say(client: int) -> None:
    body = load(client, "hand", {})
    names = [pb.getJointInfo(body, j, physicsClientId=client)[1].decode() for j in range(14)]
    assert pb.getNumJoints(body, physicsClientId=client) == 14
    assert names[:3] == ["joint_11", "joint_12", "joint_13"] and names[-2:] == ["joint_t1", "joint_t2"]
    low, high = pb.getAABB(body, -1, physicsClientId=client)  # the palm
    assert low == pytest.approx((-0.06, -0.08, -0.02), abs=1e-9) and high == pytest.approx((0.06, 0.08, 0.0))
    # Upright, the fingers' first phalanges stand at x = 0.06 − 0.007, centred on y = ±0.0225,
    # ±0.0675 (16 mm wide): a ball of radius 0.0145 m between the middle two just touches both.
    gap = sphere_probe(client, 0.0145, (0.053, 0.0, 0.02))
    first = [3 * k for k in range(4)]
    assert [distance(client, body, gap, j) for j in first[1:3]] == pytest.approx([0.0, 0.0], abs=1e-9)
    assert distance(client, body, gap, first[0]) == pytest.approx(0.0675 - 0.008 - 0.0145, abs=1e-9)
    # Curled by 1.6 rad at its first joint, finger 2 lies over the palm, reaching 0.04 m in from x = 0.053.
    pb.resetJointState(body, 3, 1.6, physicsClientId=client)
    low, high = pb.getAABB(body, 3, physicsClientId=client)
    assert low[0] == pytest.approx(0.053 - 0.04, abs=0.002) and high[2] < 0.01


@pytest.mark.parametrize("name", SCENES)
def test_a_new_scene_loads_and_simulates(name: str, tmp_path: Path) -> None:
    scene = load_scene(ROOT / "configs" / f"{name}.yaml")
    short = replace(
        scene, simulate=replace(scene.simulate, duration=min(scene.simulate.duration, 0.25), frames=2)
    )
    frames, _, _ = read_frames(simulate_scene(short, tmp_path / name))
    assert len(frames) == 2 and np.isfinite(frames["energy_total"]).all()
    if name == "snap_lock":  # caught: the clip hangs where it was snapped on, its legs closed
        assert frames["z"].iloc[-1] == pytest.approx(scene.object.position[2], abs=0.002)
        assert np.abs(frames[["joint_0", "joint_1"]].to_numpy()).max() < 0.05


def test_a_hook_without_a_barb_is_accepted_and_has_no_barb() -> None:
    """`barb_length: 0` means no barb, as the hook's docstring says: accepted by the parameter
    check (other lengths of the hook still must be > 0), and the URDF has one collision capsule fewer."""
    from softfix_cli.scene.assets import check_params

    check_params("hook", {"barb_length": 0.0})
    with pytest.raises(ValueError, match="tip_length = 0.0: must be > 0"):
        check_params("hook", {"tip_length": 0.0})
    barbed, bare = asset_urdf("hook", {}), asset_urdf("hook", {"barb_length": 0.0})
    assert bare.count("<collision") == barbed.count("<collision") - 1
