"""PyBullet's soft bodies against softfix's band motion (`physics.band_motion`): which to simulate bands with.

PyBullet has no rope soft body in Python: `loadSoftBody` reads a triangle mesh and, with
`useMassSpring`, puts a two-sided linear spring on each edge, its rest length the edge's length in
the file. A band of N control points becomes a strip of 2N nodes (each point a vertical pair r / 5
apart, the pairs joined by triangles; a collision margin of r keeps the nodes r off the obstacles),
its stiffness split over the ~3 springs a segment gets (two along it, one diagonal); the band's
point is the middle of its pair. Two scenes, each in PyBullet's default soft-body world, its
deformable world (`RESET_USE_DEFORMABLE_WORLD`) at a few time steps (and once with the whole k on
every spring and a 2 mm margin), and softfix's integrator at 1/240 s:

- `box`: a closed 8-point band (r 3 mm, 10 g, k 50 N/m, ℓ₀ its start segments) dropped 5 cm onto a box;
- `post`: the same band stretched around a post of radius 1 cm (ℓ₀ 6 mm, k 20 N/m) standing on a
  plate, below the post's cap: it should slide down and rest on the plate, still around the post.

For each: how long 1/240 s of simulated time takes (one process, one core; the machine is shared,
so treat it as an order of magnitude), whether the result is finite, how deep (m) the band's
capsules end inside an obstacle under softfix's own check (`BandWorld.deepest`), the band's final
height and its elastic energy under softfix's model (J), and (post) whether it is still around the
post. Run: `python benchmarks/band_softbody.py`.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from softfix_cli.physics.band_motion import BandMotion, free_band
from softfix_cli.physics.band_world import BandWorld
from softfix_cli.physics.bullet import captured, pb
from softfix_cli.scene.config import scene_from_dict
from softfix_cli.scene.specs import BandSpec, Scene

SECONDS = 2.0
POST = """<robot name="post"><link name="base">
<collision><origin xyz="0 0 -0.01"/><geometry><box size="0.2 0.2 0.02"/></geometry></collision>
<collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
<collision><origin xyz="0 0 0.205"/><geometry><cylinder radius="0.03" length="0.01"/></geometry></collision>
</link></robot>"""
BOX = """<robot name="box"><link name="base">
<collision><geometry><box size="0.2 0.2 0.1"/></geometry></collision></link></robot>"""


def ring(count: int, radius: float, z: float) -> np.ndarray:
    """`count` points (count, 3) m evenly on a horizontal circle of `radius` m at height z m."""
    angles = np.linspace(0.0, 2 * np.pi, count + 1)[:-1]
    return np.stack([radius * np.cos(angles), radius * np.sin(angles), np.full(count, z)], axis=1)


def scenes(folder: Path) -> dict[str, Scene]:
    """The two benchmark scenes."""
    (folder / "post.urdf").write_text(POST)
    (folder / "box.urdf").write_text(BOX)
    box_points = ring(8, 0.05, 0.1)
    box_rest = float(np.linalg.norm(box_points[1] - box_points[0]))
    box = {
        "points": box_points.tolist(),
        "stiffness": 50.0,
        "rest_length": box_rest,
        "radius": 0.003,
        "mass": 0.01,
    }
    post = {**box, "points": ring(8, 0.0135, 0.15).tolist(), "stiffness": 20.0, "rest_length": 0.006}
    return {
        name: scene_from_dict({"name": name, "object": {"band": band},
                               "obstacles": [{"urdf": str(folder / f"{name}.urdf"), "name": name}]})
        for name, band in (("box", box), ("post", post))
    }  # fmt: skip


def strip(path: Path, points: np.ndarray, rest: np.ndarray, width: float) -> None:
    """Write a closed strip OBJ of 2N vertices at the rest shape `rest` (N, 3) m (vertex 2i above
    point i, 2i + 1 below it, `width` m apart); `points` only fixes the order."""
    lines = []
    for q in rest:
        lines += [
            f"v {q[0]:.9f} {q[1]:.9f} {q[2] + width / 2:.9f}",
            f"v {q[0]:.9f} {q[1]:.9f} {q[2] - width / 2:.9f}",
        ]
    n = len(points)
    for i in range(n):
        j = (i + 1) % n
        a, b, c, d = 2 * i + 1, 2 * i + 2, 2 * j + 1, 2 * j + 2
        lines += [f"f {a} {b} {c}", f"f {c} {b} {d}"]
    path.write_text("\n".join(lines) + "\n")


def winding(x: np.ndarray) -> float:
    """How many times a closed band x (3N,) m winds about the vertical axis through the origin."""
    p = x.reshape(-1, 3)
    angles = np.arctan2(p[:, 1], p[:, 0])
    turns = (np.diff(np.r_[angles, angles[0]]) + np.pi) % (2 * np.pi) - np.pi
    return float(np.sum(turns) / (2 * np.pi))


def pybullet_band(
    scene: Scene,
    folder: Path,
    deformable: bool,
    time_step: float,
    share: float = 1 / 3,
    margin: float | None = None,
) -> tuple[np.ndarray, float]:
    """The band's configuration after `SECONDS` s as PyBullet's soft body (each spring `share` of
    k, nodes `margin` m off the obstacles, None: r), and the seconds 1/240 s of simulated time took."""
    band = scene.object
    assert isinstance(band, BandSpec)
    points = np.asarray(band.points)
    rest = np.asarray(band.rest_length, dtype=float).reshape(-1)[0]
    ring_radius = rest / (2 * math.sin(math.pi / len(points)))  # (its rest shape: segments of ℓ₀)
    rest_points = points * ring_radius / np.linalg.norm(points[0, :2])
    rest_points[:, 2] = points[:, 2]
    obj = folder / "band.obj"
    width = 0.2 * band.radius
    strip(obj, points, rest_points, width)
    with captured():
        client = pb.connect(pb.DIRECT)
        if deformable:
            pb.resetSimulation(pb.RESET_USE_DEFORMABLE_WORLD, physicsClientId=client)
        pb.setGravity(0, 0, -scene.gravity, physicsClientId=client)
        pb.setTimeStep(time_step, physicsClientId=client)
        body = pb.loadSoftBody(
            str(obj), mass=band.mass, useMassSpring=1, useBendingSprings=0,
            springElasticStiffness=band.stiffness * share, springDampingStiffness=0.01,
            useSelfCollision=0, frictionCoeff=0.0, collisionMargin=band.radius if margin is None else margin,
            useFaceContact=1, physicsClientId=client,
        )  # fmt: skip
        start = np.repeat(points, 2, axis=0) + np.tile(
            [[0, 0, width / 2], [0, 0, -width / 2]], (len(points), 1)
        )
        if deformable:  # (the default world cannot move nodes: its band starts at rest length)
            pb.resetMeshData(body, vertices=start.tolist(), physicsClientId=client)
        # (the default world's soft bodies collide with rigid bodies, not multibodies)
        pb.loadURDF(scene.obstacles[0].urdf, useFixedBase=True, useMaximalCoordinates=not deformable,
                    physicsClientId=client)  # fmt: skip
        steps = int(round(SECONDS / time_step))
        began = time.perf_counter()
        for _ in range(steps):
            pb.stepSimulation(physicsClientId=client)
        took = (time.perf_counter() - began) / SECONDS / 240
        nodes = np.asarray(
            pb.getMeshData(body, -1, flags=pb.MESH_DATA_SIMULATION_MESH, physicsClientId=client)[1]
        )
        pb.disconnect(client)
    return 0.5 * (nodes[0::2] + nodes[1::2]).reshape(-1), took


def softfix_band(scene: Scene, world: BandWorld) -> tuple[np.ndarray, float]:
    """The band's configuration after `SECONDS` s as `BandMotion` moves it, and the seconds one
    1/240 s of simulated time took."""
    freed, _ = free_band(world.model, world, world.start_configuration(), 0.02)
    band = scene.object
    assert isinstance(band, BandSpec)
    motion = BandMotion(world.model, freed, 1 / 240, band.damping, world)
    began = time.perf_counter()
    for _ in range(int(SECONDS * 240)):
        motion.step()
    motion.settle()
    return motion.configuration, (time.perf_counter() - began) / SECONDS / 240


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        print("| scene | simulator | time step (s) | ms per 1/240 s | finite | deepest (mm) | lowest point z "
              "(mm) | E_elastic (mJ) | winding |")  # fmt: skip
        print("|---|---|---|---|---|---|---|---|---|")
        for name, scene in scenes(folder).items():
            world = BandWorld(scene)
            runs = [("softfix", 1 / 240, lambda s=scene, w=world: softfix_band(s, w))]
            runs += [("PyBullet soft body (default world)", 1 / 240,
                      lambda s=scene: pybullet_band(s, folder, False, 1 / 240))]  # fmt: skip
            for step in (1 / 240, 1 / 960, 1 / 2400):
                runs.append(("PyBullet deformable world", step,
                             lambda s=scene, h=step: pybullet_band(s, folder, True, h)))  # fmt: skip
            runs.append(("PyBullet deformable world, k on every spring, margin 2 mm", 1 / 240,
                         lambda s=scene: pybullet_band(s, folder, True, 1 / 240, 1.0, 0.002)))  # fmt: skip
            for label, step, simulate in runs:
                x, took = simulate()
                finite = bool(np.all(np.isfinite(x)) and np.max(np.abs(x)) < 10.0)
                if finite:
                    depth = 1e3 * world.deepest(x)[0]
                    lowest = 1e3 * float(np.min(x[2::3]))
                    elastic = 1e3 * float(world.model.elastic(x[None])[0])
                    numbers = f"{depth:.2f} | {lowest:.2f} | {elastic:.3f} | {winding(x):+.0f}"
                else:
                    numbers = "– | – | – | –"
                print(f"| {name} | {label} | {step:.2e} | {1e3 * took:.3f} | {finite} | {numbers} |")
            world.close()


if __name__ == "__main__":
    main()
