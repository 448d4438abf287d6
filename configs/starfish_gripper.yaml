# A rigid starfish is dropped onto the palm of a three-finger gripper whose fingers then close
# over it: from soft fixture to cage (the paper's third scene).
name: starfish_gripper
gravity: 9.81
object:
  asset: starfish
  params: {arm_length: 0.08, arm_radius: 0.012, body_radius: 0.012, mass: 0.1}   # m, m, m, kg
  position: [0.0, 0.0, 0.1]            # centre of mass, m: above the palm
  orientation: [0.0, 0.0, 0.0, 1.0]    # first arm along +x, between fingers A and B
obstacles:
  - asset: gripper
    params: {palm_width: 0.24, finger_spread: 0.05, finger_width: 0.045, phalanx_length: 0.09,
             phalanx_thickness: 0.012}
    position: [0.0, 0.0, 0.0]          # centre of the palm's top face, m
    joints: [-0.5, 0, 0, -0.5, 0, 0, -0.5, 0, 0]   # open: fingers spread outward, rad
    motion:                            # joint targets (rad) over time (s), order A1 A2 A3 B1 B2 B3 C1 C2 C3
      - {time: 0.3, joints: [-0.5, 0, 0, -0.5, 0, 0, -0.5, 0, 0]}
      # bend the outer joints high above the starfish, fingers still spread ...
      - {time: 0.8, joints: [-0.5, 1.195, 1.571, -0.5, 1.195, 1.571, -0.5, 1.195, 0.0]}
      # ... then swing each finger in about its base: A's and B's tips come down between the
      # starfish's arms, C's phalanges form a roof over it
      - {time: 1.8, joints: [0.376, 1.195, 1.571, 0.376, 1.195, 1.571, 0.376, 1.195, 0.0]}
simulate: {duration: 2.0, frames: 41}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 60}
