# A bar in a closed box whose lid has a slot: it must turn by 90° to get out. The box is one
# voxel-built OBJ (scenes/meshes/slot_box.obj, 16,240 triangles, written by make_meshes.py):
# floor top at z = 0, inner floor 0.30 × 0.30 m, walls 0.02 m thick, a lid from z = 0.15 to
# 0.17 m with a slot 0.10 m along x and 0.26 m along y. The bar (0.24 × 0.06 × 0.04 m, 0.03 kg)
# lies on the floor along x; it passes the slot only turned to within about ±9.5° of the y axis
# (0.24 sin θ + 0.06 cos θ ≤ 0.10), lying flat.
#
# Truth: m g (H + t) = 0.03 kg · 9.81 m/s² · 0.17 m = 0.050031 J (H = 0.15 m inner height,
# t = 0.02 m lid). The box is closed but for the slot, so at the moment the bar's last point
# leaves the slot the whole bar lies above the lid's top face z = 0.17 (a straight piece of bar
# reaching from the slot's rim to anywhere lower outside would pass through the lid). Every
# chord of the bar through its centre is at least its smallest edge, 0.04 m, so its centre is
# then at least 0.02 m above z = 0.17 — 0.17 m above where it rested (0.02 m above the floor).
# Turned and flat it gets out at just that. A correct upper bound is never below the truth by
# more than m g · collision tolerance (0.29 mJ at 1 mm).
name: slot_box
gravity: 9.81
object:
  asset: box
  params: {size_x: 0.24, size_y: 0.06, size_z: 0.04, mass: 0.03}  # m, kg
  position: [0.0, 0.0, 0.02]           # lying on the floor along x
obstacles:
  - mesh: slot_box.obj
    name: box
simulate: {duration: 0.0}              # static: analyse the given pose only
analyze: {planners: [bitstar, incremental], runs: 3, time_limit: 10}
