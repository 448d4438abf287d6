"""Headless rendering: TinyRenderer images of a world are real pictures of it."""

from __future__ import annotations

import numpy as np

from softfix_cli.physics.configuration import make_configuration
from softfix_cli.physics.world import World
from softfix_cli.report.render import auto_camera, contact_sheet, gif_bytes, labelled, render
from softfix_cli.scene.specs import CameraSpec
from tests.conftest import make_scene


def test_a_tiny_render_shows_the_object_where_it_is() -> None:
    scene = make_scene(
        {"asset": "sphere", "params": {"radius": 0.05, "mass": 0.2}, "position": [0.0, 0.0, 0.05]},
        [{"asset": "plate", "params": {"width": 0.6}}],
    )
    world = World(scene)
    camera = auto_camera(world, CameraSpec(width=64, height=48, pitch=-60.0))
    assert camera.width == 64 and camera.pitch == -60.0 and camera.yaw == 30.0  # overrides only
    here = render(world, make_configuration([0.0, 0.0, 0.05], [0, 0, 0, 1]), camera)
    assert here.shape == (48, 64, 3) and here.dtype == np.uint8
    assert here.std() > 10  # not blank: background, plate and sphere
    away = render(world, make_configuration([0.0, 0.0, 5.0], [0, 0, 0, 1]), camera)
    changed = np.any(here != away, axis=2)
    # Moving the sphere out of view changes a compact patch near the image centre, not the frame.
    rows, cols = np.nonzero(changed)
    assert 10 < changed.sum() < 0.5 * changed.size
    assert abs(rows.mean() - 24) < 12 and abs(cols.mean() - 32) < 16
    sheet = contact_sheet([labelled(here, "a"), labelled(away, "b")], columns=2)
    assert sheet.shape[1] == 2 * 64 + 6
    assert gif_bytes([here, away], 0.1)[:6] == b"GIF89a"
    world.close()
