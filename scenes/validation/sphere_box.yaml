# Validation: a sphere in a closed box (a cup with a lid): a cage.
# Truth: +inf. No escape path exists at any energy.
name: sphere_box
object:
  asset: sphere
  params: {radius: 0.05, mass: 0.2}
  position: [0.0, 0.0, 0.05]
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.15}
  - asset: plate                      # lid: top face at z = 0.17 m, 0.02 m thick, on the walls
    params: {width: 0.34, thickness: 0.02}
    position: [0.0, 0.0, 0.17]
    name: lid
simulate: {duration: 0.0}
