# Validation: a sphere in a cup whose +x wall has a notch wider than the sphere.
# Truth: m g (H - d). The notch (0.14 m wide > 0.10 m diameter, d = 0.08 m deep) is the lowest
# pass: the centre rises from r above the floor to r above the notch's sill at H - d = 0.07 m:
# 0.2 kg · 9.81 m/s² · 0.07 m = 0.13734 J (over a full wall it would cost 0.2943 J).
name: sphere_notched_cup
object:
  asset: sphere
  params: {radius: 0.05, mass: 0.2}
  position: [-0.05, 0.05, 0.05]
obstacles:
  - asset: cup
    params: {inner_width: 0.3, wall_height: 0.15, notch_width: 0.14, notch_depth: 0.08}
simulate: {duration: 0.0}
