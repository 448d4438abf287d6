"""The drop simulation: the object falls under gravity onto the fixed obstacles in PyBullet.

Torsion springs act in the simulation as they do in the energy (joint torque −k α − c α̇), so
the recorded frames and the quasi-static analysis see the same physics.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import ConfigError, StartInCollisionError
from ..physics.band_motion import BandHealth, BandMotion, free_band, obstacle_script
from ..physics.band_world import BandWorld
from ..physics.bullet import pb
from ..physics.health import Health, check_stiffness
from ..physics.motion import Stepper, scene_scripts
from ..physics.start import resolve_start
from ..physics.world import World
from ..runs.rundir import RUNS_ROOT, RunDir, write_frames
from ..scene.frames import frames_table
from ..scene.specs import BandSpec, Scene
from ..version import __version__


def frame_steps(duration: float, frames: int, time_step: float) -> np.ndarray:
    """Simulation step indices of `frames` evenly spaced frames over `duration` s (one if 0)."""
    n_steps = int(round(duration / time_step))
    if n_steps == 0 or frames == 1:
        return np.zeros(1, dtype=int)
    return np.unique(np.round(np.linspace(0, n_steps, frames)).astype(int))


def free_start(world: World, scene: Scene) -> np.ndarray:
    """The scene's start pose, pushed out of the obstacles if it rests a little inside them (as
    any recorded pose does; see `start`); StartInCollisionError when it is deeper than
    `analyze.max_start_correction` explains."""
    try:
        freed, _ = resolve_start(world, world.start_configuration(), scene.analyze.max_start_correction)
    except StartInCollisionError as exc:
        what = "the start pose (object.position/orientation/joints)"
        raise StartInCollisionError(f"{what} is in collision: {exc}") from None
    return freed


def simulate_scene(
    scene: Scene,
    out: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunDir:
    """Drop the object, record the frames and write `frames.parquet`; returns the run directory.

    `out` defaults to runs/<scene name>. `progress(k)` is called after each simulated step batch.
    A band (`scene.is_band`) moves as point masses (`simulate_band`).
    """
    if scene.is_band:
        return simulate_band(scene, out, progress)
    run = RunDir(Path(out) if out is not None else RUNS_ROOT / scene.name)
    spec = scene.simulate
    world = World(scene, tolerance=scene.analyze.collision_tolerance, exact_edges=False)
    scene = scene.with_tolerance(world.tolerance)
    health: Health | None = None
    try:
        # A static scene records the pose as given (the analysis frees it and records start_shift,
        # as for every recorded frame); a drop starts from the freed pose.
        freed = free_start(world, scene)
        world.set_configuration(world.start_configuration() if spec.duration == 0 else freed)
        pb.resetBaseVelocity(world.body, [0, 0, 0], [0, 0, 0], physicsClientId=world.client)
        stepper = Stepper(world, scene_scripts(world, scene), spec.time_step, spec.joint_damping)
        steps = frame_steps(spec.duration, spec.frames, spec.time_step)
        if len(steps) > 1:
            check_stiffness(world, scene)
        health = Health(world, scene, moving_obstacles=any(s.keys for s in stepper.scripts))
        configs: list[np.ndarray] = []
        obstacle_configs: list[list[np.ndarray]] = []
        for number, target in enumerate(steps):
            while stepper.steps < target:
                stepper.step()
                health.step(number, stepper.time)
            if number:
                health.frame(number, stepper.time)
            configs.append(world.get_configuration())
            obstacle_configs.append(world.obstacle_configurations())
            if progress:
                progress(1)
        recorded = np.asarray(configs)
        table = frames_table(steps * spec.time_step, recorded, world.energy.parts(recorded), obstacle_configs)
        sources = world.source_digests()
    finally:
        world.close()
        if health is not None:
            health.close()
    meta = {"softfix_version": __version__, "pybullet_time_step": spec.time_step}
    write_frames(run, table, scene, meta, sources)
    return run


def simulate_band(
    scene: Scene,
    out: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunDir:
    """`simulate_scene` of a band: its control points move as point masses under gravity, its
    springs and its damping, pushed out of the obstacles (`band_motion`), moving obstacles on
    their script; the frames hold the points (`frames_table(..., band=True)`). The collision
    checks are the analysis's own (boxes' sharp edges: no PyBullet contact solver is involved),
    so every recorded frame is free as the analysis sees it."""
    run = RunDir(Path(out) if out is not None else RUNS_ROOT / scene.name)
    spec = scene.simulate
    world = BandWorld(scene, tolerance=scene.analyze.collision_tolerance)
    scene = scene.with_tolerance(world.tolerance)
    band = scene.object
    assert isinstance(band, BandSpec)
    try:
        x0 = world.start_configuration()
        try:
            freed, _ = free_band(world.model, world, x0, scene.analyze.max_start_correction)
        except StartInCollisionError as exc:
            raise StartInCollisionError(
                f"the start pose (object.band.points) is in collision: {exc}"
            ) from None
        except ConfigError as exc:
            raise ConfigError(f"object.band.points: {exc}") from None
        place = obstacle_script(world, scene)
        motion = BandMotion(world.model, x0 if spec.duration == 0 else freed, spec.time_step, band.damping,
                            world, place)  # fmt: skip
        steps = frame_steps(spec.duration, spec.frames, spec.time_step)
        health = BandHealth(motion, world, scene, moving=place is not None)
        configs: list[np.ndarray] = []
        obstacle_configs: list[list[np.ndarray]] = []
        for number, target in enumerate(steps):
            while motion.steps < target:
                motion.step()
            if motion.steps:
                motion.settle()
            if number:
                health.frame(number, motion.time)
            configs.append(motion.configuration)
            obstacle_configs.append(world.obstacle_configurations())
            if progress:
                progress(1)
        recorded = np.asarray(configs)
        parts = world.model.parts(recorded)
        table = frames_table(steps * spec.time_step, recorded, parts, obstacle_configs, band=True)
        sources = world.source_digests()
    finally:
        world.close()
    meta = {"softfix_version": __version__, "pybullet_time_step": spec.time_step,
            "band_substeps": motion.substeps, "band_substeps_taken": motion.substeps_taken}  # fmt: skip
    write_frames(run, table, scene, meta, sources)
    return run
