"""`World.in_collision`'s shortcuts give the answers of the full PyBullet query.

The check skips an obstacle whose bounding box is beyond the object's reach from its base and
places the object from plain floats; the slow path here asks PyBullet about every link of the
object against every obstacle, one link at a time, and places the object from NumPy arrays.
"""

from __future__ import annotations

import numpy as np
import pytest

from softfix_cli.physics.bullet import pb
from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.scene.config import load_scene
from tests.conftest import ROOT, make_scene


def slow_in_collision(world: World, config: np.ndarray) -> bool:
    """Every link of the object against every obstacle (and the checked self pairs), each pair's
    true distance (reported + margins) compared with −tolerance."""
    c, body = world.client, world.body
    pb.resetBasePositionAndOrientation(body, config[0:3], config[3:7], physicsClientId=c)
    for joint, angle in zip(world.dof_joints, config[7:]):
        pb.resetJointState(body, joint, angle, physicsClientId=c)
    links = range(-1, pb.getNumJoints(body, physicsClientId=c))
    distances = [world._distance(p, o) for o in world.obstacles for link in links
                 for p in pb.getClosestPoints(body, o, 0.0, link, physicsClientId=c)]  # fmt: skip
    distances += [world._distance(p, body) for a, b in world.self_pairs
                  for p in pb.getClosestPoints(body, body, 0.0, a, b, physicsClientId=c)]  # fmt: skip
    return min(distances, default=np.inf) < -world.tolerance


def fish_configs(world: World, n: int, centre: np.ndarray, spread: float, seed: int) -> np.ndarray:
    """n fish configurations: base within `spread` (m) of `centre`, any orientation and joints."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    pos = centre + rng.uniform(-spread, spread, (n, 3))
    joints = rng.uniform(world.chain.lower, world.chain.upper, (n, world.chain.dof_count))
    return np.concatenate([pos, q, joints], axis=1)


@pytest.fixture(scope="module")
def fish_world():
    world = World(load_scene(ROOT / "configs" / "fish_bowl.yaml"))
    yield world
    world.close()


def test_fish_checks_agree_with_the_full_query_far_and_in_contact(fish_world: World) -> None:
    world = fish_world
    far = fish_configs(world, 600, np.array([0.0, 0.0, 0.06]), 0.6, seed=1)
    # In the bowl: the base within 3 cm of a point 3 cm above the bottom (most touch it).
    near = fish_configs(world, 600, np.array([0.0, 0.0, 0.03]), 0.03, seed=2)
    configs = np.concatenate([far, near])
    fast = [world.in_collision(q) for q in configs]
    slow = [slow_in_collision(world, q) for q in configs]
    assert fast == slow
    # Both kinds of answer occur, and the skip is exercised: some bases beyond the reach of the box.
    assert 50 < sum(fast) < len(fast) - 50
    lo, hi = (np.asarray(v) for v in pb.getAABB(world.obstacles[0], physicsClientId=world.client))
    gap = np.linalg.norm(np.maximum(np.maximum(lo - configs[:, :3], configs[:, :3] - hi), 0.0), axis=1)
    assert np.sum(gap > world.reach().base) > 100


def test_a_moved_obstacle_is_checked_where_it_is_now(fish_world: World) -> None:
    # The bowl's box is read at every check: move the bowl under a fish far above it.
    world, c = fish_world, fish_world.client
    fish = make_configuration([0.0, 0.0, 2.0], [0, 0, 0, 1], np.zeros(world.chain.dof_count))
    bowl = world.obstacles[0]
    home = pb.getBasePositionAndOrientation(bowl, physicsClientId=c)
    assert not world.in_collision(fish)
    try:
        pb.resetBasePositionAndOrientation(bowl, [0.0, 0.0, 1.99], home[1], physicsClientId=c)
        assert world.in_collision(fish) and slow_in_collision(world, fish)
    finally:
        pb.resetBasePositionAndOrientation(bowl, home[0], home[1], physicsClientId=c)
    assert not world.in_collision(fish)


def test_self_pairs_and_several_obstacles_agree_with_the_full_query() -> None:
    # A curling chain (self pairs) over a floor box, with a far single-link obstacle too.
    floor = {
        "asset": "box",
        "params": {"size_x": 0.6, "size_y": 0.6, "size_z": 0.02},
        "position": [0, 0, -0.03],
    }
    far = {"asset": "box", "params": {"size_x": 0.1, "size_y": 0.1, "size_z": 0.1}, "position": [3.0, 0, 0]}
    chain = {"links": 6, "link_length": 0.05, "radius": 0.01, "joint_limit": 2.0}
    scene = make_scene({"asset": "chain", "params": chain}, [floor, far])
    world = World(scene)
    assert world.self_pairs
    configs = fish_configs(world, 400, np.array([0.0, 0.0, 0.05]), 0.15, seed=3)
    fast = [world.in_collision(q) for q in configs]
    assert fast == [slow_in_collision(world, q) for q in configs]
    assert 20 < sum(fast) < len(fast) - 20
    world.close()
