<?xml version="1.0"?>
<!-- firmopt LEAP Hand (right). Kinematics (joint names, origins, axes, limits) follow the
     dex-urdf LEAP description; masses are the vendor link masses; inertias are computed from the
     firmopt primitive collision shapes in hand.toml (uniform density). No meshes. -->
<robot name="leap_right">
  <link name="palm_lower">
    <inertial>
      <origin xyz="-0.0433965 -0.0426292 -0.0117" rpy="0 0 0"/>
      <mass value="0.237"/>
      <inertia ixx="3.2281e-04" ixy="-5.5069e-05" ixz="-1.8808e-37" iyy="2.3426e-04" iyz="-7.5232e-37" izz="4.7349e-04"/>
    </inertial>
  </link>
  <link name="mcp_joint">
    <inertial>
      <origin xyz="-0.0194488 0.0203831 0.0161944" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="2.0681e-05" ixy="3.2329e-06" ixz="3.2509e-07" iyy="1.3311e-05" iyz="-1.1998e-06" izz="2.5399e-05"/>
    </inertial>
  </link>
  <link name="pip">
    <inertial>
      <origin xyz="0.0075 0.0002 -0.0116" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="3.7313e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="4.4933e-06" iyz="0.0000e+00" izz="5.4033e-06"/>
    </inertial>
  </link>
  <link name="dip">
    <inertial>
      <origin xyz="0.00429326 -0.0217303 0.0142283" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="1.3071e-05" ixy="2.0444e-06" ixz="2.0376e-08" iyy="6.1921e-06" iyz="-8.1775e-08" izz="1.3033e-05"/>
    </inertial>
  </link>
  <link name="fingertip">
    <inertial>
      <origin xyz="-0.000636857 -0.012763 0.0144184" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="4.9756e-06" ixy="-1.5826e-08" ixz="4.8104e-11" iyy="1.9164e-06" iyz="7.9130e-09" izz="4.1578e-06"/>
    </inertial>
  </link>
  <link name="mcp_joint_2">
    <inertial>
      <origin xyz="-0.0194488 0.0203831 0.0161944" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="2.0681e-05" ixy="3.2329e-06" ixz="3.2509e-07" iyy="1.3311e-05" iyz="-1.1998e-06" izz="2.5399e-05"/>
    </inertial>
  </link>
  <link name="pip_2">
    <inertial>
      <origin xyz="0.0075 0.0003 -0.0116" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="3.7313e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="4.4933e-06" iyz="0.0000e+00" izz="5.4033e-06"/>
    </inertial>
  </link>
  <link name="dip_2">
    <inertial>
      <origin xyz="0.00429326 -0.0217303 0.0142283" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="1.3071e-05" ixy="2.0444e-06" ixz="2.0376e-08" iyy="6.1921e-06" iyz="-8.1775e-08" izz="1.3033e-05"/>
    </inertial>
  </link>
  <link name="fingertip_2">
    <inertial>
      <origin xyz="-0.000636857 -0.012763 0.0145" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="4.9756e-06" ixy="-1.5826e-08" ixz="-1.8367e-40" iyy="1.9164e-06" iyz="0.0000e+00" izz="4.1578e-06"/>
    </inertial>
  </link>
  <link name="mcp_joint_3">
    <inertial>
      <origin xyz="-0.0194488 0.0203831 0.0161944" rpy="0 0 0"/>
      <mass value="0.044"/>
      <inertia ixx="2.0681e-05" ixy="3.2329e-06" ixz="3.2509e-07" iyy="1.3311e-05" iyz="-1.1998e-06" izz="2.5399e-05"/>
    </inertial>
  </link>
  <link name="pip_3">
    <inertial>
      <origin xyz="0.0075 0.0003 -0.0116" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="3.7313e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="4.4933e-06" iyz="0.0000e+00" izz="5.4033e-06"/>
    </inertial>
  </link>
  <link name="dip_3">
    <inertial>
      <origin xyz="0.00429326 -0.0217303 0.0142283" rpy="0 0 0"/>
      <mass value="0.037"/>
      <inertia ixx="1.3071e-05" ixy="2.0444e-06" ixz="2.0376e-08" iyy="6.1921e-06" iyz="-8.1775e-08" izz="1.3033e-05"/>
    </inertial>
  </link>
  <link name="fingertip_3">
    <inertial>
      <origin xyz="-0.000636857 -0.012763 0.0145" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="4.9756e-06" ixy="-1.5826e-08" ixz="-1.8367e-40" iyy="1.9164e-06" iyz="0.0000e+00" izz="4.1578e-06"/>
    </inertial>
  </link>
  <link name="thumb_temp_base">
    <inertial>
      <origin xyz="-0.0074 0.0003 -0.0115" rpy="0 0 0"/>
      <mass value="0.032"/>
      <inertia ixx="3.7313e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="4.4933e-06" iyz="0.0000e+00" izz="5.4033e-06"/>
    </inertial>
  </link>
  <link name="thumb_pip">
    <inertial>
      <origin xyz="0 0 -0.0124" rpy="0 0 0"/>
      <mass value="0.003"/>
      <inertia ixx="4.5429e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="2.5500e-07" iyz="0.0000e+00" izz="3.9929e-07"/>
    </inertial>
  </link>
  <link name="thumb_dip">
    <inertial>
      <origin xyz="-0.0043 0.0225 -0.0143" rpy="0 0 0"/>
      <mass value="0.038"/>
      <inertia ixx="1.6762e-05" ixy="0.0000e+00" ixz="0.0000e+00" iyy="6.3631e-06" iyz="0.0000e+00" izz="1.5543e-05"/>
    </inertial>
  </link>
  <link name="thumb_fingertip">
    <inertial>
      <origin xyz="0.00323044 -0.0161321 -0.0144104" rpy="0 0 0"/>
      <mass value="0.049"/>
      <inertia ixx="1.8120e-05" ixy="-8.1606e-07" ixz="-2.0608e-09" iyy="7.4622e-06" iyz="-1.8135e-08" izz="1.7392e-05"/>
    </inertial>
  </link>
  <joint name="0" type="revolute">
    <parent link="mcp_joint"/>
    <child link="pip"/>
    <origin xyz="-0.0122 0.03810 0.01450" rpy="-1.57079 0 1.57079"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="1" type="revolute">
    <parent link="palm_lower"/>
    <child link="mcp_joint"/>
    <origin xyz="-0.0070 0.0230 -0.0187" rpy="1.57079 1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="2" type="revolute">
    <parent link="pip"/>
    <child link="dip"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.57079 -1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="3" type="revolute">
    <parent link="dip"/>
    <child link="fingertip"/>
    <origin xyz="0 -0.0361 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="4" type="revolute">
    <parent link="mcp_joint_2"/>
    <child link="pip_2"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.57079 0 1.57079"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="5" type="revolute">
    <parent link="palm_lower"/>
    <child link="mcp_joint_2"/>
    <origin xyz="-0.0071 -0.0224 -0.0187" rpy="1.57079 1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="6" type="revolute">
    <parent link="pip_2"/>
    <child link="dip_2"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.57079 -1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="7" type="revolute">
    <parent link="dip_2"/>
    <child link="fingertip_2"/>
    <origin xyz="0 -0.0361 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="8" type="revolute">
    <parent link="mcp_joint_3"/>
    <child link="pip_3"/>
    <origin xyz="-0.0122 0.0381 0.0145" rpy="-1.57079 0 1.57079"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="9" type="revolute">
    <parent link="palm_lower"/>
    <child link="mcp_joint_3"/>
    <origin xyz="-0.00709 -0.0678 -0.0187" rpy="1.57079 1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.314" upper="2.23" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="10" type="revolute">
    <parent link="pip_3"/>
    <child link="dip_3"/>
    <origin xyz="0.015 0.0143 -0.013" rpy="1.57079 -1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.506" upper="1.885" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="11" type="revolute">
    <parent link="dip_3"/>
    <child link="fingertip_3"/>
    <origin xyz="0 -0.03609 0.0002" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.366" upper="2.042" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="12" type="revolute">
    <parent link="palm_lower"/>
    <child link="thumb_temp_base"/>
    <origin xyz="-0.0693 -0.0012 -0.0216" rpy="0 1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.349" upper="2.094" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="13" type="revolute">
    <parent link="thumb_temp_base"/>
    <child link="thumb_pip"/>
    <origin xyz="0 0.0143 -0.013" rpy="1.57079 -1.57079 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-0.47" upper="2.443" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="14" type="revolute">
    <parent link="thumb_pip"/>
    <child link="thumb_dip"/>
    <origin xyz="0 0.0145 -0.017" rpy="-1.57079 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.20" upper="1.90" effort="0.95" velocity="8.48"/>
  </joint>
  <joint name="15" type="revolute">
    <parent link="thumb_dip"/>
    <child link="thumb_fingertip"/>
    <origin xyz="0 0.0466 0.0002" rpy="0 0 3.14159"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.34" upper="1.88" effort="0.95" velocity="8.48"/>
  </joint>
  <!-- Fingertip frames: origin at the contact-sphere centre, z distal, x out of the pad. -->
  <link name="index_tip"/>
  <joint name="index_tip_joint" type="fixed">
    <parent link="fingertip"/>
    <child link="index_tip"/>
    <origin xyz="-0.0008 -0.0396 0.0145" rpy="-1.5708 0 3.14159"/>
  </joint>
  <link name="middle_tip"/>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="fingertip_2"/>
    <child link="middle_tip"/>
    <origin xyz="-0.0008 -0.0396 0.0145" rpy="-1.5708 0 3.14159"/>
  </joint>
  <link name="ring_tip"/>
  <joint name="ring_tip_joint" type="fixed">
    <parent link="fingertip_3"/>
    <child link="ring_tip"/>
    <origin xyz="-0.0008 -0.0396 0.0145" rpy="-1.5708 0 3.14159"/>
  </joint>
  <link name="thumb_tip"/>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_fingertip"/>
    <child link="thumb_tip"/>
    <origin xyz="-0.0008 -0.0516 -0.0145" rpy="-1.5708 0 3.14159"/>
  </joint>
</robot>
