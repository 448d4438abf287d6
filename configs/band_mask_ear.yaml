# A face mask's elastic ear loop hooked behind an ear. The ear (asset `ear`): a head block whose
# side face is the plane y = 0, an ear root (a capsule of radius 4 mm) standing 12 mm out of it,
# and the pinna, a plate 8 mm thick parallel to the head (inner face at y = 0.012 m, outer face at
# y = 0.020 m) reaching from x = 0.01 m back to x_b = −0.05 m and 0.07 m tall. The band's ends are
# fixed in front of the ear, where the mask holds them, at x = 0.03 m, z = ±0.045 m, and out at
# y = 0.025 m — beyond the ear's outer face by more than the band's radius and the collision
# tolerance, as the goal region of an open band needs (every point, ends included, beyond one
# face of the obstacles' box: here the +y face, off the ear). Between them 6 free points run
# into the crease in front of the pinna's front edge and round the back of the root, every
# segment at its rest length (0.13697 m in all): start energy M g z̄ = 0 J (the points' mean
# height is 0). Band: k = 50 N/m, radius 2 mm, 2 g.
# Hand estimate: to come off, the two places where the band passes the pinna's edge must meet
# behind it: over the top and bottom back corners, the band then runs from each end to the
# corner (x_b − r, z = ±(0.035 + r)) and down the back: L* = 2 · 0.082879 + 0.074 = 0.239759 m,
# so E ≈ 7 · ½ · 50 N/m · ((0.239759 − 0.136969 m)/7)² = 0.03773 J (gravity: the points'
# mean height stays 0). An estimate (band_truths.mask_ear_estimate): the band cuts the
# corners' rounding slightly and may tilt, so the least is somewhat lower.
name: band_mask_ear
gravity: 9.81
object:
  band:
    closed: false
    ends: [[0.03, 0.025, 0.045], [0.03, 0.025, -0.045]]   # m, held by the mask
    points:                          # m: into the crease, round the back of the root
      - [0.014, 0.006, 0.012]
      - [0.0, 0.006, 0.0085]
      - [-0.0073612, 0.006, 0.00425]
      - [-0.0073612, 0.006, -0.00425]
      - [0.0, 0.006, -0.0085]
      - [0.014, 0.006, -0.012]
    stiffness: 50.0                  # N/m
    rest_length: [0.0413038, 0.0144309, 0.0085, 0.0085, 0.0085, 0.0144309, 0.0413038]   # m: the start's
    radius: 0.002                    # m
    mass: 0.002                      # kg
obstacles:
  - asset: ear
    params: {head_width: 0.2, head_depth: 0.12, head_height: 0.2, stem_radius: 0.004, gap: 0.012,
             pinna_front: 0.01, pinna_length: 0.06, pinna_height: 0.07, pinna_thickness: 0.008}   # m
    name: ear
simulate: {duration: 0.0}            # static: analyse the given start
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30}
camera: {target: [0.0, 0.015, 0.0], distance: 0.2, yaw: 150, pitch: -35}   # m, m, degrees: the ear from behind
