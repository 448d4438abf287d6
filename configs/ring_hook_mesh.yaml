# The ring-hook scene (paper, Fig. 1 top) with ring and hook given as triangle meshes, the way a
# CAD export gives them: scenes/meshes/torus.obj (one closed surface, 4,608 triangles) and
# scenes/meshes/j_hook.obj in a plain URDF (5,712 triangles), written by
# scenes/meshes/make_meshes.py. softfix decomposes both into convex pieces with CoACD the first
# time it loads them (a few minutes; cached in ~/.cache/softfix afterwards).
name: ring_hook_mesh
gravity: 9.81                     # m/s², along -z
object:
  mesh: ../scenes/meshes/torus.obj    # centre-line radius 0.3 m, tube radius 0.04 m
  mass: 0.102                     # kg (1 N at g = 9.81 m/s²), spread over the torus's volume
  position: [0.17, 0.0, 2.0]      # base centre of mass, m: above the tip of the hook
  orientation: [0.0, 0.5, 0.0, 0.8660254]   # tilted 60° about y, so the tip pierces the hole
obstacles:
  - urdf: ../scenes/meshes/j_hook.urdf      # bend radius 0.15 m, tube radius 0.03 m
    position: [0.0, 0.0, 1.0]     # centre of the bend, m
    name: hook
    # The barb's curl leaves a hole of 5 mm radius inside it that convex pieces bridge (CoACD's
    # stand 3.4 mm into it at every threshold tried, down to 143 pieces); no ring gets near it,
    # so the limit is raised from the default 2 mm to 4 mm for the hook (its bend, where the ring
    # hangs, stays within 2 mm).
    collision: {max_bulge: 0.004}
simulate: {duration: 4.0, frames: 100}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 120}
