"""What one collision check of a band costs (`physics.band_world`), in µs per call.

A closed band of N = 3, 6, 9 control points, a regular polygon whose sides pass 1 mm outside an
obstacle (every segment near it: the dismissal by bounding boxes skips nothing), against a
primitive (a ball of radius 0.05 m) and a mesh (scenes/meshes/round_cup.obj, decomposed into
convex pieces, the band round its outer wall at mid height). States: the start jittered by 1 mm
per coordinate (seeded), so some collide and some are free. Timed: `in_collision` on the free
ones (no early exit: its full cost), `in_collision` on all, `clearance(x, 1 cm)`, and
`in_collision` of the band moved 1 m away (every segment dismissed by its box), and for
comparison the free and the far states' `in_collision` with the dismissal switched off (every obstacle's box
infinite). Each figure is this process's CPU time (`time.process_time`: other processes on the
shared machine do not count, though they still slow it through its caches) per call, the least
of 5 repeats of 2,000 calls. Run: `python benchmarks/band_checks.py`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from softfix_cli.physics.band_world import BandWorld
from softfix_cli.scene.config import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
RADIUS = 0.002  # m, the band's
CALLS, REPEATS = 2000, 5


def polygon(n: int, inradius: float, z: float) -> list[list[float]]:
    """A regular n-gon in the plane at height z (m) whose sides are `inradius` m from the z axis."""
    circumradius = inradius / math.cos(math.pi / n)
    return [[circumradius * math.cos(2 * math.pi * i / n), circumradius * math.sin(2 * math.pi * i / n), z]
            for i in range(n)]  # fmt: skip


def band_world(n: int, obstacle: str) -> BandWorld:
    """The benchmark's band of n points round a ball ('primitive') or the round cup ('mesh')."""
    if obstacle == "primitive":
        spec, inradius, z = {"asset": "sphere", "params": {"radius": 0.05}}, 0.05, 0.0
    else:
        spec, inradius, z = {"mesh": str(ROOT / "scenes" / "meshes" / "round_cup.obj")}, 0.17, 0.075
    points = polygon(n, inradius + RADIUS + 0.001, z)
    side = math.dist(points[0], points[1])
    band = {"band": {"points": points, "radius": RADIUS, "rest_length": side}}
    return BandWorld(scene_from_dict({"name": "bench", "object": band, "obstacles": [spec]}))


def per_call(check: Callable[[np.ndarray], object], states: list[np.ndarray]) -> float:
    """The least over `REPEATS` of the mean CPU µs per call of `check` over `CALLS` calls."""
    times = []
    for _ in range(REPEATS):
        start = time.process_time()
        for i in range(CALLS):
            check(states[i % len(states)])
        times.append(1e6 * (time.process_time() - start) / CALLS)
    return min(times)


def measure(world: BandWorld, rng: np.random.Generator) -> str:
    """One table row's cells after the obstacle and N: pieces laid at the start, then the µs."""
    x0 = world.start_configuration()
    states = [x0 + rng.normal(0.0, 0.001, x0.shape) for _ in range(200)]
    free = [x for x in states if not world.in_collision(x)]
    far = [x + 1.0 for x in states]
    laid = sum(1 for _ in world._near(x0, 0.0))
    row = [per_call(world.in_collision, free), per_call(world.in_collision, states)]
    row += [per_call(lambda x: world.clearance(x, 0.01), states), per_call(world.in_collision, far)]
    boxes = world._obstacle_boxes
    everywhere = [([-1e9] * 3, [1e9] * 3) for _ in world.obstacles]
    world._obstacle_boxes = lambda: everywhere  # type: ignore[method-assign]
    row += [per_call(world.in_collision, free), per_call(world.in_collision, far)]
    world._obstacle_boxes = boxes  # type: ignore[method-assign]
    return f"{laid} ({len(free)}/200 free) | " + " | ".join(f"{v:.0f}" for v in row)


def main() -> None:
    print("| obstacle | N | pieces laid | in_collision, free (µs) | in_collision, all (µs) | clearance (µs) "
          "| 1 m away (µs) | free, no box dismissal (µs) | 1 m away, no box dismissal (µs) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    for obstacle in ("primitive", "mesh"):
        for n in (3, 6, 9):
            world = band_world(n, obstacle)
            print(f"| {obstacle} | {n} | {measure(world, rng)} |")
            world.close()


if __name__ == "__main__":
    main()
