"""Resolving recorded starts that sit slightly inside an obstacle."""

from __future__ import annotations

import pytest

from softfix_cli.errors import StartInCollisionError
from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.start import resolve_start
from softfix_cli.physics.world import World


def test_small_penetration_is_resolved_by_the_smallest_move(sphere_in_cup) -> None:
    world = World(sphere_in_cup, tolerance=0.001)
    start = make_configuration([0.0, 0.0, 0.046], [0, 0, 0, 1])  # 4 mm into the floor
    assert world.in_collision(start)
    freed, shift = resolve_start(world, start, max_correction=0.02)
    assert not world.in_collision(freed)
    # Pushed straight up until only half the tolerance (0.5 mm) of penetration is left.
    assert shift == pytest.approx(0.004 - 0.0005, abs=1e-6)
    assert freed[2] == pytest.approx(0.0495, abs=1e-6)
    world.close()


def test_free_start_is_not_moved(sphere_in_cup) -> None:
    world = World(sphere_in_cup, tolerance=0.001)
    start = make_configuration([0.0, 0.0, 0.0495], [0, 0, 0, 1])  # within the tolerance
    freed, shift = resolve_start(world, start, max_correction=0.02)
    assert shift == 0.0 and (freed == start).all()
    world.close()


def test_deep_penetration_is_an_error(sphere_in_cup) -> None:
    world = World(sphere_in_cup, tolerance=0.001)
    start = make_configuration([0.0, 0.0, 0.0], [0, 0, 0, 1])  # 5 cm into the floor
    with pytest.raises(StartInCollisionError, match="max_start_correction"):
        resolve_start(world, start, max_correction=0.02)
    world.close()
