<?xml version="1.0"?>
<!-- A cart-pole on a belt: a cart on a 0.8 m rail, pulled by a belt whose pulley is turned by a
     Dynamixel XM430-W210 in current mode, and a pole on a free pivot on the cart whose angle is
     read by a second XM430 with its torque off (its encoder as the pivot's bearing).
     Frames: x along the rail, y left, z up; the pole swings about y.
     Every number and its source is in robots/README.md. -->
<robot name="cartpole">
  <link name="world"/>

  <link name="cart">
    <inertial>
      <!-- carriage, bearings and the pivot servo (XM430, 0.082 kg) -->
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.60"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0005"/>
    </inertial>
    <visual>
      <geometry><box size="0.10 0.08 0.04"/></geometry>
    </visual>
  </link>

  <link name="pole">
    <inertial>
      <!-- 0.15 kg aluminium tube of 0.50 m: I = m l^2 / 12 about its centre. -->
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.003125" ixy="0" ixz="0" iyy="0.003125" iyz="0" izz="0.00001"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.006" length="0.50"/></geometry>
    </visual>
  </link>

  <!-- The belt drive: 0.05 m pulley on the XM430, so 3.0 N m stall is 60 N on the cart. -->
  <joint name="cart" type="prismatic">
    <parent link="world"/>
    <child link="cart"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.4" upper="0.4" effort="60" velocity="0.4"/>
  </joint>
  <!-- The pole's pivot: passive, read by the torque-off servo. -->
  <joint name="pole" type="continuous">
    <parent link="cart"/>
    <child link="pole"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
</robot>
