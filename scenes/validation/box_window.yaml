# Validation: an elongated box that must turn to escape through a window (orientation matters).
# The 0.2 × 0.06 × 0.04 m box (0.2 kg) lies flat on the floor with its long axis along y. The
# walls are 0.25 m high and 0.02 m thick; the +x wall has a window 0.14 m wide and 0.058 m high
# whose sill is s = 0.08 m above the floor. The box fits through only lying flat and long axis
# first (0.2 m > 0.14 m wide; on edge 0.06 m > 0.058 m high), so it must yaw 90° inside the cup
# (its 0.209 m diagonal fits in the 0.3 m cup) and rise until its bottom clears the sill.
# Truth: m g s = 0.2 kg · 9.81 m/s² · 0.08 m = 0.15696 J. Exact: every chord of a box through its
# centre is at least its smallest edge b = 0.04 m long. While the centre is above the wall's
# footprint, the vertical chord through it must fit in the window, so the centre is at least
# s + b/2 high (or H + b/2 over the wall); at rest it is b/2 high. Sliding through flat attains it.
name: box_window
object:
  asset: box
  params: {size_x: 0.2, size_y: 0.06, size_z: 0.04, mass: 0.2}
  position: [0.0, 0.0, 0.02]
  orientation: [0.0, 0.0, 0.7071068, 0.7071068]    # yawed 90°: long axis along y
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.25, wall_thickness: 0.02,
             window_width: 0.14, window_bottom: 0.08, window_height: 0.058}
simulate: {duration: 0.0}
