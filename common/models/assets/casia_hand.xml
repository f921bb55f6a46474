<mujoco model="casia_hand">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.002" integrator="discrete" cone="elliptic" impratio="10" />
  <worldbody>
    <body name="hand_fixture">
      <inertial pos="0 0 0" mass="0.001" diaginertia="1e-06 1e-06 1e-06" />
      <body name="hand_mount" gravcomp="1">
        <inertial pos="0.02 0 0" mass="0.2" diaginertia="0.00016 9.5e-05 9.5e-05" />
        <geom name="hand_mount_geom" type="cylinder" size="0.036 0.014" pos="0.016 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.55 0.56 0.6 1" contype="1" conaffinity="3" />
        <geom name="hand_flange_plate" type="cylinder" size="0.05 0.004" pos="0.004 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.2 0.2 0.22 1" contype="1" conaffinity="3" />
        <site name="hand_base" size="0.004" group="4" rgba="1 0.1 0.1 0.8" />
        <body name="wrist_link" pos="0.045 0 0" gravcomp="1">
          <inertial pos="0 0 0" mass="0.12" diaginertia="6.352e-05 2.904e-05 6.352e-05" />
          <joint name="wrist_pitch" type="hinge" axis="0 1 0" range="-1.05 1.05" armature="0.02" damping="0.5" />
          <geom name="wrist_knuckle" type="cylinder" size="0.022 0.034" quat="0.707106781187 -0.707106781187 0 0" rgba="0.55 0.56 0.6 1" contype="1" conaffinity="3" />
          <body name="palm" gravcomp="1">
            <inertial pos="0.075 0.02 0" mass="0.45" diaginertia="0.00030615 0.00060615 0.00078" />
            <joint name="wrist_yaw" type="hinge" axis="0 0 1" range="-0.52 0.35" armature="0.02" damping="0.5" />
            <geom name="palm_geom" type="box" size="0.062 0.03275 0.021" pos="0.074 0.03125 0" rgba="0.72 0.73 0.76 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
            <geom name="palm_heel" type="capsule" size="0.02 0.045" pos="0.022 0 -0.002" quat="0.707106781187 0.707106781187 0 0" rgba="0.72 0.73 0.76 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
            <geom name="palm_thenar" type="ellipsoid" size="0.042 0.022 0.008" pos="0.052 0.04 -0.019" quat="0.955336489126 0 0 0.295520206661" rgba="0.72 0.73 0.76 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
            <site name="palm_center" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.085 0 -0.021" />
            <body name="index_base" pos="0.142 0.048 0" quat="0.999550033749 0 0 0.0299955002025" gravcomp="1">
              <inertial pos="0 0 0" mass="0.012" diaginertia="2e-06 2e-06 2e-06" />
              <joint name="index_mcp_abd" type="hinge" axis="0 0 1" range="-0.2 0.35" armature="0.002" damping="0.05" />
              <geom name="index_knuckle" type="cylinder" size="0.0075 0.013125" rgba="0.55 0.56 0.6 1" contype="0" conaffinity="0" group="1" />
              <body name="index_proximal" gravcomp="1">
                <inertial pos="0.03 0 0" mass="0.05" diaginertia="3.90625e-06 1.6953125e-05 1.6953125e-05" />
                <joint name="index_mcp_flex" type="hinge" axis="0 1 0" range="-0.35 1.6" armature="0.002" damping="0.05" />
                <geom name="index_proximal_geom" type="capsule" size="0.0125 0.03" pos="0.03 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                <body name="index_middle" pos="0.06 0 0" gravcomp="1">
                  <inertial pos="0.018 0 0" mass="0.03" diaginertia="2.2509375e-06 4.36546875e-06 4.36546875e-06" />
                  <joint name="index_pip" type="hinge" axis="0 1 0" range="0 1.75" armature="0.0015" damping="0.05" />
                  <geom name="index_middle_geom" type="capsule" size="0.01225 0.018" pos="0.018 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                  <body name="index_distal" pos="0.036 0 0" gravcomp="1">
                    <inertial pos="0.015 0 0" mass="0.022" diaginertia="1.584e-06 2.442e-06 2.442e-06" />
                    <joint name="index_dip" type="hinge" axis="0 1 0" range="-0.05 1.4" armature="0.001" damping="0.02" />
                    <geom name="index_distal_geom" type="capsule" size="0.012 0.009" pos="0.009 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                    <geom name="index_tip_pad" type="capsule" size="0.0072 0.0048" pos="0.0132 0 -0.0058" quat="0.707106781187 0 0.707106781187 0" rgba="0.08 0.08 0.09 1" contype="1" conaffinity="3" friction="1.5 0.02 0.002" condim="4" />
                    <site name="index_tip" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.0174 0 -0.013" />
                  </body>
                </body>
              </body>
            </body>
            <body name="middle_base" pos="0.147 0.016 0" gravcomp="1">
              <inertial pos="0 0 0" mass="0.012" diaginertia="2e-06 2e-06 2e-06" />
              <joint name="middle_mcp_abd" type="hinge" axis="0 0 1" range="-0.3 0.3" armature="0.002" damping="0.05" />
              <geom name="middle_knuckle" type="cylinder" size="0.00768 0.01344" rgba="0.55 0.56 0.6 1" contype="0" conaffinity="0" group="1" />
              <body name="middle_proximal" gravcomp="1">
                <inertial pos="0.0335 0 0" mass="0.05" diaginertia="4.096e-06 2.07521666667e-05 2.07521666667e-05" />
                <joint name="middle_mcp_flex" type="hinge" axis="0 1 0" range="-0.35 1.6" armature="0.002" damping="0.05" />
                <geom name="middle_proximal_geom" type="capsule" size="0.0128 0.0335" pos="0.0335 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                <body name="middle_middle" pos="0.067 0 0" gravcomp="1">
                  <inertial pos="0.021 0 0" mass="0.03" diaginertia="2.36027904e-06 5.59013952e-06 5.59013952e-06" />
                  <joint name="middle_pip" type="hinge" axis="0 1 0" range="0 1.75" armature="0.0015" damping="0.05" />
                  <geom name="middle_middle_geom" type="capsule" size="0.012544 0.021" pos="0.021 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                  <body name="middle_distal" pos="0.042 0 0" gravcomp="1">
                    <inertial pos="0.016 0 0" mass="0.022" diaginertia="1.660944384e-06 2.70780552533e-06 2.70780552533e-06" />
                    <joint name="middle_dip" type="hinge" axis="0 1 0" range="-0.05 1.4" armature="0.001" damping="0.02" />
                    <geom name="middle_distal_geom" type="capsule" size="0.012288 0.009856" pos="0.009856 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                    <geom name="middle_tip_pad" type="capsule" size="0.0073728 0.005376" pos="0.014336 0 -0.0059152" quat="0.707106781187 0 0.707106781187 0" rgba="0.08 0.08 0.09 1" contype="1" conaffinity="3" friction="1.5 0.02 0.002" condim="4" />
                    <site name="middle_tip" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.01856 0 -0.013288" />
                  </body>
                </body>
              </body>
            </body>
            <body name="ring_metacarpal" pos="0.02 -0.002 0" gravcomp="1">
              <inertial pos="0.055 -0.015 0" mass="0.06" diaginertia="1.332e-05 6.932e-05 6.5e-05" />
              <joint name="palm_ring" type="hinge" axis="1 0 0" range="0 0.3" armature="0.004" damping="0.05" />
              <geom name="ring_metacarpal_geom" type="box" size="0.057 0.0145 0.021" pos="0.054 -0.0155 -0" rgba="0.72 0.73 0.76 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
              <body name="ring_base" pos="0.121 -0.014 0" quat="0.999687516276 -0 -0 -0.0249973959147" gravcomp="1">
                <inertial pos="0 0 0" mass="0.012" diaginertia="2e-06 2e-06 2e-06" />
                <joint name="ring_mcp_abd" type="hinge" axis="0 0 1" range="-0.3 0.2" armature="0.002" damping="0.05" />
                <geom name="ring_knuckle" type="cylinder" size="0.00732 0.01281" rgba="0.55 0.56 0.6 1" contype="0" conaffinity="0" group="1" />
                <body name="ring_proximal" gravcomp="1">
                  <inertial pos="0.0315 0 0" mass="0.05" diaginertia="3.721e-06 1.8398e-05 1.8398e-05" />
                  <joint name="ring_mcp_flex" type="hinge" axis="0 1 0" range="-0.35 1.6" armature="0.002" damping="0.05" />
                  <geom name="ring_proximal_geom" type="capsule" size="0.0122 0.0315" pos="0.0315 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                  <body name="ring_middle" pos="0.063 0 0" gravcomp="1">
                    <inertial pos="0.02 0 0" mass="0.03" diaginertia="2.14418904e-06 5.07209452e-06 5.07209452e-06" />
                    <joint name="ring_pip" type="hinge" axis="0 1 0" range="0 1.75" armature="0.0015" damping="0.05" />
                    <geom name="ring_middle_geom" type="capsule" size="0.011956 0.02" pos="0.02 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                    <body name="ring_distal" pos="0.04 0 0" gravcomp="1">
                      <inertial pos="0.0155 0 0" mass="0.022" diaginertia="1.508880384e-06 2.51627352533e-06 2.51627352533e-06" />
                      <joint name="ring_dip" type="hinge" axis="0 1 0" range="-0.05 1.4" armature="0.001" damping="0.02" />
                      <geom name="ring_distal_geom" type="capsule" size="0.011712 0.009644" pos="0.009644 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                      <geom name="ring_tip_pad" type="capsule" size="0.0070272 0.005304" pos="0.013984 0 -0.0056848" quat="0.707106781187 0 0.707106781187 0" rgba="0.08 0.08 0.09 1" contype="1" conaffinity="3" friction="1.5 0.02 0.002" condim="4" />
                      <site name="ring_tip" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.01798 0 -0.012712" />
                    </body>
                  </body>
                </body>
              </body>
              <body name="little_metacarpal" pos="0 -0.031 0" gravcomp="1">
                <inertial pos="0.05 -0.014 0" mass="0.05" diaginertia="1.06166666667e-05 4.90166666667e-05 4.49333333333e-05" />
                <joint name="palm_little" type="hinge" axis="1 0 0" range="0 0.45" armature="0.004" damping="0.05" />
                <geom name="little_metacarpal_geom" type="box" size="0.049 0.01425 0.021" pos="0.049 -0.01525 -0" rgba="0.72 0.73 0.76 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                <body name="little_base" pos="0.108 -0.014 0" quat="0.998200539935 -0 -0 -0.0599640064794" gravcomp="1">
                  <inertial pos="0 0 0" mass="0.012" diaginertia="2e-06 2e-06 2e-06" />
                  <joint name="little_mcp_abd" type="hinge" axis="0 0 1" range="-0.4 0.2" armature="0.002" damping="0.05" />
                  <geom name="little_knuckle" type="cylinder" size="0.0066 0.01155" rgba="0.55 0.56 0.6 1" contype="0" conaffinity="0" group="1" />
                  <body name="little_proximal" gravcomp="1">
                    <inertial pos="0.025 0 0" mass="0.05" diaginertia="3.025e-06 1.19291666667e-05 1.19291666667e-05" />
                    <joint name="little_mcp_flex" type="hinge" axis="0 1 0" range="-0.35 1.6" armature="0.002" damping="0.05" />
                    <geom name="little_proximal_geom" type="capsule" size="0.011 0.025" pos="0.025 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                    <body name="little_middle" pos="0.05 0 0" gravcomp="1">
                      <inertial pos="0.015 0 0" mass="0.03" diaginertia="1.743126e-06 3.121563e-06 3.121563e-06" />
                      <joint name="little_pip" type="hinge" axis="0 1 0" range="0 1.75" armature="0.0015" damping="0.05" />
                      <geom name="little_middle_geom" type="capsule" size="0.01078 0.015" pos="0.015 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                      <body name="little_distal" pos="0.03 0 0" gravcomp="1">
                        <inertial pos="0.0135 0 0" mass="0.022" diaginertia="1.2266496e-06 1.9498248e-06 1.9498248e-06" />
                        <joint name="little_dip" type="hinge" axis="0 1 0" range="-0.05 1.4" armature="0.001" damping="0.02" />
                        <geom name="little_distal_geom" type="capsule" size="0.01056 0.00822" pos="0.00822 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                        <geom name="little_tip_pad" type="capsule" size="0.006336 0.00444" pos="0.012 0 -0.005224" quat="0.707106781187 0 0.707106781187 0" rgba="0.08 0.08 0.09 1" contype="1" conaffinity="3" friction="1.5 0.02 0.002" condim="4" />
                        <site name="little_tip" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.01566 0 -0.01156" />
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
            <body name="thumb_base" pos="0.055 0.052 -0.01" quat="0.640856382056 -0.640856382056 -0.29883623873 0.29883623873" gravcomp="1">
              <inertial pos="0 0 0" mass="0.015" diaginertia="3e-06 3e-06 3e-06" />
              <joint name="thumb_cmc_rot" type="hinge" axis="-0.480071433104 0 0.877229399369" range="0 1.75" armature="0.003" damping="0.05" />
              <body name="thumb_metacarpal" gravcomp="1">
                <inertial pos="0.0395 0 0" mass="0.08" diaginertia="9.144576e-06 4.61789546667e-05 4.61789546667e-05" />
                <joint name="thumb_cmc_flex" type="hinge" axis="0 1 0" range="-0.3 1.05" armature="0.003" damping="0.05" />
                <geom name="thumb_metacarpal_geom" type="capsule" size="0.01512 0.0395" pos="0.0395 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                <body name="thumb_mcp_link" pos="0.079 0 0" gravcomp="1">
                  <inertial pos="0 0 0" mass="0.01" diaginertia="2e-06 2e-06 2e-06" />
                  <joint name="thumb_mcp_abd" type="hinge" axis="0 0 1" range="-0.35 0.35" armature="0.002" damping="0.05" />
                  <geom name="thumb_mcp_knuckle" type="cylinder" size="0.0081 0.014175" rgba="0.55 0.56 0.6 1" contype="0" conaffinity="0" group="1" />
                  <body name="thumb_proximal" gravcomp="1">
                    <inertial pos="0.028 0 0" mass="0.04" diaginertia="3.645e-06 1.22758333333e-05 1.22758333333e-05" />
                    <joint name="thumb_mcp_flex" type="hinge" axis="0 1 0" range="-0.2 1.1" armature="0.002" damping="0.05" />
                    <geom name="thumb_proximal_geom" type="capsule" size="0.0135 0.028" pos="0.028 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                    <body name="thumb_distal" pos="0.056 0 0" gravcomp="1">
                      <inertial pos="0.0215 0 0" mass="0.025" diaginertia="2.1434878125e-06 4.92382723958e-06 4.92382723958e-06" />
                      <joint name="thumb_ip" type="hinge" axis="0 1 0" range="-0.3 1.4" armature="0.0015" damping="0.05" />
                      <geom name="thumb_distal_geom" type="capsule" size="0.013095 0.0149525" pos="0.0149525 0 0" quat="0.707106781187 0 0.707106781187 0" rgba="0.3 0.31 0.34 1" contype="1" conaffinity="3" friction="1 0.01 0.001" />
                      <geom name="thumb_tip_pad" type="capsule" size="0.007857 0.0089325" pos="0.0209725 0 -0.006238" quat="0.707106781187 0 0.707106781187 0" rgba="0.08 0.08 0.09 1" contype="1" conaffinity="3" friction="1.5 0.02 0.002" condim="4" />
                      <site name="thumb_tip" size="0.004" group="4" rgba="1 0.1 0.1 0.8" pos="0.02494 0 -0.014095" />
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="hand_mount" body2="wrist_link" />
    <exclude body1="hand_mount" body2="palm" />
    <exclude body1="palm" body2="thumb_metacarpal" />
    <exclude body1="thumb_metacarpal" body2="thumb_proximal" />
    <exclude body1="palm" body2="little_metacarpal" />
    <exclude body1="palm" body2="index_proximal" />
    <exclude body1="palm" body2="middle_proximal" />
    <exclude body1="palm" body2="ring_proximal" />
    <exclude body1="palm" body2="little_proximal" />
    <exclude body1="ring_metacarpal" body2="ring_proximal" />
    <exclude body1="little_metacarpal" body2="little_proximal" />
    <exclude body1="ring_metacarpal" body2="little_proximal" />
    <exclude body1="little_metacarpal" body2="ring_proximal" />
    <exclude body1="ring_metacarpal" body2="middle_proximal" />
    <exclude body1="wrist_link" body2="ring_metacarpal" />
    <exclude body1="wrist_link" body2="little_metacarpal" />
    <exclude body1="wrist_link" body2="thumb_metacarpal" />
  </contact>
  <equality>
    <joint name="index_dip_coupling" joint1="index_dip" joint2="index_pip" polycoef="0 0.75 0 0 0" solref="0.005 1" />
    <joint name="middle_dip_coupling" joint1="middle_dip" joint2="middle_pip" polycoef="0 0.75 0 0 0" solref="0.005 1" />
    <joint name="ring_dip_coupling" joint1="ring_dip" joint2="ring_pip" polycoef="0 0.75 0 0 0" solref="0.005 1" />
    <joint name="little_dip_coupling" joint1="little_dip" joint2="little_pip" polycoef="0 0.75 0 0 0" solref="0.005 1" />
  </equality>
  <actuator>
    <position name="wrist_pitch" joint="wrist_pitch" kp="150" kv="3" ctrlrange="-1.05 1.05" forcerange="-15 15" />
    <position name="wrist_yaw" joint="wrist_yaw" kp="150" kv="3" ctrlrange="-0.52 0.35" forcerange="-15 15" />
    <position name="palm_ring" joint="palm_ring" kp="20" kv="0.3" ctrlrange="0 0.3" forcerange="-3 3" />
    <position name="palm_little" joint="palm_little" kp="20" kv="0.3" ctrlrange="0 0.45" forcerange="-3 3" />
    <position name="thumb_cmc_rot" joint="thumb_cmc_rot" kp="20" kv="0.3" ctrlrange="0 1.75" forcerange="-3 3" />
    <position name="thumb_cmc_flex" joint="thumb_cmc_flex" kp="20" kv="0.3" ctrlrange="-0.3 1.05" forcerange="-3 3" />
    <position name="thumb_mcp_abd" joint="thumb_mcp_abd" kp="15" kv="0.2" ctrlrange="-0.35 0.35" forcerange="-2 2" />
    <position name="thumb_mcp_flex" joint="thumb_mcp_flex" kp="20" kv="0.25" ctrlrange="-0.2 1.1" forcerange="-2.5 2.5" />
    <position name="thumb_ip" joint="thumb_ip" kp="15" kv="0.18" ctrlrange="-0.3 1.4" forcerange="-1.5 1.5" />
    <position name="index_mcp_abd" joint="index_mcp_abd" kp="15" kv="0.2" ctrlrange="-0.2 0.35" forcerange="-2 2" />
    <position name="index_mcp_flex" joint="index_mcp_flex" kp="20" kv="0.25" ctrlrange="-0.35 1.6" forcerange="-2.5 2.5" />
    <position name="index_pip" joint="index_pip" kp="15" kv="0.18" ctrlrange="0 1.75" forcerange="-1.5 1.5" />
    <position name="middle_mcp_abd" joint="middle_mcp_abd" kp="15" kv="0.2" ctrlrange="-0.3 0.3" forcerange="-2 2" />
    <position name="middle_mcp_flex" joint="middle_mcp_flex" kp="20" kv="0.25" ctrlrange="-0.35 1.6" forcerange="-2.5 2.5" />
    <position name="middle_pip" joint="middle_pip" kp="15" kv="0.18" ctrlrange="0 1.75" forcerange="-1.5 1.5" />
    <position name="ring_mcp_abd" joint="ring_mcp_abd" kp="15" kv="0.2" ctrlrange="-0.3 0.2" forcerange="-2 2" />
    <position name="ring_mcp_flex" joint="ring_mcp_flex" kp="20" kv="0.25" ctrlrange="-0.35 1.6" forcerange="-2.5 2.5" />
    <position name="ring_pip" joint="ring_pip" kp="15" kv="0.18" ctrlrange="0 1.75" forcerange="-1.5 1.5" />
    <position name="little_mcp_abd" joint="little_mcp_abd" kp="15" kv="0.2" ctrlrange="-0.4 0.2" forcerange="-2 2" />
    <position name="little_mcp_flex" joint="little_mcp_flex" kp="20" kv="0.25" ctrlrange="-0.35 1.6" forcerange="-2.5 2.5" />
    <position name="little_pip" joint="little_pip" kp="15" kv="0.18" ctrlrange="0 1.75" forcerange="-1.5 1.5" />
  </actuator>
</mujoco>
