"""Shared helpers: small scenes built from the built-in assets."""

from __future__ import annotations

from pathlib import Path

import pytest

from softfix_cli.config import Scene, scene_from_dict

ROOT = Path(__file__).resolve().parent.parent


def make_scene(obj: dict, obstacles: list[dict], **extra) -> Scene:
    """A Scene from an object dict and obstacle dicts (keys as in the YAML format)."""
    return scene_from_dict({"name": "test", "object": obj, "obstacles": obstacles, **extra})


@pytest.fixture
def sphere_in_cup() -> Scene:
    """Sphere r = 0.05 m, m = 0.2 kg on the floor of a cup with 0.15 m walls: escape = m g H."""
    return make_scene(
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.05]},
        [{"asset": "cup", "params": {"inner_width": 0.3, "wall_height": 0.15}}],
    )


@pytest.fixture(autouse=True, scope="session")
def _private_decomposition_cache(tmp_path_factory) -> None:
    """Mesh decompositions go to a fresh cache per test session (never the user's): every session
    decomposes its meshes itself."""
    import os

    os.environ["SOFTFIX_CACHE"] = str(tmp_path_factory.mktemp("softfix-cache"))


MESHES = ROOT / "scenes" / "meshes"
