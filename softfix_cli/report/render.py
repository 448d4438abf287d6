"""Headless pictures of a world: PyBullet's TinyRenderer in DIRECT mode (no display, no GPU).

`auto_camera(world)` frames the obstacles and the object from their bounds (a scene's `camera:`
section overrides any field); `render(world, config, camera)` draws the object at a
configuration; `labelled`, `side_by_side`, `contact_sheet` and `write_gif` compose images with
Pillow. Images are (height, width, 3) uint8 arrays.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from PIL import Image, ImageDraw

from ..physics.band_world import BandWorld
from ..physics.bullet import pb
from ..physics.world import World
from ..scene.specs import CameraSpec

WIDTH, HEIGHT = 400, 300


@dataclass(frozen=True)
class Camera:
    """An orbit camera: looks at `target` (m) from `distance` (m) at `yaw`/`pitch` (degrees),
    with a vertical field of view `fov` (degrees), rendering `width` × `height` pixels."""

    target: tuple[float, float, float]
    distance: float
    yaw: float = 30.0
    pitch: float = -25.0
    fov: float = 45.0
    width: int = WIDTH
    height: int = HEIGHT


def auto_camera(
    world: World | BandWorld, spec: CameraSpec | None = None, configs: np.ndarray | None = None
) -> Camera:
    """A camera that sees the obstacles and the object at its start and at each of `configs`
    (K, d): of a band all its control points, of another object its base position; `spec`'s
    fields override."""
    start = np.atleast_2d(world.start_configuration())
    if configs is not None and len(configs):
        start = np.concatenate([start, np.asarray(configs, dtype=float)])
    places = start.reshape(-1, 3) if isinstance(world, BandWorld) else start[:, :3]
    reach = world.object_radius()
    lo, hi = places.min(axis=0) - reach, places.max(axis=0) + reach
    if world.obstacles:
        obstacles_lo, obstacles_hi = world.obstacle_aabb()
        lo, hi = np.minimum(lo, obstacles_lo), np.maximum(hi, obstacles_hi)
    middle = 0.5 * (lo + hi)
    camera = Camera(target=(float(middle[0]), float(middle[1]), float(middle[2])), distance=1.0)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    camera = replace(camera, distance=max(radius / math.sin(math.radians(camera.fov / 2)), 1e-3))
    if spec is not None:
        given = {k: v for k, v in spec.__dict__.items() if v is not None}
        if "target" in given:
            given["target"] = tuple(float(v) for v in given["target"])
        camera = replace(camera, **given)
    return camera


def render(world: World | BandWorld, config: np.ndarray | None, camera: Camera) -> np.ndarray:
    """An RGB image of the world with the object at `config` (None: where it is; a band is drawn
    as a tube, `BandWorld.show_tube`)."""
    if config is not None:
        world.set_configuration(config)
    client = world.client
    view = pb.computeViewMatrixFromYawPitchRoll(
        list(camera.target), camera.distance, camera.yaw, camera.pitch, 0.0, 2, physicsClientId=client
    )
    near = max(camera.distance * 0.01, 1e-3)
    proj = pb.computeProjectionMatrixFOV(
        camera.fov, camera.width / camera.height, near, camera.distance * 10, physicsClientId=client
    )
    _, _, rgba, _, _ = pb.getCameraImage(
        camera.width, camera.height, view, proj,
        lightDirection=[0.4, -0.6, 1.0], shadow=0, renderer=pb.ER_TINY_RENDERER, physicsClientId=client,
    )  # fmt: skip
    return np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)[..., :3].copy()


def labelled(image: np.ndarray, text: str) -> np.ndarray:
    """The image with a caption strip (one or more lines) at its top."""
    lines = text.split("\n")
    strip = 14 * len(lines) + 6
    canvas = Image.new("RGB", (image.shape[1], image.shape[0] + strip), "white")
    canvas.paste(Image.fromarray(image), (0, strip))
    draw = ImageDraw.Draw(canvas)
    for k, line in enumerate(lines):
        draw.text((6, 3 + 14 * k), line, fill=(20, 20, 20))
    return np.asarray(canvas)


def side_by_side(images: Sequence[np.ndarray], gap: int = 6) -> np.ndarray:
    """Images in one row (padded to the tallest), separated by `gap` white pixels."""
    height = max(i.shape[0] for i in images)
    width = sum(i.shape[1] for i in images) + gap * (len(images) - 1)
    canvas = Image.new("RGB", (width, height), "white")
    x = 0
    for image in images:
        canvas.paste(Image.fromarray(image), (x, 0))
        x += image.shape[1] + gap
    return np.asarray(canvas)


def contact_sheet(images: Sequence[np.ndarray], columns: int = 3, gap: int = 6) -> np.ndarray:
    """Images on a grid, `columns` per row."""
    rows = [side_by_side(images[k : k + columns], gap) for k in range(0, len(images), columns)]
    width = max(r.shape[1] for r in rows)
    canvas = Image.new("RGB", (width, sum(r.shape[0] for r in rows) + gap * (len(rows) - 1)), "white")
    y = 0
    for row in rows:
        canvas.paste(Image.fromarray(row), (0, y))
        y += row.shape[0] + gap
    return np.asarray(canvas)


def png_bytes(image: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def gif_bytes(images: Sequence[np.ndarray], seconds_per_frame: float) -> bytes:
    """An animated GIF (looping) of the images."""
    frames = [Image.fromarray(i).convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for i in images]
    buffer = io.BytesIO()
    frames[0].save(
        buffer, format="GIF", save_all=True, append_images=frames[1:],
        duration=max(int(1000 * seconds_per_frame), 20), loop=0, optimize=True,
    )  # fmt: skip
    return buffer.getvalue()


def evenly(n: int, k: int) -> list[int]:
    """At most k indices spread evenly over range(n), first and last included."""
    if n <= k:
        return list(range(n))
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)})
