"""Shared helpers: small scenes built from the built-in assets."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from softfix_cli.scene.config import scene_from_dict
from softfix_cli.scene.specs import Scene

ROOT = Path(__file__).resolve().parent.parent

# Property-based tests: `make test` runs a fixed, derandomized set of examples (the same every
# run, so a red CI is reproducible); `make fuzz` runs many fresh random ones and prints how to
# reproduce a failure.
settings.register_profile(
    "default", max_examples=150, derandomize=True, database=None, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)  # fmt: skip
settings.register_profile(
    "fuzz", max_examples=5000, derandomize=False, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)  # fmt: skip
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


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
    os.environ["SOFTFIX_CACHE"] = str(tmp_path_factory.mktemp("softfix-cache"))


MESHES = ROOT / "scenes" / "meshes"


@pytest.fixture(scope="module")
def wall_world():
    """The two-link chain and the thin wall of `tests.wall_scene`, loaded."""
    from tests.wall_scene import make_wall_world

    world = make_wall_world()
    yield world
    world.close()


def sphere_cup_sampler(seed: int):
    """The validation sphere-in-cup scene (r = 0.05 m, m = 0.2 kg) loaded: (world, its escape
    problem, an informed sampler seeded `seed`). The world is left open for the test's process."""
    from softfix_cli.physics.world import World
    from softfix_cli.planning.problem import build_problem
    from softfix_cli.planning.sampler import InformedSampler
    from softfix_cli.scene.config import load_scene

    world = World(load_scene(ROOT / "scenes" / "validation" / "sphere_cup.yaml"))
    problem = build_problem(world, world.start_configuration())
    return world, problem, InformedSampler(problem, np.random.default_rng(seed))
