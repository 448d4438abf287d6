"""The drop simulation: the object falls under gravity onto the fixed obstacles in PyBullet.

Torsion springs act in the simulation as they do in the energy (joint torque −k α − c α̇), so
the recorded frames and the quasi-static analysis see the same physics.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pybullet as pb

from . import __version__
from .config import Scene
from .errors import StartInCollisionError
from .frames import frames_table
from .rundir import RUNS_ROOT, RunDir, write_frames
from .world import World


def frame_steps(duration: float, frames: int, time_step: float) -> np.ndarray:
    """Simulation step indices of `frames` evenly spaced frames over `duration` s (one if 0)."""
    n_steps = int(round(duration / time_step))
    if n_steps == 0 or frames == 1:
        return np.zeros(1, dtype=int)
    return np.unique(np.round(np.linspace(0, n_steps, frames)).astype(int))


def check_start(world: World, config: np.ndarray, what: str) -> None:
    """Raise StartInCollisionError when `config` penetrates an obstacle beyond the tolerance."""
    contacts = world.penetrations(config)
    if contacts:
        deepest = max(contacts, key=lambda c: c.depth)
        raise StartInCollisionError(
            f"{what} is in collision with obstacle '{deepest.obstacle}' "
            f"(penetration {deepest.depth:.4g} m > tolerance {world.tolerance:g} m)"
        )


def simulate_scene(
    scene: Scene,
    out: str | Path | None = None,
    progress: Callable[[int], None] | None = None,
) -> RunDir:
    """Drop the object, record the frames and write `frames.parquet`; returns the run directory.

    `out` defaults to runs/<scene name>. `progress(k)` is called after each simulated step batch.
    """
    run = RunDir(Path(out) if out is not None else RUNS_ROOT / scene.name)
    spec = scene.simulate
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    try:
        client, body = world.client, world.body
        start = world.start_configuration()
        check_start(world, start, "the start pose (object.position/orientation/joints)")
        world.set_configuration(start)
        pb.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=client)
        pb.setTimeStep(spec.time_step, physicsClientId=client)
        joints = world.dof_joints
        stiffness = world.energy.stiffness
        if joints:
            pb.setJointMotorControlArray(
                body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=client
            )
        steps = frame_steps(spec.duration, spec.frames, spec.time_step)
        configs = []
        step = 0
        for target in steps:
            while step < target:
                if joints:
                    states = pb.getJointStates(body, joints, physicsClientId=client)
                    torque = [-k * s[0] - spec.joint_damping * s[1] for k, s in zip(stiffness, states)]
                    pb.setJointMotorControlArray(
                        body, joints, pb.TORQUE_CONTROL, forces=torque, physicsClientId=client
                    )
                pb.stepSimulation(physicsClientId=client)
                step += 1
            configs.append(world.get_configuration())
            if progress:
                progress(1)
        configs = np.asarray(configs)
        table = frames_table(steps * spec.time_step, configs, world.energy)
    finally:
        world.close()
    write_frames(run, table, scene, {"softfix_version": __version__, "pybullet_time_step": spec.time_step})
    return run
