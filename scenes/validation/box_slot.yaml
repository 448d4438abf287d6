# Validation: a flat box lying in a closed box whose lid has a slot — it must turn to get out.
# The box (0.2 × 0.06 × 0.04 m, 0.2 kg) lies on the floor with its long side along x; the lid's
# slot (0.26 m along y, 0.09 m along x) takes it only turned by 90° about z (within about ±8°),
# flat. Truth: m g (H + t). Wherever and however the box leaves the slot, at the moment its lowest
# point passes the lid's top face (H + t above the floor, H = 0.15 m wall, t = 0.02 m lid) its
# centre is at least half its smallest edge (0.02 m) higher — exactly where it rested above the
# floor; turned and flat it gets out at just that: 0.2 kg · 9.81 m/s² · 0.17 m = 0.33354 J. (It
# then slides off the lid and falls.)
name: box_slot
object:
  asset: box
  params: {size_x: 0.2, size_y: 0.06, size_z: 0.04, mass: 0.2}
  position: [0.0, 0.0, 0.02]          # lying on the floor (floor top at z = 0)
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.15}
  - asset: plate                      # lid: top face at z = 0.17 m, 0.02 m thick, on the walls
    params: {width: 0.34, thickness: 0.02, slot_length: 0.26, slot_width: 0.09}
    position: [0.0, 0.0, 0.17]
    name: lid
simulate: {duration: 0.0}
