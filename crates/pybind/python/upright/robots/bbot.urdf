<?xml version="1.0"?>
<!-- Bbot: a two-wheeled balancing robot (legs locked at start, so body and legs are one link).
     Frame: x forward, y left, z up; the body frame sits on the wheel axle.
     Every number and its source is in robots/README.md. -->
<robot name="bbot">
  <link name="body">
    <inertial>
      <!-- 1.2 kg (Raspberry Pi, battery, IMU, two leg servos and frame), centre of mass 0.10 m
           above the axle; inertia of a 0.10 x 0.16 x 0.20 m box about its centre. -->
      <origin xyz="0 0 0.10" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00656" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.00356"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10" rpy="0 0 0"/>
      <geometry><box size="0.10 0.16 0.20"/></geometry>
    </visual>
  </link>

  <link name="wheel_left">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <!-- thin disc of radius 0.04 m: I_axle = m r^2 / 2, I_diameter = m r^2 / 4 -->
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00004" iyz="0" izz="0.00002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </visual>
    <!-- A sphere of the wheel's radius: a single smooth rolling contact on flat ground. -->
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>

  <link name="wheel_right">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00004" iyz="0" izz="0.00002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
    </collision>
  </link>

  <!-- XM430-W210 at 12 V: stall torque 3.0 N m, no-load speed 77 rpm = 8.06 rad/s. -->
  <joint name="wheel_left_joint" type="continuous">
    <parent link="body"/>
    <child link="wheel_left"/>
    <origin xyz="0 0.10 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="3.0" velocity="8.06"/>
  </joint>
  <joint name="wheel_right_joint" type="continuous">
    <parent link="body"/>
    <child link="wheel_right"/>
    <origin xyz="0 -0.10 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="3.0" velocity="8.06"/>
  </joint>
</robot>
