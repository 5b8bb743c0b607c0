<?xml version="1.0"?>
<!-- firmopt Shadow Dexterous Hand (right, with wrist). Kinematics (joint names without the
     "robot0:" prefix, body placements, axes, ranges) follow the OpenAI / gymnasium-robotics
     MJCF; the distal joints xxJ0 of the four fingers follow xxJ1 through the MJCF's coupling
     tendon (0.00705 q_J0 = 0.00805 q_J1, so q_J0 = 1.141844 q_J1). Masses are the MJCF's;
     inertias come from the firmopt primitives in hand.toml (uniform density). -->
<robot name="shadow_right">
  <link name="forearm">
    <inertial>
      <origin xyz="0 0.01 0.136" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="1.8096e-02" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.7921e-02" iyz="0.0000e+00" izz="1.1441e-02"/>
    </inertial>
  </link>
  <link name="wrist">
    <inertial>
      <origin xyz="0.0025 0 0.0105" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="7.7725e-05" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.6745e-04" iyz="0.0000e+00" izz="1.3473e-04"/>
    </inertial>
  </link>
  <link name="palm">
    <inertial>
      <origin xyz="0.0045 -0.001 0.0345" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="2.5205e-04" ixy="0.0000e+00" ixz="-3.7800e-05" iyy="3.8785e-04" iyz="0.0000e+00" izz="1.6705e-04"/>
    </inertial>
  </link>
  <link name="ffknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="ffproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="3.7302e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="3.7302e-06" iyz="0.0000e+00" izz="6.0193e-07"/>
    </inertial>
  </link>
  <link name="ffmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.4984e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.4984e-06" iyz="0.0000e+00" izz="4.0569e-07"/>
    </inertial>
  </link>
  <link name="ffdistal">
    <inertial>
      <origin xyz="0 0 0.0133545" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="9.9051e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="9.9051e-07" iyz="0.0000e+00" izz="2.1997e-07"/>
    </inertial>
  </link>
  <link name="mfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="mfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="3.7302e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="3.7302e-06" iyz="0.0000e+00" izz="6.0193e-07"/>
    </inertial>
  </link>
  <link name="mfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.4984e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.4984e-06" iyz="0.0000e+00" izz="4.0569e-07"/>
    </inertial>
  </link>
  <link name="mfdistal">
    <inertial>
      <origin xyz="0 0 0.0133545" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="9.9051e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="9.9051e-07" iyz="0.0000e+00" izz="2.1997e-07"/>
    </inertial>
  </link>
  <link name="rfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="rfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="3.7302e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="3.7302e-06" iyz="0.0000e+00" izz="6.0193e-07"/>
    </inertial>
  </link>
  <link name="rfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.4984e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.4984e-06" iyz="0.0000e+00" izz="4.0569e-07"/>
    </inertial>
  </link>
  <link name="rfdistal">
    <inertial>
      <origin xyz="0 0 0.0133545" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="9.9051e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="9.9051e-07" iyz="0.0000e+00" izz="2.1997e-07"/>
    </inertial>
  </link>
  <link name="lfmetacarpal">
    <inertial>
      <origin xyz="-0.0165 0 0.0105" rpy="0 0 0"/>
      <mass value="0.075"/>
      <inertia ixx="1.9281e-05" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.8281e-05" iyz="0.0000e+00" izz="5.0500e-06"/>
    </inertial>
  </link>
  <link name="lfknuckle">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.008"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="lfproximal">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.014"/>
      <inertia ixx="3.7302e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="3.7302e-06" iyz="0.0000e+00" izz="6.0193e-07"/>
    </inertial>
  </link>
  <link name="lfmiddle">
    <inertial>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.4984e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.4984e-06" iyz="0.0000e+00" izz="4.0569e-07"/>
    </inertial>
  </link>
  <link name="lfdistal">
    <inertial>
      <origin xyz="0 0 0.0133545" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="9.9051e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="9.9051e-07" iyz="0.0000e+00" izz="2.1997e-07"/>
    </inertial>
  </link>
  <link name="thbase">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="thproximal">
    <inertial>
      <origin xyz="0 0 0.0185" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="4.4120e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="4.4120e-06" iyz="0.0000e+00" izz="1.0824e-06"/>
    </inertial>
  </link>
  <link name="thhub">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="1.0000e-07" ixy="0.0000e+00" ixz="0.0000e+00" iyy="1.0000e-07" iyz="0.0000e+00" izz="1.0000e-07"/>
    </inertial>
  </link>
  <link name="thmiddle">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="3.0902e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="3.0902e-06" iyz="0.0000e+00" izz="8.2587e-07"/>
    </inertial>
  </link>
  <link name="thdistal">
    <inertial>
      <origin xyz="0 0 0.0145547" rpy="0 0 0"/>
      <mass value="0.016"/>
      <inertia ixx="2.2289e-06" ixy="0.0000e+00" ixz="0.0000e+00" iyy="2.2289e-06" iyz="0.0000e+00" izz="5.8230e-07"/>
    </inertial>
  </link>
  <joint name="WRJ1" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0 0 0.256" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.489" upper="0.14" effort="4.785" velocity="2"/>
  </joint>
  <joint name="WRJ0" type="revolute">
    <parent link="wrist"/>
    <child link="palm"/>
    <origin xyz="0 0 0.034" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698" upper="0.489" effort="2.175" velocity="2"/>
  </joint>
  <joint name="FFJ3" type="revolute">
    <parent link="palm"/>
    <child link="ffknuckle"/>
    <origin xyz="0.033 0 0.095" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="FFJ2" type="revolute">
    <parent link="ffknuckle"/>
    <child link="ffproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="FFJ1" type="revolute">
    <parent link="ffproximal"/>
    <child link="ffmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="FFJ0" type="revolute">
    <parent link="ffmiddle"/>
    <child link="ffdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
    <mimic joint="FFJ1" multiplier="1.1418439716312057" offset="0"/>
  </joint>
  <joint name="MFJ3" type="revolute">
    <parent link="palm"/>
    <child link="mfknuckle"/>
    <origin xyz="0.011 0 0.099" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="MFJ2" type="revolute">
    <parent link="mfknuckle"/>
    <child link="mfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="MFJ1" type="revolute">
    <parent link="mfproximal"/>
    <child link="mfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="MFJ0" type="revolute">
    <parent link="mfmiddle"/>
    <child link="mfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
    <mimic joint="MFJ1" multiplier="1.1418439716312057" offset="0"/>
  </joint>
  <joint name="RFJ3" type="revolute">
    <parent link="palm"/>
    <child link="rfknuckle"/>
    <origin xyz="-0.011 0 0.095" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="RFJ2" type="revolute">
    <parent link="rfknuckle"/>
    <child link="rfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="RFJ1" type="revolute">
    <parent link="rfproximal"/>
    <child link="rfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="RFJ0" type="revolute">
    <parent link="rfmiddle"/>
    <child link="rfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
    <mimic joint="RFJ1" multiplier="1.1418439716312057" offset="0"/>
  </joint>
  <joint name="LFJ4" type="revolute">
    <parent link="palm"/>
    <child link="lfmetacarpal"/>
    <origin xyz="-0.017 0 0.044" rpy="0 -0 0"/>
    <axis xyz="0.57097659 0 0.820966341"/>
    <limit lower="0" upper="0.785" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ3" type="revolute">
    <parent link="lfmetacarpal"/>
    <child link="lfknuckle"/>
    <origin xyz="-0.017 0 0.044" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.349" upper="0.349" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ2" type="revolute">
    <parent link="lfknuckle"/>
    <child link="lfproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.9" velocity="2"/>
  </joint>
  <joint name="LFJ1" type="revolute">
    <parent link="lfproximal"/>
    <child link="lfmiddle"/>
    <origin xyz="0 0 0.045" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
  </joint>
  <joint name="LFJ0" type="revolute">
    <parent link="lfmiddle"/>
    <child link="lfdistal"/>
    <origin xyz="0 0 0.025" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.571" effort="0.7245" velocity="2"/>
    <mimic joint="LFJ1" multiplier="1.1418439716312057" offset="0"/>
  </joint>
  <joint name="THJ4" type="revolute">
    <parent link="palm"/>
    <child link="thbase"/>
    <origin xyz="0.034 -0.009 0.029" rpy="0 0.785 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-1.047" upper="1.047" effort="2.3722" velocity="2"/>
  </joint>
  <joint name="THJ3" type="revolute">
    <parent link="thbase"/>
    <child link="thproximal"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.222" effort="1.45" velocity="2"/>
  </joint>
  <joint name="THJ2" type="revolute">
    <parent link="thproximal"/>
    <child link="thhub"/>
    <origin xyz="0 0 0.038" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.209" upper="0.209" effort="0.99" velocity="2"/>
  </joint>
  <joint name="THJ1" type="revolute">
    <parent link="thhub"/>
    <child link="thmiddle"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.524" upper="0.524" effort="0.99" velocity="2"/>
  </joint>
  <joint name="THJ0" type="revolute">
    <parent link="thmiddle"/>
    <child link="thdistal"/>
    <origin xyz="0 0 0.032" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.571" upper="0" effort="0.81" velocity="2"/>
  </joint>
  <!-- Fingertip frames: origin at the contact-sphere centre, z distal, x out of the pad. -->
  <link name="index_tip"/>
  <joint name="index_tip_joint" type="fixed">
    <parent link="ffdistal"/>
    <child link="index_tip"/>
    <origin xyz="0 0 0.024" rpy="0 0 -1.5708"/>
  </joint>
  <link name="middle_tip"/>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="mfdistal"/>
    <child link="middle_tip"/>
    <origin xyz="0 0 0.024" rpy="0 0 -1.5708"/>
  </joint>
  <link name="ring_tip"/>
  <joint name="ring_tip_joint" type="fixed">
    <parent link="rfdistal"/>
    <child link="ring_tip"/>
    <origin xyz="0 0 0.024" rpy="0 0 -1.5708"/>
  </joint>
  <link name="little_tip"/>
  <joint name="little_tip_joint" type="fixed">
    <parent link="lfdistal"/>
    <child link="little_tip"/>
    <origin xyz="0 0 0.024" rpy="0 0 -1.5708"/>
  </joint>
  <link name="thumb_tip"/>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thdistal"/>
    <child link="thumb_tip"/>
    <origin xyz="0 0 0.026" rpy="0 0 3.14159"/>
  </joint>
</robot>
