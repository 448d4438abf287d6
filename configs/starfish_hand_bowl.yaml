# A starfish falls into a hand held over a bowl, and the hand closes on it. The hand (asset
# `hand`, palm up, its palm's top 0.09 m above the bowl's inner bottom, below the bowl's rim at
# 0.12 m): four fingers of three phalanges along its +x edge, 0.045 m apart (a 0.029 m gap at the
# middle), and a thumb of two phalanges facing them. The starfish (asset `starfish`: five arms
# 0.08 m long, 0.012 m thick, a body sphere of 0.025 m, 0.1 kg) lands flat on the palm, one arm
# over the middle gap. The bowl (asset `bowl`: radius 0.25 m, 0.12 m deep) catches whatever
# falls off the hand.
#  - 0-0.6 s: fingers and thumb lie open, almost flat (−1.5 rad); the starfish lands on the palm.
#  - 0.6-1.2 s: they stand up; the arm over the middle gap is caught between the two middle
#    fingers (it cannot be drawn back out past the thumb: the body meets the thumb first).
#  - 1.2-1.8 s: the fingers' middle and last joints bend (1.0 and 0.6 rad) into a roof over the
#    starfish's body, 0.054 m above the palm (the body is 0.05 m tall); the thumb's middle joint
#    bends 1.2 rad over the body from the other side.
# Hand estimate. Open: the starfish slides off the palm sideways into the bowl and must then be
# lifted over the bowl's rim: its body sphere passes the rim's tube (top at 0.13 m) with its
# centre at 0.155 m, 0.04 m above its rest on the palm (0.115 m): 0.1 kg · 9.81 m/s² · 0.04 m =
# 0.0392 J — the floor under every later frame too, since every way out of the hand ends in the
# bowl. Fingers upright (1.2 s): the caught arm must come up out of the gap, over the fingertips
# 0.21 m up if lifted straight (0.1 kg · 9.81 m/s² · 0.107 m = 0.105 J); tipping the arm out
# costs less. Closed (1.8 s on): the body under the roof as well — higher still, or caged.
# (BIT*, one 2 s run per frame, not converged: 0.0475 J open, 0.0854 J upright, none closed.)
name: starfish_hand_bowl
gravity: 9.81
object:
  asset: starfish
  params: {arm_length: 0.08, arm_radius: 0.012, body_radius: 0.025, mass: 0.1}   # m, kg
  position: [0.0, 0.0, 0.2]            # m: above the palm
  orientation: [0.0, 0.0, 0.0, 1.0]    # first arm along +x: through the fingers' middle gap
obstacles:
  - asset: bowl
    params: {radius: 0.25, depth: 0.12}   # m: the inner bottom at the origin, the rim at z = 0.12 m
    name: bowl
  - asset: hand
    name: hand
    params: {palm_length: 0.12, palm_width: 0.16, palm_thickness: 0.02, fingers: 4, finger_pitch: 0.045,
             finger_width: 0.016, phalanges: 3, phalanx_length: 0.04, phalanx_thickness: 0.014,
             thumb_width: 0.03, thumb_phalanges: 2, thumb_length: 0.045, spread_limit: 1.55}   # m (rad)
    position: [0.0, 0.0, 0.09]         # m: the palm's top face
    # rad, order fingers 1-4 (joints 1-3 each), thumb (1-2): open, almost flat
    joints: [-1.5, 0, 0, -1.5, 0, 0, -1.5, 0, 0, -1.5, 0, 0, -1.5, 0]
    motion:
      - {time: 0.6, joints: [-1.5, 0, 0, -1.5, 0, 0, -1.5, 0, 0, -1.5, 0, 0, -1.5, 0]}
      - {time: 1.2, joints: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]}                   # upright
      - {time: 1.8, joints: [0, 1.0, 0.6, 0, 1.0, 0.6, 0, 1.0, 0.6, 0, 1.0, 0.6, 0, 1.2]}   # closed
simulate: {duration: 2.0, frames: 11}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30}
