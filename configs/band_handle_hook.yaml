# A handbag's handle hanging on a hook: a closed chain loop (an inextensible band: its 8 points
# may come closer, never farther than 0.05 m apart — a strap of links 0.4 m round, 50 g, 3 mm
# thick) hanging in the bend of a J hook (asset `hook`: bend radius R_b = 0.04 m, tube radius
# 8 mm, a tip rising 0.08 m with a small barb). The start is the loop's least-energy hanging
# shape over the bend's lowest point, found numerically (the strap folded: its top segment over
# the tube, both strands straight down, 0.3 mm clear of the tube).
# Hand estimate (stages/band_truths.py, handle_hook_estimate): lift the loop, keeping its shape,
# from the bend's lowest point over the tip's top: its shape fits round the tip's round top as it
# fits round the tube at the bend (the tube is r = 8 mm there too; at the bend's lowest vertex
# it is 2 % taller, r / cos(π/16)), so it rises centre to centre by tip_length + R_b = 0.12 m:
# E ≈ 0.05 kg · 9.81 m/s² · 0.12 m = 0.05886 J; over the shank (0.3 m) it would cost more. An
# estimate: the loop may change its shape on the way (within a few tenths of a mm of height).
name: band_handle_hook
gravity: 9.81
object:
  band:
    points:                          # m: in the plane x = 0, round the bend's lowest point
      - [0.0, -0.0324491, 0.4553797]
      - [0.0, -0.0324492, 0.4053897]
      - [0.0, -0.0324492, 0.3553997]
      - [0.0, -0.0324492, 0.3054097]
      - [0.0, 0.0114567, 0.3293111]
      - [0.0, 0.0114567, 0.3793011]
      - [0.0, 0.0114567, 0.4292911]
      - [0.0, 0.0114567, 0.4792811]
    closed: true
    inextensible: true               # a chain of links: no segment longer than its rest length
    rest_length: 0.05                # m
    radius: 0.003                    # m
    mass: 0.05                       # kg
obstacles:
  - asset: hook
    params: {bend_radius: 0.04, tube_radius: 0.008, shank_length: 0.3, tip_length: 0.08,
             barb_length: 0.015, segments: 8}   # m
    position: [0.0, 0.0, 0.5]        # centre of the bend, m: its lowest point is at z = 0.46 m
    name: hook
simulate: {duration: 0.0}            # static: analyse the given start
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 30}
