<?xml version="1.0"?>
<!-- Doggo balancing on its hind legs, as the report's planar 3-DOF model: the two hind legs
     move together and are lumped into one leg in the sagittal plane, pinned at the feet.
     The leg is one side of Doggo's five-bar: a 0.162 m shank (foot pin to knee) and a 0.09 m
     thigh (knee to hip), bent 10 degrees at the knee, with the motors at the knee (theta1) and
     the hip (theta2); phi is the body angle from vertical. The bend is in the joint origins'
     pitch, so zero joint angles are the standing posture: body upright, the whole centre of
     mass over the foot, the knee 9.7 mm ahead of the foot-hip line. Holding it takes
     0.260 N m (10.28 A) at the knee and none at the hip.
     Frames: x forward, y left, z up; each link frame sits on the joint that carries it.
     Every number and its source is in robots/README.md. -->
<robot name="doggo">
  <link name="world"/>

  <link name="shank">
    <inertial>
      <!-- both hind shanks: 2 x 0.06 kg rods of 0.162 m (I = m l^2 / 12) -->
      <origin xyz="0 0 0.081" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.00026244" ixy="0" ixz="0" iyy="0.00026244" iyz="0" izz="0.00001"/>
    </inertial>
  </link>

  <link name="thigh">
    <inertial>
      <!-- both hind thighs: 2 x 0.08 kg rods of 0.09 m -->
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <mass value="0.16"/>
      <inertia ixx="0.000108" ixy="0" ixz="0" iyy="0.000108" iyz="0" izz="0.00001"/>
    </inertial>
  </link>

  <link name="body">
    <inertial>
      <!-- 2.5 kg standing on end, centre of mass 0.15 m above the hip axis;
           a 0.10 x 0.20 x 0.40 m box about its centre. -->
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0417" ixy="0" ixz="0" iyy="0.0354" iyz="0" izz="0.0104"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.15" rpy="0 0 0"/>
      <geometry><box size="0.10 0.20 0.40"/></geometry>
    </visual>
  </link>

  <!-- The feet are pinned: a passive revolute joint to the ground. The shank leans 0.060170
       rad forward, the knee bends 0.174533 rad (10 degrees) back, the hip brings the body
       upright (0.060170 - 0.174533 + 0.114363 = 0). -->
  <joint name="foot" type="continuous">
    <parent link="world"/>
    <child link="shank"/>
    <origin xyz="0 0 0" rpy="0 0.060170 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <!-- Motors: effort = ODrive current limit 40 A / 39.5388 A per N m. -->
  <joint name="knee" type="revolute">
    <parent link="shank"/>
    <child link="thigh"/>
    <origin xyz="0 0 0.162" rpy="0 -0.174533 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1.0117" velocity="30"/>
  </joint>
  <joint name="hip" type="revolute">
    <parent link="thigh"/>
    <child link="body"/>
    <origin xyz="0 0 0.09" rpy="0 0.114363 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0" upper="2.0" effort="1.0117" velocity="30"/>
  </joint>
</robot>
