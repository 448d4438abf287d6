# A sphere resting in an open square cup: a static analytic scene.
# Escape energy = m g H: the sphere must roll over a wall of height H above the floor
# (its centre rises from r above the floor to r above the wall's top edge).
# m = 0.2 kg, g = 9.81 m/s², H = 0.15 m  →  0.2943 J.
name: sphere_cup
gravity: 9.81
object:
  urdf: ../scenes/sphere_cup/sphere.urdf     # radius 0.05 m, mass 0.2 kg
  position: [0.0, 0.0, 0.05]                 # resting on the floor (floor top at z = 0)
obstacles:
  - urdf: ../scenes/sphere_cup/cup.urdf      # inner width 0.3 m, walls 0.15 m high
    position: [0.0, 0.0, 0.0]
simulate: {duration: 0.0}                    # static: analyse the given pose only
analyze: {planners: [bitstar, incremental], runs: 3, time_limit: 10}
