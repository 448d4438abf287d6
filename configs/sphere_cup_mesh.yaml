# A sphere resting in an open round cup given as one closed, non-convex triangle mesh (a static
# analytic scene). softfix decomposes the mesh into convex pieces itself (CoACD, about 10 s the
# first time; cached). Escape energy = m g H: the sphere must roll over the wall, whose flat top
# is H = 0.15 m above the floor: 0.2 kg · 9.81 m/s² · 0.15 m = 0.2943 J.
name: sphere_cup_mesh
gravity: 9.81
object:
  asset: sphere
  params: {radius: 0.05, mass: 0.2}    # m, kg
  position: [0.0, 0.0, 0.05]           # resting on the floor (floor top at z = 0)
obstacles:
  - mesh: ../scenes/meshes/round_cup.obj   # inner radius 0.15 m, wall top at z = 0.15 m
    name: cup
simulate: {duration: 0.0}              # static: analyse the given pose only
analyze: {planners: [bitstar, incremental], runs: 3, time_limit: 10}
