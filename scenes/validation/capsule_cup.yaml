# Validation: an elongated rigid body in an open cup (orientation matters in the search).
# A capsule (radius r = 0.03 m, cylinder 0.2 m, 0.2 kg) lies flat on the floor of a cup whose walls
# are H = 0.15 m high. Truth: m g H = 0.2 kg · 9.81 m/s² · 0.15 m = 0.2943 J. Exact: every chord of
# a capsule through its centre is at least 2r long, so while the centre is above a wall's footprint
# the vertical chord through it lies above the wall: the centre is at least H + r high (at rest: r).
# Tilting does not help; carrying it over flat attains the bound.
name: capsule_cup
object:
  asset: capsule
  params: {radius: 0.03, length: 0.2, mass: 0.2}
  position: [0.0, 0.0, 0.03]
  orientation: [0.0, 0.0, 0.3826834, 0.9238795]    # yawed 45°
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.15}
simulate: {duration: 0.0}
