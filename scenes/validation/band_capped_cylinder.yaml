# Validation: a massless closed elastic band round a post with a tall round cap (a band of
# zero mass: only its springs count). The band (6 points, k = 5 N/m, rest length 0.02 m per
# segment, radius r = 0.002 m) lies slack round the post (radius 0.01 m) 0.05 m above the base
# plate: start energy 0 J. The cap is a vertical capsule of radius R_c = 0.06 m whose cylindrical
# part is h = 0.24 m long, on the plate 0.5 m wide. To come off, the band must pass the cap.
# Truth: E* = N ½ k ((2 N ρ tan(π/N) − N ℓ₀) / N)², ρ = R_c + r = 0.062 m:
# 6 · ½ · 5 N/m · (0.0715914 − 0.02 m)² = 0.0399251 J (softfix_cli/stages/band_truths.py,
# capped_band_truth, with the proof). In words: while the band's length stays below the
# circumscribed hexagon's perimeter P = 0.42955 m it spans less than h in height, so when it
# first reaches the cylinder's top all of it lies beside the cylinder, and still wound round the
# post its projection must enclose the disc of radius ρ: a hexagon at least P long, and equal
# stretches cost least. The cap must be tall (h ≥ P/2, plate ≥ P): over a thin disc the band
# flips off more cheaply. A capsule, not a URDF cylinder, so that the cap is exactly round
# (PyBullet loads a URDF cylinder as a 32-gon prism, 0.5 % narrower between its vertices).
# A correct upper bound is never below the truth for ρ − τ (τ the collision tolerance):
# 0.0395685 J at τ = 0.2 mm, hence the tolerance set below (at 1 mm: 0.0381580 J, 4.4 % low).
name: band_capped_cylinder
object:
  band:
    points:                          # a regular hexagon of circumradius 0.018 m round the post
      - [0.018, 0.0, 0.05]
      - [0.009, 0.0155885, 0.05]
      - [-0.009, 0.0155885, 0.05]
      - [-0.018, 0.0, 0.05]
      - [-0.009, -0.0155885, 0.05]
      - [0.009, -0.0155885, 0.05]
    closed: true
    stiffness: 5.0                   # N/m
    rest_length: 0.02                # m per segment: sides of 0.018 m are slack
    radius: 0.002                    # m
    mass: 0.0                        # kg: no gravity energy
obstacles:
  - asset: capped_post
    params: {plate_width: 0.5, plate_thickness: 0.02, post_radius: 0.01, post_height: 0.1,
             cap_radius: 0.06, cap_height: 0.24}   # m; the cap's cylinder spans z = 0.16 … 0.40 m
    name: post
simulate: {duration: 0.0}
analyze: {collision_tolerance: 0.0002}
