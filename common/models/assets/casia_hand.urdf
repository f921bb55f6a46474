<?xml version="1.0"?>
<robot name="casia_hand">
  <link name="hand_mount">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 -0 0" />
      <mass value="0.2" />
      <inertia ixx="0.00016" iyy="9.5e-05" izz="9.5e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="hand_mount_geom">
      <origin xyz="0.016 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.036" length="0.028" />
      </geometry>
    </visual>
    <collision name="hand_mount_geom">
      <origin xyz="0.016 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.036" length="0.028" />
      </geometry>
    </collision>
    <visual name="hand_flange_plate">
      <origin xyz="0.004 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.05" length="0.008" />
      </geometry>
    </visual>
    <collision name="hand_flange_plate">
      <origin xyz="0.004 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.05" length="0.008" />
      </geometry>
    </collision>
  </link>
  <link name="hand_base" />
  <joint name="hand_base_fixed" type="fixed">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="hand_mount" />
    <child link="hand_base" />
  </joint>
  <link name="wrist_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.12" />
      <inertia ixx="6.352e-05" iyy="2.904e-05" izz="6.352e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="wrist_knuckle">
      <origin xyz="0 0 0" rpy="-1.57079632679 0 0" />
      <geometry>
        <cylinder radius="0.022" length="0.068" />
      </geometry>
    </visual>
    <collision name="wrist_knuckle">
      <origin xyz="0 0 0" rpy="-1.57079632679 0 0" />
      <geometry>
        <cylinder radius="0.022" length="0.068" />
      </geometry>
    </collision>
  </link>
  <link name="palm">
    <inertial>
      <origin xyz="0.075 0.02 0" rpy="0 -0 0" />
      <mass value="0.45" />
      <inertia ixx="0.00030615" iyy="0.00060615" izz="0.00078" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="palm_geom">
      <origin xyz="0.074 0.03125 0" rpy="0 -0 0" />
      <geometry>
        <box size="0.124 0.0655 0.042" />
      </geometry>
    </visual>
    <collision name="palm_geom">
      <origin xyz="0.074 0.03125 0" rpy="0 -0 0" />
      <geometry>
        <box size="0.124 0.0655 0.042" />
      </geometry>
    </collision>
    <visual name="palm_heel">
      <origin xyz="0.022 0 -0.002" rpy="1.57079632679 -0 0" />
      <geometry>
        <cylinder radius="0.02" length="0.13" />
      </geometry>
    </visual>
    <collision name="palm_heel">
      <origin xyz="0.022 0 -0.002" rpy="1.57079632679 -0 0" />
      <geometry>
        <cylinder radius="0.02" length="0.13" />
      </geometry>
    </collision>
    <visual name="palm_thenar">
      <origin xyz="0.052 0.04 -0.019" rpy="0 -0 0.6" />
      <geometry>
        <cylinder radius="0.042" length="0.044" />
      </geometry>
    </visual>
    <collision name="palm_thenar">
      <origin xyz="0.052 0.04 -0.019" rpy="0 -0 0.6" />
      <geometry>
        <cylinder radius="0.042" length="0.044" />
      </geometry>
    </collision>
  </link>
  <link name="palm_center" />
  <joint name="palm_center_fixed" type="fixed">
    <origin xyz="0.085 0 -0.021" rpy="0 -0 0" />
    <parent link="palm" />
    <child link="palm_center" />
  </joint>
  <link name="index_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.012" />
      <inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="index_knuckle">
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <geometry>
        <cylinder radius="0.0075" length="0.02625" />
      </geometry>
    </visual>
  </link>
  <link name="index_proximal">
    <inertial>
      <origin xyz="0.03 0 0" rpy="0 -0 0" />
      <mass value="0.05" />
      <inertia ixx="3.90625e-06" iyy="1.6953125e-05" izz="1.6953125e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="index_proximal_geom">
      <origin xyz="0.03 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0125" length="0.085" />
      </geometry>
    </visual>
    <collision name="index_proximal_geom">
      <origin xyz="0.03 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0125" length="0.085" />
      </geometry>
    </collision>
  </link>
  <link name="index_middle">
    <inertial>
      <origin xyz="0.018 0 0" rpy="0 -0 0" />
      <mass value="0.03" />
      <inertia ixx="2.2509375e-06" iyy="4.36546875e-06" izz="4.36546875e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="index_middle_geom">
      <origin xyz="0.018 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01225" length="0.0605" />
      </geometry>
    </visual>
    <collision name="index_middle_geom">
      <origin xyz="0.018 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01225" length="0.0605" />
      </geometry>
    </collision>
  </link>
  <link name="index_distal">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 -0 0" />
      <mass value="0.022" />
      <inertia ixx="1.584e-06" iyy="2.442e-06" izz="2.442e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="index_distal_geom">
      <origin xyz="0.009 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012" length="0.042" />
      </geometry>
    </visual>
    <collision name="index_distal_geom">
      <origin xyz="0.009 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012" length="0.042" />
      </geometry>
    </collision>
    <visual name="index_tip_pad">
      <origin xyz="0.0132 0 -0.0058" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0072" length="0.024" />
      </geometry>
    </visual>
    <collision name="index_tip_pad">
      <origin xyz="0.0132 0 -0.0058" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0072" length="0.024" />
      </geometry>
    </collision>
  </link>
  <link name="index_tip" />
  <joint name="index_tip_fixed" type="fixed">
    <origin xyz="0.0174 0 -0.013" rpy="0 -0 0" />
    <parent link="index_distal" />
    <child link="index_tip" />
  </joint>
  <joint name="index_dip" type="revolute">
    <origin xyz="0.036 0 0" rpy="0 -0 0" />
    <parent link="index_middle" />
    <child link="index_distal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.05" upper="1.4" effort="10" velocity="5" />
    <dynamics damping="0.02" friction="0" />
    <mimic joint="index_pip" multiplier="0.75" offset="0" />
  </joint>
  <joint name="index_pip" type="revolute">
    <origin xyz="0.06 0 0" rpy="0 -0 0" />
    <parent link="index_proximal" />
    <child link="index_middle" />
    <axis xyz="0 1 0" />
    <limit lower="0" upper="1.75" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="index_mcp_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="index_base" />
    <child link="index_proximal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.35" upper="1.6" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="index_mcp_abd" type="revolute">
    <origin xyz="0.142 0.048 0" rpy="0 -0 0.06" />
    <parent link="palm" />
    <child link="index_base" />
    <axis xyz="0 0 1" />
    <limit lower="-0.2" upper="0.35" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <link name="middle_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.012" />
      <inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="middle_knuckle">
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <geometry>
        <cylinder radius="0.00768" length="0.02688" />
      </geometry>
    </visual>
  </link>
  <link name="middle_proximal">
    <inertial>
      <origin xyz="0.0335 0 0" rpy="0 -0 0" />
      <mass value="0.05" />
      <inertia ixx="4.096e-06" iyy="2.07521666667e-05" izz="2.07521666667e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="middle_proximal_geom">
      <origin xyz="0.0335 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0128" length="0.0926" />
      </geometry>
    </visual>
    <collision name="middle_proximal_geom">
      <origin xyz="0.0335 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0128" length="0.0926" />
      </geometry>
    </collision>
  </link>
  <link name="middle_middle">
    <inertial>
      <origin xyz="0.021 0 0" rpy="0 -0 0" />
      <mass value="0.03" />
      <inertia ixx="2.36027904e-06" iyy="5.59013952e-06" izz="5.59013952e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="middle_middle_geom">
      <origin xyz="0.021 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012544" length="0.067088" />
      </geometry>
    </visual>
    <collision name="middle_middle_geom">
      <origin xyz="0.021 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012544" length="0.067088" />
      </geometry>
    </collision>
  </link>
  <link name="middle_distal">
    <inertial>
      <origin xyz="0.016 0 0" rpy="0 -0 0" />
      <mass value="0.022" />
      <inertia ixx="1.660944384e-06" iyy="2.70780552533e-06" izz="2.70780552533e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="middle_distal_geom">
      <origin xyz="0.009856 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012288" length="0.044288" />
      </geometry>
    </visual>
    <collision name="middle_distal_geom">
      <origin xyz="0.009856 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.012288" length="0.044288" />
      </geometry>
    </collision>
    <visual name="middle_tip_pad">
      <origin xyz="0.014336 0 -0.0059152" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0073728" length="0.0254976" />
      </geometry>
    </visual>
    <collision name="middle_tip_pad">
      <origin xyz="0.014336 0 -0.0059152" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0073728" length="0.0254976" />
      </geometry>
    </collision>
  </link>
  <link name="middle_tip" />
  <joint name="middle_tip_fixed" type="fixed">
    <origin xyz="0.01856 0 -0.013288" rpy="0 -0 0" />
    <parent link="middle_distal" />
    <child link="middle_tip" />
  </joint>
  <joint name="middle_dip" type="revolute">
    <origin xyz="0.042 0 0" rpy="0 -0 0" />
    <parent link="middle_middle" />
    <child link="middle_distal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.05" upper="1.4" effort="10" velocity="5" />
    <dynamics damping="0.02" friction="0" />
    <mimic joint="middle_pip" multiplier="0.75" offset="0" />
  </joint>
  <joint name="middle_pip" type="revolute">
    <origin xyz="0.067 0 0" rpy="0 -0 0" />
    <parent link="middle_proximal" />
    <child link="middle_middle" />
    <axis xyz="0 1 0" />
    <limit lower="0" upper="1.75" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="middle_mcp_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="middle_base" />
    <child link="middle_proximal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.35" upper="1.6" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="middle_mcp_abd" type="revolute">
    <origin xyz="0.147 0.016 0" rpy="0 -0 0" />
    <parent link="palm" />
    <child link="middle_base" />
    <axis xyz="0 0 1" />
    <limit lower="-0.3" upper="0.3" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <link name="ring_metacarpal">
    <inertial>
      <origin xyz="0.055 -0.015 0" rpy="0 -0 0" />
      <mass value="0.06" />
      <inertia ixx="1.332e-05" iyy="6.932e-05" izz="6.5e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="ring_metacarpal_geom">
      <origin xyz="0.054 -0.0155 -0" rpy="0 -0 0" />
      <geometry>
        <box size="0.114 0.029 0.042" />
      </geometry>
    </visual>
    <collision name="ring_metacarpal_geom">
      <origin xyz="0.054 -0.0155 -0" rpy="0 -0 0" />
      <geometry>
        <box size="0.114 0.029 0.042" />
      </geometry>
    </collision>
  </link>
  <link name="ring_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.012" />
      <inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="ring_knuckle">
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <geometry>
        <cylinder radius="0.00732" length="0.02562" />
      </geometry>
    </visual>
  </link>
  <link name="ring_proximal">
    <inertial>
      <origin xyz="0.0315 0 0" rpy="0 -0 0" />
      <mass value="0.05" />
      <inertia ixx="3.721e-06" iyy="1.8398e-05" izz="1.8398e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="ring_proximal_geom">
      <origin xyz="0.0315 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0122" length="0.0874" />
      </geometry>
    </visual>
    <collision name="ring_proximal_geom">
      <origin xyz="0.0315 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0122" length="0.0874" />
      </geometry>
    </collision>
  </link>
  <link name="ring_middle">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 -0 0" />
      <mass value="0.03" />
      <inertia ixx="2.14418904e-06" iyy="5.07209452e-06" izz="5.07209452e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="ring_middle_geom">
      <origin xyz="0.02 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011956" length="0.063912" />
      </geometry>
    </visual>
    <collision name="ring_middle_geom">
      <origin xyz="0.02 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011956" length="0.063912" />
      </geometry>
    </collision>
  </link>
  <link name="ring_distal">
    <inertial>
      <origin xyz="0.0155 0 0" rpy="0 -0 0" />
      <mass value="0.022" />
      <inertia ixx="1.508880384e-06" iyy="2.51627352533e-06" izz="2.51627352533e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="ring_distal_geom">
      <origin xyz="0.009644 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011712" length="0.042712" />
      </geometry>
    </visual>
    <collision name="ring_distal_geom">
      <origin xyz="0.009644 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011712" length="0.042712" />
      </geometry>
    </collision>
    <visual name="ring_tip_pad">
      <origin xyz="0.013984 0 -0.0056848" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0070272" length="0.0246624" />
      </geometry>
    </visual>
    <collision name="ring_tip_pad">
      <origin xyz="0.013984 0 -0.0056848" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0070272" length="0.0246624" />
      </geometry>
    </collision>
  </link>
  <link name="ring_tip" />
  <joint name="ring_tip_fixed" type="fixed">
    <origin xyz="0.01798 0 -0.012712" rpy="0 -0 0" />
    <parent link="ring_distal" />
    <child link="ring_tip" />
  </joint>
  <joint name="ring_dip" type="revolute">
    <origin xyz="0.04 0 0" rpy="0 -0 0" />
    <parent link="ring_middle" />
    <child link="ring_distal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.05" upper="1.4" effort="10" velocity="5" />
    <dynamics damping="0.02" friction="0" />
    <mimic joint="ring_pip" multiplier="0.75" offset="0" />
  </joint>
  <joint name="ring_pip" type="revolute">
    <origin xyz="0.063 0 0" rpy="0 -0 0" />
    <parent link="ring_proximal" />
    <child link="ring_middle" />
    <axis xyz="0 1 0" />
    <limit lower="0" upper="1.75" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="ring_mcp_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="ring_base" />
    <child link="ring_proximal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.35" upper="1.6" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="ring_mcp_abd" type="revolute">
    <origin xyz="0.121 -0.014 0" rpy="0 -0 -0.05" />
    <parent link="ring_metacarpal" />
    <child link="ring_base" />
    <axis xyz="0 0 1" />
    <limit lower="-0.3" upper="0.2" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <link name="little_metacarpal">
    <inertial>
      <origin xyz="0.05 -0.014 0" rpy="0 -0 0" />
      <mass value="0.05" />
      <inertia ixx="1.06166666667e-05" iyy="4.90166666667e-05" izz="4.49333333333e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="little_metacarpal_geom">
      <origin xyz="0.049 -0.01525 -0" rpy="0 -0 0" />
      <geometry>
        <box size="0.098 0.0285 0.042" />
      </geometry>
    </visual>
    <collision name="little_metacarpal_geom">
      <origin xyz="0.049 -0.01525 -0" rpy="0 -0 0" />
      <geometry>
        <box size="0.098 0.0285 0.042" />
      </geometry>
    </collision>
  </link>
  <link name="little_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.012" />
      <inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="little_knuckle">
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <geometry>
        <cylinder radius="0.0066" length="0.0231" />
      </geometry>
    </visual>
  </link>
  <link name="little_proximal">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 -0 0" />
      <mass value="0.05" />
      <inertia ixx="3.025e-06" iyy="1.19291666667e-05" izz="1.19291666667e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="little_proximal_geom">
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011" length="0.072" />
      </geometry>
    </visual>
    <collision name="little_proximal_geom">
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.011" length="0.072" />
      </geometry>
    </collision>
  </link>
  <link name="little_middle">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 -0 0" />
      <mass value="0.03" />
      <inertia ixx="1.743126e-06" iyy="3.121563e-06" izz="3.121563e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="little_middle_geom">
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01078" length="0.05156" />
      </geometry>
    </visual>
    <collision name="little_middle_geom">
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01078" length="0.05156" />
      </geometry>
    </collision>
  </link>
  <link name="little_distal">
    <inertial>
      <origin xyz="0.0135 0 0" rpy="0 -0 0" />
      <mass value="0.022" />
      <inertia ixx="1.2266496e-06" iyy="1.9498248e-06" izz="1.9498248e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="little_distal_geom">
      <origin xyz="0.00822 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01056" length="0.03756" />
      </geometry>
    </visual>
    <collision name="little_distal_geom">
      <origin xyz="0.00822 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01056" length="0.03756" />
      </geometry>
    </collision>
    <visual name="little_tip_pad">
      <origin xyz="0.012 0 -0.005224" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.006336" length="0.021552" />
      </geometry>
    </visual>
    <collision name="little_tip_pad">
      <origin xyz="0.012 0 -0.005224" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.006336" length="0.021552" />
      </geometry>
    </collision>
  </link>
  <link name="little_tip" />
  <joint name="little_tip_fixed" type="fixed">
    <origin xyz="0.01566 0 -0.01156" rpy="0 -0 0" />
    <parent link="little_distal" />
    <child link="little_tip" />
  </joint>
  <joint name="little_dip" type="revolute">
    <origin xyz="0.03 0 0" rpy="0 -0 0" />
    <parent link="little_middle" />
    <child link="little_distal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.05" upper="1.4" effort="10" velocity="5" />
    <dynamics damping="0.02" friction="0" />
    <mimic joint="little_pip" multiplier="0.75" offset="0" />
  </joint>
  <joint name="little_pip" type="revolute">
    <origin xyz="0.05 0 0" rpy="0 -0 0" />
    <parent link="little_proximal" />
    <child link="little_middle" />
    <axis xyz="0 1 0" />
    <limit lower="0" upper="1.75" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="little_mcp_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="little_base" />
    <child link="little_proximal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.35" upper="1.6" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="little_mcp_abd" type="revolute">
    <origin xyz="0.108 -0.014 0" rpy="0 -0 -0.12" />
    <parent link="little_metacarpal" />
    <child link="little_base" />
    <axis xyz="0 0 1" />
    <limit lower="-0.4" upper="0.2" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="palm_little" type="revolute">
    <origin xyz="0 -0.031 0" rpy="0 -0 0" />
    <parent link="ring_metacarpal" />
    <child link="little_metacarpal" />
    <axis xyz="1 0 0" />
    <limit lower="0" upper="0.45" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="palm_ring" type="revolute">
    <origin xyz="0.02 -0.002 0" rpy="0 -0 0" />
    <parent link="palm" />
    <child link="ring_metacarpal" />
    <axis xyz="1 0 0" />
    <limit lower="0" upper="0.3" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <link name="thumb_base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.015" />
      <inertia ixx="3e-06" iyy="3e-06" izz="3e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
  </link>
  <link name="thumb_metacarpal">
    <inertial>
      <origin xyz="0.0395 0 0" rpy="0 -0 0" />
      <mass value="0.08" />
      <inertia ixx="9.144576e-06" iyy="4.61789546667e-05" izz="4.61789546667e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="thumb_metacarpal_geom">
      <origin xyz="0.0395 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01512" length="0.10924" />
      </geometry>
    </visual>
    <collision name="thumb_metacarpal_geom">
      <origin xyz="0.0395 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.01512" length="0.10924" />
      </geometry>
    </collision>
  </link>
  <link name="thumb_mcp_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <mass value="0.01" />
      <inertia ixx="2e-06" iyy="2e-06" izz="2e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="thumb_mcp_knuckle">
      <origin xyz="0 0 0" rpy="0 -0 0" />
      <geometry>
        <cylinder radius="0.0081" length="0.02835" />
      </geometry>
    </visual>
  </link>
  <link name="thumb_proximal">
    <inertial>
      <origin xyz="0.028 0 0" rpy="0 -0 0" />
      <mass value="0.04" />
      <inertia ixx="3.645e-06" iyy="1.22758333333e-05" izz="1.22758333333e-05" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="thumb_proximal_geom">
      <origin xyz="0.028 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0135" length="0.083" />
      </geometry>
    </visual>
    <collision name="thumb_proximal_geom">
      <origin xyz="0.028 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.0135" length="0.083" />
      </geometry>
    </collision>
  </link>
  <link name="thumb_distal">
    <inertial>
      <origin xyz="0.0215 0 0" rpy="0 -0 0" />
      <mass value="0.025" />
      <inertia ixx="2.1434878125e-06" iyy="4.92382723958e-06" izz="4.92382723958e-06" ixy="0" ixz="0" iyz="0" />
    </inertial>
    <visual name="thumb_distal_geom">
      <origin xyz="0.0149525 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.013095" length="0.056095" />
      </geometry>
    </visual>
    <collision name="thumb_distal_geom">
      <origin xyz="0.0149525 0 0" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.013095" length="0.056095" />
      </geometry>
    </collision>
    <visual name="thumb_tip_pad">
      <origin xyz="0.0209725 0 -0.006238" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.007857" length="0.033579" />
      </geometry>
    </visual>
    <collision name="thumb_tip_pad">
      <origin xyz="0.0209725 0 -0.006238" rpy="0 1.57079632679 -0" />
      <geometry>
        <cylinder radius="0.007857" length="0.033579" />
      </geometry>
    </collision>
  </link>
  <link name="thumb_tip" />
  <joint name="thumb_tip_fixed" type="fixed">
    <origin xyz="0.02494 0 -0.014095" rpy="0 -0 0" />
    <parent link="thumb_distal" />
    <child link="thumb_tip" />
  </joint>
  <joint name="thumb_ip" type="revolute">
    <origin xyz="0.056 0 0" rpy="0 -0 0" />
    <parent link="thumb_proximal" />
    <child link="thumb_distal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.3" upper="1.4" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="thumb_mcp_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="thumb_mcp_link" />
    <child link="thumb_proximal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.2" upper="1.1" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="thumb_mcp_abd" type="revolute">
    <origin xyz="0.079 0 0" rpy="0 -0 0" />
    <parent link="thumb_metacarpal" />
    <child link="thumb_mcp_link" />
    <axis xyz="0 0 1" />
    <limit lower="-0.35" upper="0.35" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="thumb_cmc_flex" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="thumb_base" />
    <child link="thumb_metacarpal" />
    <axis xyz="0 1 0" />
    <limit lower="-0.3" upper="1.05" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="thumb_cmc_rot" type="revolute">
    <origin xyz="0.055 0.052 -0.01" rpy="-1.57079632679 -0 0.872664625997" />
    <parent link="palm" />
    <child link="thumb_base" />
    <axis xyz="-0.480071433104 0 0.877229399369" />
    <limit lower="0" upper="1.75" effort="10" velocity="5" />
    <dynamics damping="0.05" friction="0" />
  </joint>
  <joint name="wrist_yaw" type="revolute">
    <origin xyz="0 0 0" rpy="0 -0 0" />
    <parent link="wrist_link" />
    <child link="palm" />
    <axis xyz="0 0 1" />
    <limit lower="-0.52" upper="0.35" effort="10" velocity="5" />
    <dynamics damping="0.5" friction="0" />
  </joint>
  <joint name="wrist_pitch" type="revolute">
    <origin xyz="0.045 0 0" rpy="0 -0 0" />
    <parent link="hand_mount" />
    <child link="wrist_link" />
    <axis xyz="0 1 0" />
    <limit lower="-1.05" upper="1.05" effort="10" velocity="5" />
    <dynamics damping="0.5" friction="0" />
  </joint>
</robot>
