"""The files people already have: every URDF that ships with PyBullet, in the role it fits.

A guard, so that no future check silently refuses valid files again. It walks `pybullet_data`:
every URDF that PyBullet loads with a fixed base must be accepted by `softfix simulate` as an
obstacle (under a ball), and every one whose links all have a mass and that has collision
geometry must be accepted as the object (over `plane.urdf`) — unless softfix's object model
cannot represent it, which the file itself shows (a prismatic, spherical or planar joint: the
object is a tree of revolute, continuous and fixed joints; an unexpanded xacro expression in a
joint origin, which PyBullet reads as zeros), and then the refusal is one line naming that.

Files are named as a PyBullet user names them (`urdf: tray/traybox.urdf`): found through the
scene's fallback to `pybullet_data`. Collision meshes are taken as hulls (`collision: {mode:
hull}`, a valid setting) so the walk does not spend minutes decomposing robot meshes; the
decomposition itself is tested in tests/test_meshes.py. Of the 1,000 near-identical
`random_urdfs` objects every 100th is walked.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pybullet as pb
import pybullet_data
import pytest
import yaml
from typer.testing import CliRunner

from softfix_cli.cli import app
from softfix_cli.scene.assets.urdf_values import OBJECT_JOINTS

DATA = Path(pybullet_data.getDataPath())
URDFS = sorted(p for p in DATA.rglob("*.urdf") if "random_urdfs" not in p.parts)
URDFS += sorted(DATA.glob("random_urdfs/*/*.urdf"))[::100]
runner = CliRunner()


def _loaded(path: Path) -> tuple[float | None, bool]:
    """The top (m) of the file's bodies loaded with a fixed base (None if PyBullet does not load
    it), and whether (loaded free) every link has a mass > 0 and some link collision geometry."""
    client = pb.connect(pb.DIRECT)
    try:
        try:
            fixed = pb.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
        except pb.error:
            return None, False
        links = range(-1, pb.getNumJoints(fixed, physicsClientId=client))
        top = max(pb.getAABB(fixed, link, physicsClientId=client)[1][2] for link in links)
        body = pb.loadURDF(str(path), physicsClientId=client)
        links = range(-1, pb.getNumJoints(body, physicsClientId=client))
        masses = [pb.getDynamicsInfo(body, link, physicsClientId=client)[0] for link in links]
        shapes = [pb.getCollisionShapeData(body, link, physicsClientId=client) for link in links]
        return top, all(m > 0 for m in masses) and any(shapes)
    finally:
        pb.disconnect(physicsClientId=client)


def _object_limit(path: Path) -> str | None:
    """What softfix's object model cannot represent in this file, as its message says it."""
    root = ET.fromstring(path.read_text(errors="replace").strip().strip("\x00").strip())
    for joint in root.findall("joint"):
        if joint.get("type") not in OBJECT_JOINTS:
            return f"joint '{joint.get('name')}' is {joint.get('type')}"
    for origin in root.iter("origin"):
        if "$(" in origin.get("xyz", "") + origin.get("rpy", ""):
            return "an unexpanded xacro expression"
    return None


def _simulate(tmp_path: Path, scene: dict) -> str:
    """`softfix simulate` of a static scene; its output, asserting exit 0 or a one-line error."""
    tmp_path.mkdir()
    config = tmp_path / "scene.yaml"
    config.write_text(yaml.safe_dump(scene))
    result = runner.invoke(app, ["simulate", str(config), "--out", str(tmp_path / "run"), "--no-preview"])
    assert "Traceback" not in result.output, result.output
    assert result.exit_code == 0 or result.output.count("softfix: error:") == 1, result.output
    return result.output if result.exit_code else ""


@pytest.mark.parametrize("path", URDFS, ids=[str(p.relative_to(DATA)) for p in URDFS])
def test_every_pybullet_data_urdf_is_accepted_in_its_role(path: Path, tmp_path: Path) -> None:
    top, movable = _loaded(path)
    if top is None:
        pytest.skip("PyBullet itself does not load it (a missing mesh or soft-body file)")
    name = str(path.relative_to(DATA))
    hull = {"mode": "hull"}
    obstacle = {"name": "walk", "object": {"asset": "sphere", "position": [0, 0, top + 1.0]},
                "obstacles": [{"urdf": name, "collision": hull}], "simulate": {"duration": 0}}  # fmt: skip
    assert _simulate(tmp_path / "obstacle", obstacle) == "", f"{name} refused as an obstacle"
    if not movable:
        return
    dropped = {"name": "walk", "object": {"urdf": name, "position": [0, 0, 5], "collision": hull},
               "obstacles": [{"urdf": "plane.urdf"}], "simulate": {"duration": 0}}  # fmt: skip
    error = _simulate(tmp_path / "object", dropped)
    limit = _object_limit(path)
    if limit is None:
        assert error == "", f"{name} refused as the object"
    else:
        assert limit in error, (limit, error)
