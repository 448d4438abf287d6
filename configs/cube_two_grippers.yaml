# A Rubik's cube (0.057 m, 80 g) held between two three-finger grippers (asset `gripper` twice)
# that close on it: gripper A palm up below it, gripper B palm down 0.22 m above A's palm,
# turned a quarter turn, so that A's pair of fingers and its thumb stand on +x and −x and B's on
# +y and −y. The thumbs are 0.15 m wide walls; the pairs' two fingers stand 0.05 m apart (less
# than the cube). Both start with their fingers spread outward 0.6 rad; the cube drops onto A's
# palm.
#  - 0.4-1.0 s: B's fingers swing upright: walls on ±y from B's palm down to 0.025 m above A's.
#  - 1.0-1.5 s: A's fingers stand up: walls on ±x up to 0.025 m below B's palm.
#  - 1.5-2.0 s: the middle joints of A's pair bend to 90°: a roof over the cube's +x edge, its
#    underside 0.059 m above A's palm (the cube is 0.057 m tall).
# Hand estimate. While B's fingers are spread (to 0.4 s) the cube slides off A's flat palm along
# ±y under them (their tips stand 0.059 m above A's palm 0.198 m out, past the palm's edge at
# 0.1 m, so the cube drops off the edge before it reaches them): 0 J. From 1.5 s, with every
# finger upright, the cube is caged: the gaps between A's palm and B's fingertips and between A's
# fingertips and B's palm are 0.025 m, those between a finger of A and the next of B 0.024 m at
# most, all narrower than the cube's least width (0.057 m): +∞. Between, it rises from 0 (B's
# fingertips swing in over the palm's edge) while A's spread fingers still let the cube be
# lifted out over them beside B's palm (BIT*, one 2 s run per frame, not converged: 0.020 J at
# 0.4 s, 0.003 J at 0.6 s, 0.088 J at 0.8 s, 0.104 J at 1.0 s; none found from 1.2 s on).
name: cube_two_grippers
gravity: 9.81
object:
  asset: box
  params: {size_x: 0.057, size_y: 0.057, size_z: 0.057, mass: 0.08}   # m, kg
  position: [0.0, 0.0, 0.08]           # m: above A's palm (top face at z = 0)
obstacles:
  - asset: gripper
    name: gripper_a
    params: {palm_width: 0.2, palm_thickness: 0.03, finger_spread: 0.045, finger_width: 0.04,
             phalanx_length: 0.065, phalanx_thickness: 0.012, thumb_width: 0.15, spread_limit: 0.6}   # m (rad)
    position: [0.0, 0.0, 0.0]
    joints: [-0.6, 0, 0, -0.6, 0, 0, -0.6, 0, 0]   # rad, order A1 A2 A3 B1 B2 B3 C1 C2 C3
    motion:
      - {time: 1.0, joints: [-0.6, 0, 0, -0.6, 0, 0, -0.6, 0, 0]}
      - {time: 1.5, joints: [0, 0, 0, 0, 0, 0, 0, 0, 0]}                  # upright
      - {time: 2.0, joints: [0, 1.571, 0, 0, 1.571, 0, 0, 0, 0]}          # A's pair: a roof
  - asset: gripper
    name: gripper_b
    params: {palm_width: 0.2, palm_thickness: 0.03, finger_spread: 0.045, finger_width: 0.04,
             phalanx_length: 0.065, phalanx_thickness: 0.012, thumb_width: 0.15, spread_limit: 0.6}
    position: [0.0, 0.0, 0.22]         # m: its palm's face, facing down
    orientation: [0.7071068, 0.7071068, 0.0, 0.0]   # flipped, and turned a quarter: its fingers on ±y
    joints: [-0.6, 0, 0, -0.6, 0, 0, -0.6, 0, 0]
    motion:
      - {time: 0.4, joints: [-0.6, 0, 0, -0.6, 0, 0, -0.6, 0, 0]}
      - {time: 1.0, joints: [0, 0, 0, 0, 0, 0, 0, 0, 0]}                  # upright: the side walls
simulate: {duration: 2.2, frames: 12}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30}
