# A snap lock: a sprung clip snapped onto a rail. The clip (asset `clip`, 20 g) is an inverted U:
# a bar across the rail with a leg hanging from each end on a hinge with a torsion spring
# (k = 1 N·m/rad, at rest straight down), each leg ending in a nub that points in, under the
# rail's bar (asset `rail`: a bar of radius 0.01 m between two posts on a plate; the posts close
# the frame, so nothing round the bar slides off its ends). The clip's mouth, 9 mm between the
# nubs, is narrower than the bar (20 mm): to come off, the legs must spread.
# Hand estimate: the nubs must pass the bar's widest part, where a nub's centre must be
# r_bar + r_nub = 0.013 m from the bar's axis: with the hinges a = 0.0135 m from the middle, the
# legs L = 0.025 m long and the nubs set d = 0.006 m in, each leg opens to θ* solving
# a − d cos θ + L sin θ = 0.013: θ* = 0.2161 rad. The springs then hold 2 · ½ k θ*² =
# 0.04670 J; pulling the clip straight up lifts it 0.0124 m (+ its legs' swing): 0.00247 J, so
# E ≈ 0.0492 J. The clip turns freely round the bar (a rigid turn about the bar's axis keeps every
# distance to it), so pulled off downward the lift is a gain instead: E ≈ 0.044–0.049 J. Opening
# one leg alone by 2θ* costs twice the spring energy of opening both by θ*. The clip is small
# against the automatic collision tolerance (0.94 mm: a nub may sink that far into the bar,
# θ* = 0.180 rad, E ≈ 0.030–0.035 J; BIT* found 0.0357 J in 30 s there), hence the tolerance
# below: at 0.2 mm, θ* = 0.2083 rad and E ≈ 0.041–0.046 J (BIT*, one 30 s run: 0.0458 J).
name: snap_lock
gravity: 9.81
object:
  asset: clip
  params: {half_span: 0.0135, leg_length: 0.025, radius: 0.003, nub_radius: 0.003, nub_reach: 0.006,
           mass: 0.02, open_limit: 1.0, close_limit: 0.1}   # m, kg, rad
  position: [0.0, 0.0, 0.1633]       # the clip's bar 0.3 mm above the rail's bar (top at 0.16 m)
  stiffness: 1.0                     # N·m/rad, both hinges
obstacles:
  - asset: rail
    params: {bar_radius: 0.01, bar_length: 0.12, bar_height: 0.15, post_radius: 0.02, plate_width: 0.3,
             plate_thickness: 0.02}  # m
    name: rail
simulate: {duration: 0.5, frames: 5, time_step: 0.0005}   # s: the legs are light, their springs fast
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30, collision_tolerance: 0.0002}
