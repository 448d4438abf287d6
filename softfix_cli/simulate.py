"""The drop simulation: the object falls under gravity onto the fixed obstacles in PyBullet.

Torsion springs act in the simulation as they do in the energy (joint torque −k α − c α̇), so
the recorded frames and the quasi-static analysis see the same physics.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from . import __version__
from .bullet import pb
from .config import Scene
from .errors import ConfigError, StartInCollisionError
from .frames import frames_table
from .health import Health, check_stiffness
from .rundir import RUNS_ROOT, RunDir, write_frames
from .start import resolve_start
from .world import World


def frame_steps(duration: float, frames: int, time_step: float) -> np.ndarray:
    """Simulation step indices of `frames` evenly spaced frames over `duration` s (one if 0)."""
    n_steps = int(round(duration / time_step))
    if n_steps == 0 or frames == 1:
        return np.zeros(1, dtype=int)
    return np.unique(np.round(np.linspace(0, n_steps, frames)).astype(int))


#: Torque limit (N·m) of an obstacle's position-controlled joints: far above anything the object
#: can push with, so scripted obstacles follow their script.
OBSTACLE_FORCE = 1e4
#: Position gain of those joints (PyBullet's default 0.1 lags a script by tenths of a radian).
OBSTACLE_GAIN = 0.5


def scripted_angles(start: np.ndarray, keyframes: list[tuple[float, np.ndarray]], t: float) -> np.ndarray:
    """Joint targets (rad) at time t (s): linear from `start` at t = 0 through the keyframes
    (time s, angles rad), held after the last."""
    times = [0.0] + [k[0] for k in keyframes]
    values = [start] + [k[1] for k in keyframes]
    if keyframes and keyframes[0][0] == 0.0:
        times, values = times[1:], values[1:]
    if t >= times[-1]:
        return values[-1]
    k = int(np.searchsorted(times, t, side="right"))
    f = (t - times[k - 1]) / (times[k] - times[k - 1])
    angles: np.ndarray = values[k - 1] + f * (values[k] - values[k - 1])
    return angles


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
    """
    run = RunDir(Path(out) if out is not None else RUNS_ROOT / scene.name)
    spec = scene.simulate
    world = World(scene, tolerance=scene.analyze.collision_tolerance)
    try:
        client, body = world.client, world.body
        # A static scene records the pose as given (the analysis frees it and records start_shift,
        # as for every recorded frame); a drop starts from the freed pose.
        freed = free_start(world, scene)
        world.set_configuration(world.start_configuration() if spec.duration == 0 else freed)
        pb.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=client)
        pb.setTimeStep(spec.time_step, physicsClientId=client)
        joints = world.dof_joints
        stiffness = world.energy.stiffness
        if joints:
            pb.setJointMotorControlArray(
                body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=client
            )
        scripts = []
        for i, obstacle in enumerate(scene.obstacles):
            if obstacle.motion and not world.obstacle_joints[i]:
                why = f"obstacle '{obstacle.name}' has no revolute joints to move"
                raise ConfigError(f"obstacles[{i}].motion: {why}")
            if obstacle.motion:
                start_angles = world.obstacle_targets(i, obstacle.joints, f"obstacles[{i}].joints")
                keys = [(k.time, world.obstacle_targets(i, k.joints, f"obstacles[{i}].motion[{n}].joints"))
                        for n, k in enumerate(obstacle.motion)]  # fmt: skip
                scripts.append((world.obstacles[i], world.obstacle_joints[i], start_angles, keys))
        steps = frame_steps(spec.duration, spec.frames, spec.time_step)
        if len(steps) > 1:
            check_stiffness(world, scene)
        health = Health(world, scene, moving_obstacles=bool(scripts))
        configs: list[np.ndarray] = []
        obstacle_configs: list[list[np.ndarray]] = []
        step = 0
        for number, target in enumerate(steps):
            while step < target:
                for obstacle_body, obstacle_joints, start_angles, keys in scripts:
                    angles = scripted_angles(start_angles, keys, step * spec.time_step)
                    pb.setJointMotorControlArray(obstacle_body, obstacle_joints, pb.POSITION_CONTROL,
                                                 targetPositions=list(angles),
                                                 forces=[OBSTACLE_FORCE] * len(obstacle_joints),
                                                 positionGains=[OBSTACLE_GAIN] * len(obstacle_joints),
                                                 physicsClientId=client)  # fmt: skip
                if joints:
                    states = pb.getJointStates(body, joints, physicsClientId=client)
                    torque = [-k * s[0] - spec.joint_damping * s[1] for k, s in zip(stiffness, states)]
                    pb.setJointMotorControlArray(
                        body, joints, pb.TORQUE_CONTROL, forces=torque, physicsClientId=client
                    )
                pb.stepSimulation(physicsClientId=client)
                step += 1
            if number:
                health.frame(number, step * spec.time_step)
            configs.append(world.get_configuration())
            obstacle_configs.append(world.obstacle_configurations())
            if progress:
                progress(1)
        table = frames_table(steps * spec.time_step, np.asarray(configs), world.energy, obstacle_configs)
    finally:
        world.close()
    write_frames(run, table, scene, {"softfix_version": __version__, "pybullet_time_step": spec.time_step})
    return run
