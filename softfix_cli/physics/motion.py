"""Stepping the PyBullet world forward: torsion springs on the object, obstacles on their script.

The drop simulation (`simulate`) and the perturbation trials (`perturb`) step the world the same
way: each step the object's revolute joints get the spring torque −k α − c α̇ (the same springs
as in the energy), every articulated obstacle is driven under stiff position control to its
joint targets — its script's at that time, or angles it is held at — and PyBullet steps once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..scene.specs import Scene
from .bullet import pb
from .loading import ObstacleScene
from .world import World

#: Force limit (N·m, or N for a prismatic joint) of an obstacle's position-controlled joints when
#: its URDF gives no `effort`: far above anything the object can push with, so scripted obstacles
#: follow their script. Where the URDF gives one, the joint pushes at most that hard, as a real
#: robot's motor does (a Franka finger 20 N: it stops at the object instead of crushing it).
OBSTACLE_FORCE = 1e4
#: Position gain of those joints (PyBullet's default 0.1 lags a script by tenths of a radian).
OBSTACLE_GAIN = 0.5


def scripted_angles(start: np.ndarray, keyframes: list[tuple[float, np.ndarray]], t: float) -> np.ndarray:
    """Joint targets (rad) at time t (s): linear from `start` at t = 0 through the keyframes
    (time s, angles rad), held after the last (and `start` for ever without keyframes)."""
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


@dataclass(frozen=True)
class ObstacleScript:
    """Joint targets of one articulated obstacle: `start` values (rad, or m for a prismatic
    joint) at t = 0, then `keys` (time s, values); no keys: held at `start`."""

    body: int
    joints: list[int]
    start: np.ndarray
    keys: list[tuple[float, np.ndarray]]
    #: Per joint, its force limit (N·m or N; see `OBSTACLE_FORCE`).
    forces: list[float]


def scene_scripts(world: ObstacleScene, scene: Scene, hold_others: bool = True) -> list[ObstacleScript]:
    """The scripts of the scene's moving obstacles (those with a `motion`) and, with
    `hold_others`, scripts holding every other articulated obstacle at its start angles (left to
    itself a robot sags under gravity: PyBullet's default joint motors are weak or absent);
    ConfigError for a motion on an obstacle without movable joints. A keyframe that names joints
    (a mapping) moves those; the others keep their previous target."""
    scripts = []
    for i, obstacle in enumerate(scene.obstacles):
        if obstacle.motion and not world.obstacle_joints[i]:
            why = f"obstacle '{obstacle.name}' has no revolute or prismatic joints to move"
            raise ConfigError(f"obstacles[{i}].motion: {why}")
        if not world.obstacle_joints[i] or not (obstacle.motion or hold_others):
            continue
        start = world.obstacle_targets(i, obstacle.joints, f"obstacles[{i}].joints")
        keys: list[tuple[float, np.ndarray]] = []
        for n, k in enumerate(obstacle.motion):
            previous = keys[-1][1] if keys else start
            keys.append(
                (k.time, world.obstacle_targets(i, k.joints, f"obstacles[{i}].motion[{n}].joints", previous))
            )
        body, joints = world.obstacles[i], world.obstacle_joints[i]
        scripts.append(ObstacleScript(body, joints, start, keys, joint_forces(world, body, joints)))
    return scripts


def joint_forces(world: ObstacleScene, body: int, joints: list[int]) -> list[float]:
    """The force limit (N·m or N) of each of a body's joints: its URDF effort, else `OBSTACLE_FORCE`."""
    efforts = [pb.getJointInfo(body, j, physicsClientId=world.client)[10] for j in joints]
    return [float(e) if e > 0 else OBSTACLE_FORCE for e in efforts]


def held_scripts(world: World, configs: list[np.ndarray]) -> list[ObstacleScript]:
    """Scripts that hold every articulated obstacle at the joint angles of `configs` (one
    configuration per obstacle, as recorded in a frame)."""
    return [ObstacleScript(body, joints, np.asarray(config[7:], dtype=float), [],
                           joint_forces(world, body, joints))
            for body, joints, config in zip(world.obstacles, world.obstacle_joints, configs)
            if joints]  # fmt: skip


class Stepper:
    """Steps `world` by `time_step` s with the object's springs (damping `damping` N·m·s/rad)
    and the obstacles following `scripts`; the script clock starts at `t0` s."""

    def __init__(self, world: World, scripts: list[ObstacleScript], time_step: float, damping: float,
                 t0: float = 0.0) -> None:  # fmt: skip
        self.world, self.scripts = world, scripts
        self.damping = damping
        self.time_step, self.t0 = time_step, t0
        self.steps = 0
        client, body, joints = world.client, world.body, world.dof_joints
        pb.setTimeStep(time_step, physicsClientId=client)
        if joints:  # the default velocity motors would hold the joints: switch them off
            pb.setJointMotorControlArray(
                body, joints, pb.VELOCITY_CONTROL, forces=[0.0] * len(joints), physicsClientId=client
            )

    @property
    def time(self) -> float:
        """Simulated time (s) on the script clock."""
        return self.t0 + self.steps * self.time_step

    def step(self) -> None:
        """One simulation step."""
        world, client = self.world, self.world.client
        for script in self.scripts:
            angles = scripted_angles(script.start, script.keys, self.time)
            pb.setJointMotorControlArray(
                script.body,
                script.joints,
                pb.POSITION_CONTROL,
                targetPositions=list(angles),
                forces=script.forces,
                positionGains=[OBSTACLE_GAIN] * len(script.joints),
                physicsClientId=client,
            )
        joints = world.dof_joints
        if joints:
            states = pb.getJointStates(world.body, joints, physicsClientId=client)
            torque = [-k * s[0] - self.damping * s[1] for k, s in zip(world.energy.stiffness, states)]
            pb.setJointMotorControlArray(
                world.body, joints, pb.TORQUE_CONTROL, forces=torque, physicsClientId=client
            )
        pb.stepSimulation(physicsClientId=client)
        self.steps += 1
