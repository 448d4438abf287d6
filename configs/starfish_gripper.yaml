# A rigid starfish is dropped into a three-finger gripper whose fingers then close around it:
# from free, through a soft fixture whose escape energy rises as the fingers close, to a cage
# (the paper's third scene).
#
# Geometry. Fingers A and B stand side by side at +x, 0.1 m wide with a 0.028 m slot between
# them; finger C (the thumb, as wide as the palm) faces them at -x, 0.192 m from their inner
# faces. The starfish (arm tips 0.12 m from its centre) lands with one arm through the A-B slot,
# its tip 0.018 m beyond the fingers' outer faces, so it can neither slide sideways (y) nor turn
# until that arm is pulled back out of the slot, about 0.018 m towards -x. Its other arms are
# then 0.0026 m from C's inner face: pulling back needs room above C.
#  - 0.0-0.5 s: C lies open almost flat (-1.55 rad): pulling back only means lifting the -x arm
#    tips over C's 6 mm of phalanx above the palm: escape energy a few mJ.
#  - 0.5-1.4 s: C stands up. Leaning out by an angle φ, C leaves the missing room only at a
#    height of about (missing room) / tan φ, which the starfish must be lifted to: the escape
#    energy rises as C closes, until lifting over the 0.27 m fingers is cheaper.
#  - 1.4-2.0 s: the middle joints of all three fingers bend to 90°: a roof 0.09 m above the palm
#    closes over the starfish. Too low for it to stand on edge or lift its arm out of the slot,
#    and C's upright phalanx blocks pulling back: a cage.
# (softfix <= 0.3.3 had a 0.24 m palm, where the arm's tip only just entered the slot: turning
# about that tip, the starfish slid out under the closed roof through a gap of the 1 mm
# collision tolerance, so the gripper was no cage.)
name: starfish_gripper
gravity: 9.81
object:
  asset: starfish
  params: {arm_length: 0.108, arm_radius: 0.012, body_radius: 0.012, mass: 0.1}   # m, m, m, kg
  position: [0.006, 0.0, 0.03]         # centre of mass, m: just above the palm
  orientation: [0.0, 0.0, 0.0, 1.0]    # first arm along +x, into the slot between A and B
obstacles:
  - asset: gripper
    params: {palm_width: 0.228, finger_spread: 0.064, finger_width: 0.1, thumb_width: 0.228,
             phalanx_length: 0.09, phalanx_thickness: 0.012, spread_limit: 1.6}   # m (rad)
    position: [0.0, 0.0, 0.0]          # centre of the palm's top face, m
    joints: [0, 0, 0, 0, 0, 0, -1.55, 0, 0]   # A and B upright, C open almost flat, rad
    motion:                            # joint targets (rad) over time (s), order A1 A2 A3 B1 B2 B3 C1 C2 C3
      - {time: 0.5, joints: [0, 0, 0, 0, 0, 0, -1.55, 0, 0]}
      - {time: 1.4, joints: [0, 0, 0, 0, 0, 0, 0.0, 0, 0]}       # C upright
      - {time: 2.0, joints: [0, 1.571, 0, 0, 1.571, 0, 0.0, 1.571, 0]}   # the roof: closed
simulate: {duration: 2.2, frames: 23}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 60}
