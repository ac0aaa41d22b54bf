<?xml version="1.0"?>
<!-- Made from r2_huge_radius.urdf by deleting its chassis <collision> (sed 28,31d): the wheels' 1e300 m cylinders alone make the footprint, which once overflowed the f32 convex hull (a panic). -->
<!--
  A small Mecanum-wheeled plume-tracing robot of the kind in Okajima et al. 2021, section 6.1
  (figure 14a: Arduino Mega, motor drivers, Bluetooth module, 3.7 V cells, a MiCS5524 breakout
  "attached in front of the robot", four Mecanum wheels).
  The paper gives no dimensions. These are [ours], taken from the common 60 mm Mecanum-wheel
  Arduino kits such a robot is built from:
    chassis     0.20 m long x 0.15 m wide x 0.06 m high plate stack, 1.00 kg (board, drivers, cells)
    wheels      radius 0.030 m (60 mm Mecanum), width 0.030 m, 0.060 kg each
    wheel axles at x = +-0.070 m (wheelbase 0.14 m), y = +-0.095 m (track 0.19 m)
    gas sensor  0.12 m ahead of the chassis centre, 0.03 m above the floor, 0.010 kg
  Frame: x forward, y left, z up (REP 103). Units: metres, kilograms, kg m^2.
  Mecanum parameters URDF cannot hold (roller angle, friction, motors, PWM calibration) live in
  mecanum.toml beside this file.
-->
<robot name="cpt_mecanum">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="1.0"/>
      <!-- solid box 0.20 x 0.15 x 0.06: I = m (b^2 + c^2) / 12 ... -->
      <inertia ixx="0.002175" ixy="0" ixz="0" iyy="0.003633" iyz="0" izz="0.005208"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><box size="0.20 0.15 0.06"/></geometry>
    </visual>
  </link>

  <link name="wheel_fl">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="2.7e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1e300" length="0.030"/></geometry>
    </collision>
  </link>
  <link name="wheel_fr">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="2.7e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1e300" length="0.030"/></geometry>
    </collision>
  </link>
  <link name="wheel_rl">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="2.7e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1e300" length="0.030"/></geometry>
    </collision>
  </link>
  <link name="wheel_rr">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <mass value="0.06"/>
      <inertia ixx="1.8e-5" ixy="0" ixz="0" iyy="1.8e-5" iyz="0" izz="2.7e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="1e300" length="0.030"/></geometry>
    </collision>
  </link>

  <link name="gas_sensor">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1e-7" ixy="0" ixz="0" iyy="1e-7" iyz="0" izz="1e-7"/>
    </inertial>
    <visual>
      <geometry><box size="0.02 0.02 0.005"/></geometry>
    </visual>
  </link>

  <joint name="wheel_fl_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_fl"/>
    <origin xyz="0.070 0.095 0.030" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_fr_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_fr"/>
    <origin xyz="0.070 -0.095 0.030" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_rl_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rl"/>
    <origin xyz="-0.070 0.095 0.030" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="wheel_rr_joint" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_rr"/>
    <origin xyz="-0.070 -0.095 0.030" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="gas_sensor_joint" type="fixed">
    <parent link="base_link"/>
    <child link="gas_sensor"/>
    <origin xyz="0.120 0 0.030" rpy="0 0 0"/>
  </joint>
</robot>
