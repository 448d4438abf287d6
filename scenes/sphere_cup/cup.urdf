<?xml version="1.0"?>
<robot name="cup">
<link name="cup">
<inertial>
<origin xyz="0 0 0" rpy="0 0 0"/>
<mass value="1"/>
<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
</inertial>
<visual><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><box size="0.34 0.34 0.02"/></geometry><material name="c"><color rgba="0.55 0.6 0.65 1"/></material></visual>
<collision><origin xyz="0 0 -0.01" rpy="0 0 0"/><geometry><box size="0.34 0.34 0.02"/></geometry></collision>
<visual><origin xyz="-0.16 0 0.075" rpy="0 0 0"/><geometry><box size="0.02 0.34 0.15"/></geometry><material name="c"><color rgba="0.55 0.6 0.65 1"/></material></visual>
<collision><origin xyz="-0.16 0 0.075" rpy="0 0 0"/><geometry><box size="0.02 0.34 0.15"/></geometry></collision>
<visual><origin xyz="0 0.16 0.075" rpy="0 0 0"/><geometry><box size="0.34 0.02 0.15"/></geometry><material name="c"><color rgba="0.55 0.6 0.65 1"/></material></visual>
<collision><origin xyz="0 0.16 0.075" rpy="0 0 0"/><geometry><box size="0.34 0.02 0.15"/></geometry></collision>
<visual><origin xyz="0 -0.16 0.075" rpy="0 0 0"/><geometry><box size="0.34 0.02 0.15"/></geometry><material name="c"><color rgba="0.55 0.6 0.65 1"/></material></visual>
<collision><origin xyz="0 -0.16 0.075" rpy="0 0 0"/><geometry><box size="0.34 0.02 0.15"/></geometry></collision>
<visual><origin xyz="0.16 0 0.075" rpy="0 0 0"/><geometry><box size="0.02 0.34 0.15"/></geometry><material name="c"><color rgba="0.55 0.6 0.65 1"/></material></visual>
<collision><origin xyz="0.16 0 0.075" rpy="0 0 0"/><geometry><box size="0.02 0.34 0.15"/></geometry></collision>
</link>
</robot>
