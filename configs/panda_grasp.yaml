# Written by scenes/panda_grasp/make_motion.py (do not edit the keyframes by hand).
# PyBullet's own parts only: the Franka Panda (franka_panda/panda.urdf) picks the small cube
# (cube_small.urdf: 5 cm, 0.1 kg) out of the tray (tray/traybox.urdf). The hand comes down over
# the cube, the fingers close (their 20 N motors stop at the cube), and the arm lifts it out. All
# three files are found through the fallback to pybullet_data; the arm's joints are set by name,
# the second finger follows the first through the URDF's <mimic>.
name: panda_grasp
object:
  urdf: cube_small.urdf
  position: [0.55, 0.0, 0.04]
obstacles:
  - urdf: tray/traybox.urdf
    position: [0.55, 0.0, 0.0]
    name: tray
  - urdf: franka_panda/panda.urdf
    name: panda
    # The Panda's collision meshes are convex except link6.obj, an open surface: its hull (18 mm
    # off the surface at most, at the wrist) is what PyBullet and softfix collide either way.
    collision: {mode: hull}
    joints: {panda_joint1: -0, panda_joint2: 0.1722, panda_joint3: 0, panda_joint4: -2.1992, panda_joint5: -0, panda_joint6: 2.3714, panda_joint7: 0.7854, panda_finger_joint1: 0.04}
    motion:
      - {time: 0.4, joints: {panda_joint1: -0, panda_joint2: 0.3286, panda_joint3: 0, panda_joint4: -2.2239, panda_joint5: -0, panda_joint6: 2.5526, panda_joint7: 0.7854, panda_finger_joint1: 0.04}}
      - {time: 0.8, joints: {panda_joint1: -0, panda_joint2: 0.5035, panda_joint3: 0, panda_joint4: -2.2011, panda_joint5: -0, panda_joint6: 2.7045, panda_joint7: 0.7854, panda_finger_joint1: 0.04}}
      - {time: 1.4, joints: {panda_joint1: -0, panda_joint2: 0.5035, panda_joint3: 0, panda_joint4: -2.2011, panda_joint5: -0, panda_joint6: 2.7045, panda_joint7: 0.7854, panda_finger_joint1: 0.02}}
      - {time: 1.8, joints: {panda_joint1: -0, panda_joint2: 0.373, panda_joint3: 0, panda_joint4: -2.2222, panda_joint5: -0, panda_joint6: 2.5952, panda_joint7: 0.7854, panda_finger_joint1: 0.02}}
      - {time: 2.2, joints: {panda_joint1: -0, panda_joint2: 0.2079, panda_joint3: 0, panda_joint4: -2.2102, panda_joint5: -0, panda_joint6: 2.418, panda_joint7: 0.7854, panda_finger_joint1: 0.02}}
      - {time: 2.6, joints: {panda_joint1: -0, panda_joint2: 0.0804, panda_joint3: 0, panda_joint4: -2.1478, panda_joint5: -0, panda_joint6: 2.2282, panda_joint7: 0.7854, panda_finger_joint1: 0.02}}
simulate: {duration: 3.0, frames: 16}
analyze:
  planners: [bitstar, incremental]
