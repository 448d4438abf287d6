# Validation: a ring hanging on a hook, to be lifted over the hook's tip.
# A rigid ring (0.102 kg: 1 N) hangs, its plane vertical, on a horizontal peg (radius
# r_p = 0.02 m) that ends in a spherical knob (radius r_k = 0.15 m) and starts at a post rising
# 1 m. The ring's tube (radius r_t = 0.04 m) runs along the n = 16 chords of a circle of radius
# R = 0.3 m; a vertex of that polygon is at the top.
# Truth: m g (r_k - r_p) / cos(pi/n) = 0.102 kg · 9.81 m/s² · 0.132547 m = 0.132629 J.
# Derivation. A point inside the polygon is at least rho clear of every chord within the polygon
# shrunk by rho, whose vertices are R - rho / cos(pi/n) from the centre. The peg's axis runs
# through the ring's plane inside that region for rho = r_p + r_t; at rest the ring hangs with a
# vertex straight above the axis, its centre R - (r_p + r_t)/cos(pi/n) below it (z = 0.7611755 m).
# The ring comes off only when the axis crossing leaves through the free end, the knob's centre,
# which must then be r_k + r_t clear of the chords: the ring's centre is at most
# R - (r_k + r_t)/cos(pi/n) below it. So the centre rises by at least (r_k - r_p)/cos(pi/n);
# sliding the vertical ring to the knob and lifting it straight up attains that.
name: ring_peg
object:
  asset: ring
  params: {major_radius: 0.3, tube_radius: 0.04, mass: 0.102}
  position: [0.25, 0.0, 0.7611755]            # hanging: peg axis at z = 1.0 m
  orientation: [0.0, 0.7071068, 0.0, 0.7071068]   # ring plane vertical, across the peg
obstacles:
  - asset: peg_hook
    params: {peg_length: 0.5, peg_radius: 0.02, knob_radius: 0.15, post_height: 1.0}
    position: [0.0, 0.0, 1.0]
simulate: {duration: 0.0}
