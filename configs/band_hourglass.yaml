# A rubber band round the waist of an hourglass (the authors' band test; for their "escape energy
# against the number of control points" study, softfix_cli.scene.band_shapes.band_variant(scene, n)
# remakes the band with n = 3 … 9 points: a regular n-gon at the waist with the same total rest
# length). The hourglass (scenes/meshes/hourglass.obj, written by make_meshes.py) is a fixed
# obstacle standing free: two convex cone frustums, rims of radius R = 0.05 m at z = 0.05 m and
# 0.35 m, meeting at a waist of radius 0.015 m at z = 0.2 m. Each frustum is one convex mesh
# piece — exact up to its 64 sides (the rim's polygon is within 0.06 mm of the circle) and
# PyBullet's hull snapping (~0.03 mm), its hidden 1 mm margin taken back — because no primitive
# is a cone: stacked cylinders or capsules would give the band grooves to sit in.
# The band: 6 points, 0.21 m of rest length in all (a hexagon 0.21 m round at the waist, at rest
# and clear of it; a triangle as long would still clear it by 3 mm), 5 g, k = 25 N/m, radius
# 2 mm. It comes off over a rim by stretching round it.
# Hand estimate (stages/band_truths.py, hourglass_estimate): passing a rim as the horizontal
# hexagon whose sides touch the circle of radius R + r = 0.052 m takes 6 · ½ · 25 N/m ·
# ((0.360267 − 0.21 m)/6)² = 0.047042 J of stretch; over the bottom rim the band sinks 0.15 m
# (−0.005 kg · 9.81 m/s² · 0.15 m = −0.007358 J): 0.039684 J; over the top it would rise:
# 0.054399 J. Escape ≈ 0.0397 J, over the bottom rim. An estimate, not a truth: tilting or
# peeling over a rim one side first may cost less.
name: band_hourglass
gravity: 9.81
object:
  band:
    points:                          # a regular hexagon, perimeter 0.21 m, at the waist
      - [0.035, 0.0, 0.2]
      - [0.0175, 0.0303109, 0.2]
      - [-0.0175, 0.0303109, 0.2]
      - [-0.035, 0.0, 0.2]
      - [-0.0175, -0.0303109, 0.2]
      - [0.0175, -0.0303109, 0.2]
    closed: true
    stiffness: 25.0                  # N/m
    rest_length: 0.035               # m per segment (0.21 m in all)
    radius: 0.002                    # m
    mass: 0.005                      # kg
obstacles:
  - mesh: ../scenes/meshes/hourglass.obj
    position: [0.0, 0.0, 0.2]        # the waist, m
    name: hourglass
simulate: {duration: 0.0}            # static: analyse the given start
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30}
