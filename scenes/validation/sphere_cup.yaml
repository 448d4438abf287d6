# Validation: a sphere resting on the floor of an open cup.
# Truth: m g H. The sphere must roll over a wall top edge; its centre then passes r above that
# edge, i.e. H higher than at rest (r above the floor): 0.2 kg · 9.81 m/s² · 0.15 m = 0.2943 J.
name: sphere_cup
object:
  asset: sphere
  params: {radius: 0.05, mass: 0.2}
  position: [0.0, 0.0, 0.05]
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.15}
simulate: {duration: 0.0}
