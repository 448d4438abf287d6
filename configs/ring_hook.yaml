# A rigid ring weighing 1 N falls onto a fixed J-shaped fish hook and is caught (paper, Fig. 1 top).
name: ring_hook
gravity: 9.81                     # m/s², along -z
object:
  asset: ring
  params: {major_radius: 0.3, tube_radius: 0.04, mass: 0.102}   # m, m, kg (0.102 kg · 9.81 m/s² = 1 N)
  position: [0.17, 0.0, 2.0]      # base centre of mass, m: above the tip of the hook
  orientation: [0.0, 0.5, 0.0, 0.8660254]   # tilted 60° about y, so the tip pierces the hole
obstacles:
  - asset: hook
    params: {bend_radius: 0.15, tube_radius: 0.03, shank_length: 1.2, tip_length: 0.7, barb_length: 0.06}
    position: [0.0, 0.0, 1.0]     # centre of the bend, m
    orientation: [0.0, 0.0, 0.0, 1.0]
simulate: {duration: 4.0, frames: 100}
analyze: {planners: [bitstar, incremental], runs: 5, time_limit: 120}
