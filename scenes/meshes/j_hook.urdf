<?xml version="1.0"?>
<!-- The J-shaped hook of configs/ring_hook_mesh.yaml as a user's URDF: one link whose visual and
     collision geometry is the single triangle mesh j_hook.obj (a fixed obstacle: the mass is unused).
     softfix decomposes the non-convex collision mesh into convex pieces itself. -->
<robot name="j_hook">
  <link name="hook">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry><mesh filename="j_hook.obj"/></geometry>
      <material name="steel"><color rgba="0.55 0.6 0.65 1"/></material>
    </visual>
    <collision>
      <geometry><mesh filename="j_hook.obj"/></geometry>
    </collision>
  </link>
</robot>
