<?xml version="1.0"?>
<!-- A reaction-wheel inverted pendulum on a fixed pivot: a rod on a pivot at the ground, a
     brushless motor at its top spinning an aluminium wheel. The wheel motor is driven by axis 0 of
     an ODrive in current control; the pivot's encoder is read by the same board's axis 1, which
     drives nothing. Frames: x forward, y left, z up; the pendulum swings about y.
     Every number and its source is in robots/README.md. -->
<robot name="reaction_wheel">
  <link name="world"/>

  <link name="pendulum">
    <inertial>
      <!-- 0.15 kg rod of 0.25 m plus the 0.25 kg motor stator at 0.20 m:
           centre of mass (0.15 x 0.125 + 0.25 x 0.20) / 0.40 = 0.172 m above the pivot. -->
      <origin xyz="0 0 0.172" rpy="0 0 0"/>
      <mass value="0.40"/>
      <inertia ixx="0.00141" ixy="0" ixz="0" iyy="0.00141" iyz="0" izz="0.00005"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.125" rpy="0 0 0"/>
      <geometry><box size="0.02 0.02 0.25"/></geometry>
    </visual>
  </link>

  <link name="wheel">
    <inertial>
      <!-- 0.20 kg ring of 0.07 m mean radius on a light hub: I = m r^2 about the axle. -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.20"/>
      <inertia ixx="0.00049" ixy="0" ixz="0" iyy="0.00098" iyz="0" izz="0.00049"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.075" length="0.01"/></geometry>
    </visual>
  </link>

  <!-- The pivot is passive: nothing drives it, an encoder reads it. -->
  <joint name="pivot" type="continuous">
    <parent link="world"/>
    <child link="pendulum"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- The wheel motor: effort = 30 A current limit x 0.0306 N m/A (270 KV). -->
  <joint name="wheel" type="continuous">
    <parent link="pendulum"/>
    <child link="wheel"/>
    <origin xyz="0 0 0.20" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.918" velocity="280"/>
  </joint>
</robot>
