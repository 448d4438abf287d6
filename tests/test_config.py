"""Scene config parsing: valid files load, bad ones raise one-line ConfigErrors naming the key."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from softfix_cli.errors import ConfigError
from softfix_cli.scene.config import load_scene, scene_from_dict
from tests.conftest import ROOT


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return path


def test_shipped_configs_load() -> None:
    for path in sorted((ROOT / "configs").glob("*.yaml")):
        scene = load_scene(path)
        assert scene.name == path.stem


def test_round_trip_through_dict() -> None:
    scene = load_scene(ROOT / "configs" / "ring_hook.yaml")
    again = scene_from_dict(scene.to_dict())
    assert again == scene
    staller = replace(scene, analyze=replace(scene.analyze, planner_stall=(("incremental", 1.0),)))
    again = scene_from_dict(staller.to_dict())
    assert again == staller and again.analyze.stall_of("incremental") == 1.0
    assert again.analyze.stall_of("bitstar") == scene.analyze.stall


def test_relative_urdf_resolves_against_the_config_folder() -> None:
    scene = load_scene(ROOT / "configs" / "sphere_cup.yaml")
    assert Path(scene.object.urdf) == ROOT / "scenes" / "sphere_cup" / "sphere.urdf"


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("name: a\nobject: {asset: ring}\nobstacles: [\n", "malformed YAML"),
        ("- just\n- a list\n", "mapping"),
        ("name: a\nobject: {asset: ring}\ncolour: red\n", "unknown key 'colour'"),
        ("name: a\nobject: {asset: ring, mass: 3}\n", "object.mass only applies to a body given as 'mesh'"),
        ("name: a\nobject: {asset: donut}\n", "object.asset"),
        ("name: a\nobject: {asset: ring, params: {radius: 1}}\n", "unknown parameter 'radius'"),
        ("name: a\nobject: {urdf: nowhere.urdf}\n", "file not found"),
        ("name: a\nobject: {asset: ring, orientation: [0, 0, 0, 2]}\n", "unit quaternion"),
        ("name: a\nobject: {asset: ring, position: [0, 0]}\n", "object.position"),
        ("name: a\nobject: {asset: ring}\nanalyze: {planners: [astar]}\n", "unknown planner"),
        ("name: a\nobject: {asset: ring}\nsimulate: {frames: 0}\n", "simulate.frames"),
        ("name: a\nobject: {asset: ring}\nanalyze: {time_limit: -1}\n", "analyze.time_limit"),
        ("object: {asset: ring}\n", "missing required key 'name'"),
        ("name: a b\nobject: {asset: ring}\n", "name"),
    ],
)
def test_bad_configs_raise_config_error(tmp_path: Path, text: str, needle: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    message = str(info.value)
    assert needle in message
    assert str(path) in message
    assert "\n" not in message


def test_missing_file() -> None:
    with pytest.raises(ConfigError, match="not found"):
        load_scene("no/such/scene.yaml")
