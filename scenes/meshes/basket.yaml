# A cube in an open square basket with a rectangular notch in one wall; the basket is one
# voxel-built OBJ (scenes/meshes/basket.obj, 6,744 triangles, written by make_meshes.py): floor
# top at z = 0, inner floor 0.20 × 0.20 m, walls 0.02 m thick with their tops at z = 0.12 m, and
# a notch in the +x wall 0.08 m wide (1 cm wider than the cube on each side) down to a sill at
# z = 0.05 m.
#
# Truth: m g h_s = 0.1 kg · 9.81 m/s² · 0.05 m = 0.04905 J. Every chord of a cube through its
# centre is at least its edge a = 0.06 m long. To leave, the centre must cross the walls'
# footprint (a closed ring around the inner floor); while it is above the wall, the vertical
# chord through it must clear the wall's solid, which reaches up to the sill (z = 0.05) in the
# notch and to z = 0.12 elsewhere, so the centre is then at least a/2 above the sill. At rest it
# is a/2 above the floor: the lift is at least h_s = 0.05 m, and sliding flat over the sill
# (square to the notch: 0.06 m of cube in 0.08 m of notch) costs exactly that. Over a full wall it
# would cost m g · 0.12 m = 0.1177 J. A correct upper bound is never below the truth by more
# than m g · collision tolerance (0.98 mJ at 1 mm).
name: basket
gravity: 9.81
object:
  asset: box
  params: {size_x: 0.06, size_y: 0.06, size_z: 0.06, mass: 0.1}   # m, kg
  position: [0.0, 0.0, 0.03]           # resting on the floor (floor top at z = 0)
obstacles:
  - mesh: basket.obj
    name: basket
simulate: {duration: 0.0}              # static: analyse the given pose only
analyze: {planners: [bitstar, incremental], runs: 3, time_limit: 10}
