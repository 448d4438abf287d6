"""Write configs/panda_grasp.yaml: pybullet_data's Franka Panda picks pybullet_data's small cube
out of pybullet_data's tray.

The hand follows a straight path given in Cartesian waypoints (above the cube, down to it, the
fingers closing, up out of the tray); PyBullet's inverse kinematics turns each waypoint into the
arm's joint angles, written as the scene's keyframes by joint name, so the config holds nothing
but what `softfix simulate` reads. Run it again after changing a waypoint:

    python scenes/panda_grasp/make_motion.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as pb
import pybullet_data

ROOT = Path(__file__).resolve().parents[2]
#: Where the tray and the cube stand (m): the tray's floor top is at z = 0.015 m, the 5 cm cube
#: rests on it with its centre at z = 0.04 m.
TRAY = (0.55, 0.0, 0.0)
CUBE = (0.55, 0.0, 0.04)
#: The grasp target (the point between the fingertips, link `panda_grasptarget`) at each time (s),
#: and the fingers' opening (m per finger): 0.04 open; 0.02 is past the cube's half width, so
#: the fingers close until their 20 N motors stop at the cube.
WAYPOINTS = [  # (time, x, y, z, finger)
    (0.0, 0.55, 0.0, 0.20, 0.04),
    (0.4, 0.55, 0.0, 0.12, 0.04),
    (0.8, 0.55, 0.0, 0.045, 0.04),
    (1.4, 0.55, 0.0, 0.045, 0.02),
    (1.8, 0.55, 0.0, 0.10, 0.02),
    (2.2, 0.55, 0.0, 0.18, 0.02),
    (2.6, 0.55, 0.0, 0.26, 0.02),
]
ARM = [f"panda_joint{i}" for i in range(1, 8)]
#: A comfortable start for the solver (rad): elbow up, hand down, fingers along y.
REST = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]


def arm_angles() -> list[list[float]]:
    """The arm's seven joint angles (rad) at each waypoint, the hand pointing straight down."""
    client = pb.connect(pb.DIRECT)
    try:
        panda = pb.loadURDF(str(Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"),
                            useFixedBase=True, physicsClientId=client)  # fmt: skip
        infos = [pb.getJointInfo(panda, j, physicsClientId=client)
                 for j in range(pb.getNumJoints(panda, physicsClientId=client))]  # fmt: skip
        joints = [info[0] for info in infos if info[2] == pb.JOINT_REVOLUTE]
        target = next(info[0] for info in infos if info[12] == b"panda_grasptarget")
        for j, angle in zip(joints, REST):
            pb.resetJointState(panda, j, angle, physicsClientId=client)
        down = pb.getQuaternionFromEuler([np.pi, 0.0, 0.0])
        out = []
        for _, x, y, z, _ in WAYPOINTS:
            angles = pb.calculateInverseKinematics(
                panda, target, [x, y, z], down, maxNumIterations=500, residualThreshold=1e-7,
                physicsClientId=client,
            )  # fmt: skip
            for j, angle in zip(joints, angles):
                pb.resetJointState(panda, j, angle, physicsClientId=client)
            reached = np.asarray(pb.getLinkState(panda, target, physicsClientId=client)[4])
            assert np.linalg.norm(reached - [x, y, z]) < 1e-4, (x, y, z, reached)
            out.append([round(float(a), 4) for a in angles[:7]])
        return out
    finally:
        pb.disconnect(physicsClientId=client)


def joints_text(angles: list[float], finger: float) -> str:
    pairs = [f"{name}: {a:g}" for name, a in zip(ARM, angles)] + [f"panda_finger_joint1: {finger:g}"]
    return "{" + ", ".join(pairs) + "}"


def main() -> None:
    angles = arm_angles()
    keys = "\n".join(f"      - {{time: {t:g}, joints: {joints_text(a, w[4])}}}"
                     for (t, *_), a, w in zip(WAYPOINTS, angles, WAYPOINTS) if t > 0)  # fmt: skip
    text = f"""# Written by scenes/panda_grasp/make_motion.py (do not edit the keyframes by hand).
# PyBullet's own parts only: the Franka Panda (franka_panda/panda.urdf) picks the small cube
# (cube_small.urdf: 5 cm, 0.1 kg) out of the tray (tray/traybox.urdf). The hand comes down over
# the cube, the fingers close (their 20 N motors stop at the cube), and the arm lifts it out. All
# three files are found through the fallback to pybullet_data; the arm's joints are set by name,
# the second finger follows the first through the URDF's <mimic>.
name: panda_grasp
object:
  urdf: cube_small.urdf
  position: [{CUBE[0]}, {CUBE[1]}, {CUBE[2]}]
obstacles:
  - urdf: tray/traybox.urdf
    position: [{TRAY[0]}, {TRAY[1]}, {TRAY[2]}]
    name: tray
  - urdf: franka_panda/panda.urdf
    name: panda
    # The Panda's collision meshes are convex except link6.obj, an open surface: its hull (18 mm
    # off the surface at most, at the wrist) is what PyBullet and softfix collide either way.
    collision: {{mode: hull}}
    joints: {joints_text(angles[0], WAYPOINTS[0][4])}
    motion:
{keys}
simulate: {{duration: 3.0, frames: 16}}
analyze:
  planners: [bitstar, incremental]
"""
    path = ROOT / "configs" / "panda_grasp.yaml"
    path.write_text(text)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
