# Validation: an articulated chain lying on an open plate.
# Truth: 0 J. It can slide off sideways at constant height and fall: no energy rise is needed.
name: chain_plate
object:
  asset: chain
  params: {links: 4, link_length: 0.1, radius: 0.015, mass: 0.2}
  position: [0.0, 0.0, 0.015]
  stiffness: 0.1
obstacles:
  - asset: plate
    params: {width: 0.6}
simulate: {duration: 0.0}
