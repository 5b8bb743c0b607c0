<?xml version="1.0"?>
<!-- firmopt RealHand L6 (right). Kinematics (joint names, origins, axes, limits, mimic ratios)
     follow the RealHand L6 ROS 2 description (coenwerem/realhand_l6_ros2, xacro side:=right);
     masses are firmopt estimates for a 6-actuator hand (~0.48 kg; the reference URDF sums to
     0.11 kg); inertias come from the firmopt primitives in hand.toml (uniform density). -->
<robot name="realhand_l6_right">
  <link name="hand_base_link">
    <inertial>
      <origin xyz="-0.000232703 -0.000232703 0.0478173" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="3.8067e-04" ixy="-1.4088e-09" ixz="2.5922e-07" iyy="2.7185e-04" iyz="2.5922e-07" izz="1.9163e-04"/>
    </inertial>
  </link>
  <link name="thumb_metacarpals_base2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="thumb_metacarpals">
    <inertial>
      <origin xyz="0.0015 0 0.02" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="6.9700e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="8.0100e-06" iyz="0.0000e+00" izz="3.4600e-06"/>
    </inertial>
  </link>
  <link name="thumb_distal">
    <inertial>
      <origin xyz="-0.0055 0 0.020701" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="2.7393e-06" ixy="0.0000e+00" ixz="1.1755e-38" iyy="2.7393e-06" iyz="0.0000e+00" izz="2.0604e-07"/>
    </inertial>
  </link>
  <link name="index_proximal">
    <inertial>
      <origin xyz="-0.0031 0 0.0173" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.9633e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.9633e-06" iyz="0.0000e+00" izz="2.9689e-07"/>
    </inertial>
  </link>
  <link name="index_distal">
    <inertial>
      <origin xyz="0.00597446 0 0.0165232" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0591e-06" ixy="0.0000e+00" ixz="-3.3384e-07" iyy="1.1785e-06" iyz="0.0000e+00" izz="2.4480e-07"/>
    </inertial>
  </link>
  <link name="middle_proximal">
    <inertial>
      <origin xyz="-0.0031 0 0.0173" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.9633e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.9633e-06" iyz="0.0000e+00" izz="2.9689e-07"/>
    </inertial>
  </link>
  <link name="middle_distal">
    <inertial>
      <origin xyz="0.00597446 0 0.0165232" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0591e-06" ixy="0.0000e+00" ixz="-3.3384e-07" iyy="1.1785e-06" iyz="0.0000e+00" izz="2.4480e-07"/>
    </inertial>
  </link>
  <link name="ring_proximal">
    <inertial>
      <origin xyz="-0.0031 0 0.0173" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.9633e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.9633e-06" iyz="0.0000e+00" izz="2.9689e-07"/>
    </inertial>
  </link>
  <link name="ring_distal">
    <inertial>
      <origin xyz="0.00597446 0 0.0165232" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0591e-06" ixy="0.0000e+00" ixz="-3.3384e-07" iyy="1.1785e-06" iyz="0.0000e+00" izz="2.4480e-07"/>
    </inertial>
  </link>
  <link name="pinky_proximal">
    <inertial>
      <origin xyz="-0.0031 0 0.0173" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.9633e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.9633e-06" iyz="0.0000e+00" izz="2.9689e-07"/>
    </inertial>
  </link>
  <link name="pinky_distal">
    <inertial>
      <origin xyz="0.00597446 0 0.0165232" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0591e-06" ixy="0.0000e+00" ixz="-3.3384e-07" iyy="1.1785e-06" iyz="0.0000e+00" izz="2.4480e-07"/>
    </inertial>
  </link>
  <joint name="thumb_cmc_yaw" type="revolute">
    <parent link="hand_base_link"/>
    <child link="thumb_metacarpals_base2"/>
    <origin xyz="0.011508 0.022975 0.032794" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.54" effort="2" velocity="1"/>
  </joint>
  <joint name="thumb_cmc_pitch" type="revolute">
    <parent link="thumb_metacarpals_base2"/>
    <child link="thumb_metacarpals"/>
    <origin xyz="0.0061649 0.010678 -0.004891" rpy="0 -1.1529 -2.0944"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.52" effort="2" velocity="1"/>
  </joint>
  <joint name="thumb_ip" type="revolute">
    <parent link="thumb_metacarpals"/>
    <child link="thumb_distal"/>
    <origin xyz="0.0037776 0 0.045368" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.96" effort="2" velocity="1"/>
    <mimic joint="thumb_cmc_pitch" multiplier="1.83" offset="0"/>
  </joint>
  <joint name="index_mcp_pitch" type="revolute">
    <parent link="hand_base_link"/>
    <child link="index_proximal"/>
    <origin xyz="0.0024758 0.02419 0.098779" rpy="-0.05236 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57" effort="2" velocity="1"/>
  </joint>
  <joint name="index_dip" type="revolute">
    <parent link="index_proximal"/>
    <child link="index_distal"/>
    <origin xyz="-0.0052516 0 0.036625" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.4" effort="2" velocity="1"/>
    <mimic joint="index_mcp_pitch" multiplier="0.89" offset="0"/>
  </joint>
  <joint name="middle_mcp_pitch" type="revolute">
    <parent link="hand_base_link"/>
    <child link="middle_proximal"/>
    <origin xyz="0.00052576 0.00634 0.1027" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57" effort="2" velocity="1"/>
  </joint>
  <joint name="middle_dip" type="revolute">
    <parent link="middle_proximal"/>
    <child link="middle_distal"/>
    <origin xyz="-0.0052516 0 0.036625" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.4" effort="2" velocity="1"/>
    <mimic joint="middle_mcp_pitch" multiplier="0.89" offset="0"/>
  </joint>
  <joint name="ring_mcp_pitch" type="revolute">
    <parent link="hand_base_link"/>
    <child link="ring_proximal"/>
    <origin xyz="0.0010258 -0.011135 0.098767" rpy="0.05236 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57" effort="2" velocity="1"/>
  </joint>
  <joint name="ring_dip" type="revolute">
    <parent link="ring_proximal"/>
    <child link="ring_distal"/>
    <origin xyz="-0.0052516 0 0.036625" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.4" effort="2" velocity="1"/>
    <mimic joint="ring_mcp_pitch" multiplier="0.89" offset="0"/>
  </joint>
  <joint name="pinky_mcp_pitch" type="revolute">
    <parent link="hand_base_link"/>
    <child link="pinky_proximal"/>
    <origin xyz="0.0024758 -0.028372 0.092741" rpy="0.087266 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.57" effort="2" velocity="1"/>
  </joint>
  <joint name="pinky_dip" type="revolute">
    <parent link="pinky_proximal"/>
    <child link="pinky_distal"/>
    <origin xyz="-0.0052516 0 0.036625" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.4" effort="2" velocity="1"/>
    <mimic joint="pinky_mcp_pitch" multiplier="0.89" offset="0"/>
  </joint>
  <!-- Fingertip frames: origin at the contact-sphere centre, z distal, x out of the pad. -->
  <link name="index_tip"/>
  <joint name="index_tip_joint" type="fixed">
    <parent link="index_distal"/>
    <child link="index_tip"/>
    <origin xyz="0.0115 0 0.0316" rpy="0 0 0"/>
  </joint>
  <link name="middle_tip"/>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="middle_distal"/>
    <child link="middle_tip"/>
    <origin xyz="0.0115 0 0.0316" rpy="0 0 0"/>
  </joint>
  <link name="ring_tip"/>
  <joint name="ring_tip_joint" type="fixed">
    <parent link="ring_distal"/>
    <child link="ring_tip"/>
    <origin xyz="0.0115 0 0.0316" rpy="0 0 0"/>
  </joint>
  <link name="little_tip"/>
  <joint name="little_tip_joint" type="fixed">
    <parent link="pinky_distal"/>
    <child link="little_tip"/>
    <origin xyz="0.0115 0 0.0316" rpy="0 0 0"/>
  </joint>
  <link name="thumb_tip"/>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_distal"/>
    <child link="thumb_tip"/>
    <origin xyz="-0.0055 0 0.042" rpy="0 0 0"/>
  </joint>
</robot>
