# Validation: PyBullet's own files, as a PyBullet user would drop them — pybullet_data's
# sphere_small.urdf (r = 0.03 m, 0.1 kg) resting on the floor of tray/traybox.urdf (a fixed body
# written the URDF way: mass 0, zero inertia; found through the fallback to pybullet_data).
# The tray: a 0.6 × 0.6 × 0.02 m floor box centred at z = 0.005 m (top at z_floor = 0.015 m) and
# four 0.02 × 0.6 × 0.15 m walls centred 0.25 m out at z = 0.059 m, each turned outward by
# θ = 0.575469961 rad about its long axis, meeting at the corners. A wall's highest points form
# its inner top edge, at z_top = 0.059 + 0.01 sin θ + 0.075 cos θ = 0.127371 m (the corner of
# the 0.02 × 0.15 m section nearest the tray's inside), x_e = 0.25 − 0.01 cos θ + 0.075 sin θ =
# 0.282428 m out. Truth: m g (z_top + r − z_rest), z_rest = z_floor + r. Leaving the tray, the
# centre must cross the vertical plane x = x_e (or a wall's like it) with |y| ≤ x_e; below
# z_top that plane lies in the wall or under its overhang, which the basin does not reach without
# passing through the wall, so the centre crosses at a height z ≥ z_top, where the edge is the
# nearest point of the wall: z − z_top ≥ r. Lifted to z_top + r the sphere rolls over the edge
# and falls outside: 0.1 kg · 9.81 m/s² · (0.127371 + 0.03 − 0.045) m = 0.110277 J.
name: sphere_tray
object:
  urdf: sphere_small.urdf
  position: [0.02, -0.01, 0.045]       # resting on the floor (z_floor + r)
obstacles:
  - urdf: tray/traybox.urdf
simulate: {duration: 0.0}
