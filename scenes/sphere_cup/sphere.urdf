<?xml version="1.0"?>
<robot name="sphere">
<link name="sphere">
<inertial>
<origin xyz="0 0 0" rpy="0 0 0"/>
<mass value="0.2"/>
<inertia ixx="0.0002" iyy="0.0002" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
</inertial>
<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry><material name="c"><color rgba="0.8 0.6 0.2 1"/></material></visual>
<collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
</link>
</robot>
