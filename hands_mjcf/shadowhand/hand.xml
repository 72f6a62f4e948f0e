<mujoco model="shadow_right">
  <compiler angle="radian" meshdir="../../../shared/assets/hands/shadowhand" inertiafromgeom="false" />

  <asset>
    <mesh name="mesh0_forearm_E3M5" content_type="model/obj" file="meshes/visual/forearm_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh1_wrist_E3M5" content_type="model/obj" file="meshes/visual/wrist_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh2_palm_E3M5" content_type="model/obj" file="meshes/visual/palm_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh3_f_knuckle_E3M5" content_type="model/obj" file="meshes/visual/f_knuckle_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh4_f_proximal_E3M5" content_type="model/obj" file="meshes/visual/f_proximal_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh5_f_middle_E3M5" content_type="model/obj" file="meshes/visual/f_middle_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh6_f_distal_pst" content_type="model/obj" file="meshes/visual/f_distal_pst.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh7_lf_metacarpal_E3M5" content_type="model/obj" file="meshes/visual/lf_metacarpal_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh8_th_proximal_E3M5" content_type="model/obj" file="meshes/visual/th_proximal_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh9_th_middle_E3M5" content_type="model/obj" file="meshes/visual/th_middle_E3M5.obj" scale="0.001 0.001 0.001" />
    <mesh name="mesh10_th_distal_pst" content_type="model/obj" file="meshes/visual/th_distal_pst.obj" scale="0.001 0.001 0.001" />
  </asset>

  <worldbody>
    <body name="world_link">
      <inertial pos="0 0 0.09" quat="0.707107 0 -0.707107 0" mass="3" diaginertia="0.00744 0.0138 0.0138" />
      <joint name="wrist_tx" type="slide" axis="1 0 0" limited="false" />
      <joint name="wrist_ty" type="slide" axis="0 1 0" limited="false" />
      <joint name="wrist_tz" type="slide" limited="false" />
      <joint name="wrist_rx" axis="1 0 0" limited="false" />
      <joint name="wrist_ry" axis="0 1 0" limited="false" />
      <joint name="wrist_rz" limited="false" />
      <geom name="forearm_visual0" pos="0 0 0" quat="0.707109 0 0 0.707105" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh0_forearm_E3M5" />
      <geom name="forearm_collision" size="0.0674995 0.0461661" pos="-1.0272e-05 1.2014e-05 0.113782" quat="0.999795 -7.8037e-05 -0.000176143 0.0202492" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
      <body name="wrist" pos="0.01 -6.3e-08 0.21301" quat="0.707109 0 0 0.707105">
        <inertial pos="0 0 0.029" quat="0.707107 0.707107 0 0" mass="0.1" diaginertia="3.5e-05 4.38e-05 6.4e-05" />
        <joint name="WRJ2" range="-0.523599 0.174533" axis="0 1 0" limited="true" />
        <geom name="wrist_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_wrist_E3M5" />
        <geom name="wrist_collision" size="0.01309 0.0248047 0.0283063" pos="0.00259981 -4.2e-07 0.0157959" quat="0.499983 0.500016 -0.500016 -0.499984" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="palm" pos="0 0 0.034">
          <inertial pos="0 0 0.035" quat="0.5 -0.5 -0.5 -0.5" mass="0.3" diaginertia="0.000191 0.0003581 0.0005287" />
          <joint name="WRJ1" range="-0.698132 0.488692" axis="1 0 0" limited="true" />
          <geom name="palm_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_palm_E3M5" />
          <geom name="palm_collision" size="0.0154169 0.0358171 0.0498789" pos="0.000129455 -0.00685147 0.0477519" quat="0.000661236 0.707632 0.706571 -0.00372301" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="ffknuckle" pos="0.033 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="2.6e-07 2.6e-07 3.2e-07" />
            <joint name="FFJ4" range="-0.349066 0.349066" axis="0 -1 0" limited="true" />
            <geom name="ffknuckle_visual0" pos="0 0 0.0005" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_f_knuckle_E3M5" />
            <geom name="ffknuckle_collision" size="0.00552234 0.00804254 0.00827085" pos="2e-08 -0.000242783 0.000493041" quat="0.000164539 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="ffproximal">
              <inertial pos="0 0 0.0225" quat="0.5 -0.5 -0.5 -0.5" mass="0.03" diaginertia="1.8e-06 9.8e-06 1e-05" />
              <joint name="FFJ3" range="-0.261799 1.5708" axis="1 0 0" limited="true" />
              <geom name="ffproximal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_f_proximal_E3M5" />
              <geom name="ffproximal_collision" size="0.00911643 0.0207869" pos="8.469e-06 -0.000992747 0.0220109" quat="4.5e-08 -0.00142046 -2.2e-08 -0.999999" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="ffmiddle" pos="0 0 0.045">
                <inertial pos="0 0 0.0125" quat="0.5 -0.5 -0.5 -0.5" mass="0.017" diaginertia="8.7e-07 2.6e-06 2.7e-06" />
                <joint name="FFJ2" range="0 1.5708" axis="1 0 0" limited="true" />
                <geom name="ffmiddle_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_f_middle_E3M5" />
                <geom name="ffmiddle_collision" size="0.00901139 0.0109318" pos="-2.1e-08 -0.000737557 0.0119178" quat="0.999818 0.0190518 -9.22e-07 -2.2703e-05" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <body name="ffdistal" pos="0 0 0.025">
                  <inertial pos="0 0 0.0121157" quat="0.5 -0.5 -0.5 -0.5" mass="0.121" diaginertia="5.3e-06 9.59438e-06 1.11944e-05" />
                  <joint name="FFJ1" range="0 1.5708" axis="1 0 0" limited="true" />
                  <geom name="ffdistal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_f_distal_pst" />
                  <geom name="ffdistal_collision" size="0.00609366 0.00728359 0.0115926" pos="-2.8388e-05 -0.000169006 0.0183746" quat="2.38e-07 0.707106 -0.707107 -1.69e-07" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                </body>
              </body>
            </body>
          </body>
          <body name="mfknuckle" pos="0.011 0 0.099">
            <inertial pos="0 0 0" mass="0.008" diaginertia="2.6e-07 2.6e-07 3.2e-07" />
            <joint name="MFJ4" range="-0.349066 0.349066" axis="0 -1 0" limited="true" />
            <geom name="mfknuckle_visual0" pos="0 0 0.0005" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_f_knuckle_E3M5" />
            <geom name="mfknuckle_collision" size="0.00552234 0.00804254 0.00827085" pos="2e-08 -0.000242783 0.000493041" quat="0.000164539 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="mfproximal">
              <inertial pos="0 0 0.0225" quat="0.5 -0.5 -0.5 -0.5" mass="0.03" diaginertia="1.8e-06 9.8e-06 1e-05" />
              <joint name="MFJ3" range="-0.261799 1.5708" axis="1 0 0" limited="true" />
              <geom name="mfproximal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_f_proximal_E3M5" />
              <geom name="mfproximal_collision" size="0.00911643 0.0207869" pos="8.469e-06 -0.000992747 0.0220109" quat="4.5e-08 -0.00142046 -2.2e-08 -0.999999" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="mfmiddle" pos="0 0 0.045">
                <inertial pos="0 0 0.0125" quat="0.5 -0.5 -0.5 -0.5" mass="0.017" diaginertia="8.7e-07 2.6e-06 2.7e-06" />
                <joint name="MFJ2" range="0 1.5708" axis="1 0 0" limited="true" />
                <geom name="mfmiddle_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_f_middle_E3M5" />
                <geom name="mfmiddle_collision" size="0.00901139 0.0109318" pos="-2.1e-08 -0.000737557 0.0119178" quat="0.999818 0.0190518 -9.22e-07 -2.2703e-05" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <body name="mfdistal" pos="0 0 0.025">
                  <inertial pos="0 0 0.0121157" quat="0.5 -0.5 -0.5 -0.5" mass="0.121" diaginertia="5.3e-06 9.59438e-06 1.11944e-05" />
                  <joint name="MFJ1" range="0 1.5708" axis="1 0 0" limited="true" />
                  <geom name="mfdistal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_f_distal_pst" />
                  <geom name="mfdistal_collision" size="0.00609366 0.00728359 0.0115926" pos="-2.8388e-05 -0.000169006 0.0183746" quat="2.38e-07 0.707106 -0.707107 -1.69e-07" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                </body>
              </body>
            </body>
          </body>
          <body name="rfknuckle" pos="-0.011 0 0.095">
            <inertial pos="0 0 0" mass="0.008" diaginertia="2.6e-07 2.6e-07 3.2e-07" />
            <joint name="RFJ4" range="-0.349066 0.349066" axis="0 1 0" limited="true" />
            <geom name="rfknuckle_visual0" pos="0 0 0.0005" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_f_knuckle_E3M5" />
            <geom name="rfknuckle_collision" size="0.00552234 0.00804254 0.00827085" pos="2e-08 -0.000242783 0.000493041" quat="0.000164539 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="rfproximal">
              <inertial pos="0 0 0.0225" quat="0.5 -0.5 -0.5 -0.5" mass="0.03" diaginertia="1.8e-06 9.8e-06 1e-05" />
              <joint name="RFJ3" range="-0.261799 1.5708" axis="1 0 0" limited="true" />
              <geom name="rfproximal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_f_proximal_E3M5" />
              <geom name="rfproximal_collision" size="0.00911643 0.0207869" pos="8.469e-06 -0.000992747 0.0220109" quat="4.5e-08 -0.00142046 -2.2e-08 -0.999999" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="rfmiddle" pos="0 0 0.045">
                <inertial pos="0 0 0.0125" quat="0.5 -0.5 -0.5 -0.5" mass="0.017" diaginertia="8.7e-07 2.6e-06 2.7e-06" />
                <joint name="RFJ2" range="0 1.5708" axis="1 0 0" limited="true" />
                <geom name="rfmiddle_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_f_middle_E3M5" />
                <geom name="rfmiddle_collision" size="0.00901139 0.0109318" pos="-2.1e-08 -0.000737557 0.0119178" quat="0.999818 0.0190518 -9.22e-07 -2.2703e-05" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <body name="rfdistal" pos="0 0 0.025">
                  <inertial pos="0 0 0.0121157" quat="0.5 -0.5 -0.5 -0.5" mass="0.121" diaginertia="5.3e-06 9.59438e-06 1.11944e-05" />
                  <joint name="RFJ1" range="0 1.5708" axis="1 0 0" limited="true" />
                  <geom name="rfdistal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_f_distal_pst" />
                  <geom name="rfdistal_collision" size="0.00609366 0.00728359 0.0115926" pos="-2.8388e-05 -0.000169006 0.0183746" quat="2.38e-07 0.707106 -0.707107 -1.69e-07" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                </body>
              </body>
            </body>
          </body>
          <body name="lfmetacarpal" pos="-0.033 0 0.02071" quat="0.887018 0 -0.461735 0">
            <inertial pos="0.0317487 0 0.0223529" quat="0.212642 -0.212642 0.674376 0.674376" mass="0.03" diaginertia="4.272e-06 1.45e-05 1.638e-05" />
            <joint name="LFJ5" range="0 0.785398" axis="1 0 0" limited="true" />
            <geom name="lfmetacarpal_visual0" quat="0.887018 0 0.461735 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_lf_metacarpal_E3M5" />
            <geom name="lfmetacarpal_collision" size="0.0118332 0.0202268" pos="0.0341065 0.000243134 0.0217171" quat="0.0001246 0.942701 2.2183e-05 -0.333638" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="lfknuckle" pos="0.0539727 0 0.0377946" quat="0.887018 0 0.461735 0">
              <inertial pos="0 0 0" mass="0.008" diaginertia="2.6e-07 2.6e-07 3.2e-07" />
              <joint name="LFJ4" range="-0.349066 0.349066" axis="0 1 0" limited="true" />
              <geom name="lfknuckle_visual0" pos="0 0 0.0005" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_f_knuckle_E3M5" />
              <geom name="lfknuckle_collision" size="0.00552234 0.00804254 0.00827085" pos="2e-08 -0.000242783 0.000493041" quat="0.000164539 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="lfproximal">
                <inertial pos="0 0 0.0225" quat="0.5 -0.5 -0.5 -0.5" mass="0.03" diaginertia="1.8e-06 9.8e-06 1e-05" />
                <joint name="LFJ3" range="-0.261799 1.5708" axis="1 0 0" limited="true" />
                <geom name="lfproximal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_f_proximal_E3M5" />
                <geom name="lfproximal_collision" size="0.00911643 0.0207869" pos="8.469e-06 -0.000992747 0.0220109" quat="4.5e-08 -0.00142046 -2.2e-08 -0.999999" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <body name="lfmiddle" pos="0 0 0.045">
                  <inertial pos="0 0 0.0125" quat="0.5 -0.5 -0.5 -0.5" mass="0.017" diaginertia="8.7e-07 2.6e-06 2.7e-06" />
                  <joint name="LFJ2" range="0 1.5708" axis="1 0 0" limited="true" />
                  <geom name="lfmiddle_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_f_middle_E3M5" />
                  <geom name="lfmiddle_collision" size="0.00901139 0.0109318" pos="-2.1e-08 -0.000737557 0.0119178" quat="0.999818 0.0190518 -9.22e-07 -2.2703e-05" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                  <body name="lfdistal" pos="0 0 0.025">
                    <inertial pos="0 0 0.0121157" quat="0.5 -0.5 -0.5 -0.5" mass="0.121" diaginertia="5.3e-06 9.59438e-06 1.11944e-05" />
                    <joint name="LFJ1" range="0 1.5708" axis="1 0 0" limited="true" />
                    <geom name="lfdistal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_f_distal_pst" />
                    <geom name="lfdistal_collision" size="0.00609366 0.00728359 0.0115926" pos="-2.8388e-05 -0.000169006 0.0183746" quat="2.38e-07 0.707106 -0.707107 -1.69e-07" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                  </body>
                </body>
              </body>
            </body>
          </body>
          <body name="thbase" pos="0.034 -0.00858 0.029" quat="0.653281 -0.270598 0.270598 -0.653281">
            <inertial pos="0 0 0" mass="0.01" diaginertia="1.6e-07 1.6e-07 1.6e-07" />
            <joint name="THJ5" range="-1.0472 1.0472" axis="0 0 -1" limited="true" />
            <geom name="thbase_visual0" size="0.0005 0.0005 0.0005" type="box" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" />
            <geom name="thbase_collision" size="0.0005 0.0005 0.0005" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="thproximal">
              <inertial pos="0 0 0.019" quat="0.707107 0 -0.707107 0" mass="0.04" diaginertia="3.13e-06 1.36e-05 1.36e-05" />
              <joint name="THJ4" range="0 1.22173" axis="0 1 0" limited="true" />
              <geom name="thproximal_visual0" quat="0.707107 0 0 0.707107" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_th_proximal_E3M5" />
              <geom name="thproximal_collision" size="0.0115496 0.0189009" pos="-0.00124185 0.000291992 0.0186246" quat="0.0198236 0.975992 0.214786 0.0302362" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="thhub" pos="0 0 0.038">
                <inertial pos="0 0 0" quat="0.707107 0 -0.707107 0" mass="0.005" diaginertia="3e-07 1e-06 1e-06" />
                <joint name="THJ3" range="-0.20944 0.20944" axis="0 1 0" limited="true" />
                <geom name="thhub_collision" size="0.00989466" pos="1.2798e-05 1.442e-05 3.178e-06" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <body name="thmiddle">
                  <inertial pos="0 0 0.016" quat="0.707107 0 -0.707107 0" mass="0.02" diaginertia="1.21e-06 5.1e-06 5.1e-06" />
                  <joint name="THJ2" range="-0.698132 0.698132" axis="1 0 0" limited="true" />
                  <geom name="thmiddle_visual0" quat="0.707107 0 0 0.707107" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_th_middle_E3M5" />
                  <geom name="thmiddle_collision" size="0.0104837 0.0153654" pos="1.3973e-05 0.000841869 0.0150971" quat="0.000451869 -0.000848519 -0.0284928 -0.999594" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                  <body name="thdistal" pos="0 0 0.032">
                    <inertial pos="0 0 0.0138354" quat="0.5 -0.5 -0.5 -0.5" mass="0.161" diaginertia="1e-05 2.11879e-05 2.21879e-05" />
                    <joint name="THJ1" range="-0.261799 1.5708" axis="1 0 0" limited="true" />
                    <geom name="thdistal_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh10_th_distal_pst" />
                    <geom name="thdistal_collision" size="0.00757989 0.00898533 0.0133793" pos="-0.000244201 8.957e-05 0.019227" quat="0.00991694 -0.708193 0.705881 -0.00977729" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
