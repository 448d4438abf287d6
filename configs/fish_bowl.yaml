# A deformable fish (12 capsule links, 11 sprung joints) falls onto the rim of a fixed bowl and
# slides in (paper, Fig. 1 bottom).
name: fish_bowl
gravity: 9.81                     # m/s², along -z
object:
  asset: fish
  params: {links: 12, length: 0.3, mass: 0.1, head_radius: 0.012, tail_radius: 0.004}   # m, kg
  position: [-0.06, 0.0, 0.30]    # head (base link) centre of mass, m; the tail reaches over the rim
  orientation: [0.0, 0.0, 0.0, 1.0]   # body along +x, outward over the rim
  stiffness: 0.02                 # N·m/rad at every joint
  joint_limit: 0.5                # rad
obstacles:
  - asset: bowl
    params: {radius: 0.25, depth: 0.12, thickness: 0.01, rings: 6, rim_radius: 0.01}
    position: [0.0, 0.0, 0.0]     # lowest point of the inner surface, m
simulate: {duration: 1.5, frames: 60, time_step: 0.0005, joint_damping: 0.0002}   # s, -, s (2 kHz: the light links need it), N·m·s/rad
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 120}
