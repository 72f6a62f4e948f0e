<mujoco model="allegro_right">
  <compiler angle="radian" meshdir="../../../shared/assets/hands/allegro" inertiafromgeom="false" />

  <asset>
    <mesh name="mesh0_base_link" content_type="model/obj" file="meshes/visual/base_link.obj" />
    <mesh name="mesh1_link_0.0" content_type="model/obj" file="meshes/visual/link_0.0.obj" />
    <mesh name="mesh2_link_1.0" content_type="model/obj" file="meshes/visual/link_1.0.obj" />
    <mesh name="mesh3_link_2.0" content_type="model/obj" file="meshes/visual/link_2.0.obj" />
    <mesh name="mesh4_link_3.0" content_type="model/obj" file="meshes/visual/link_3.0.obj" />
    <mesh name="mesh5_link_tip" content_type="model/obj" file="meshes/visual/link_tip.obj" />
    <mesh name="mesh6_link_12.0_right" content_type="model/obj" file="meshes/visual/link_12.0_right.obj" />
    <mesh name="mesh7_link_13.0" content_type="model/obj" file="meshes/visual/link_13.0.obj" />
    <mesh name="mesh8_link_14.0" content_type="model/obj" file="meshes/visual/link_14.0.obj" />
    <mesh name="mesh9_link_15.0" content_type="model/obj" file="meshes/visual/link_15.0.obj" />
  </asset>

  <worldbody>
    <body name="base_link">
      <inertial pos="0 0 0" mass="0.4154" diaginertia="0.0001 0.0001 0.0001" />
      <joint name="wrist_tx" type="slide" axis="1 0 0" limited="false" />
      <joint name="wrist_ty" type="slide" axis="0 1 0" limited="false" />
      <joint name="wrist_tz" type="slide" limited="false" />
      <joint name="wrist_rx" axis="1 0 0" limited="false" />
      <joint name="wrist_ry" axis="0 1 0" limited="false" />
      <joint name="wrist_rz" limited="false" />
      <geom name="base_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh0_base_link" />
      <geom name="base_link_collision" size="0.018768 0.044482 0.052141" pos="-0.0091 2.3612e-05 -0.04665" quat="0 0 0.707107 0.707107" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
      <body name="link_0.0" pos="0 0.0435 -0.001542" quat="0.999048 -0.0436194 0 0">
        <inertial pos="0 0 0" quat="0 0.707107 0.707107 0" mass="0.0119" diaginertia="6.47677e-07 1.01667e-06 1.01667e-06" />
        <joint name="joint_0.0" range="-0.47 0.47" limited="true" />
        <geom name="link_0.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_link_0.0" />
        <geom name="link_0.0_collision" size="0.0098 0.011 0.01345" pos="0 0 0.011" quat="0 0 0.707107 -0.707107" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="link_1.0" pos="0 0 0.0164">
          <inertial pos="0 0 0" mass="0.065" diaginertia="3.17176e-05 2.98497e-05 6.02962e-06" />
          <joint name="joint_1.0" range="-0.196 1.61" axis="0 1 0" limited="true" />
          <geom name="link_1.0_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_link_1.0" />
          <geom name="link_1.0_collision" size="0.0098 0.0135 0.0358" pos="0 -5e-05 0.027" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="link_2.0" pos="0 0 0.054">
            <inertial pos="0 0 0" mass="0.0355" diaginertia="1.06241e-05 9.60396e-06 3.2931e-06" />
            <joint name="joint_2.0" range="-0.174 1.709" axis="0 1 0" limited="true" />
            <geom name="link_2.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_link_2.0" />
            <geom name="link_2.0_collision" size="0.0098 0.0135 0.02675" pos="0 -5e-05 0.02045" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="link_3.0" pos="0 0 0.0384">
              <inertial pos="0 0 0.0249228" quat="0.707107 0.707107 0 0" mass="0.0368" diaginertia="1.68354e-05 2.0968e-05 2.68354e-05" />
              <joint name="joint_3.0" range="-0.227 1.618" axis="0 1 0" limited="true" />
              <geom name="link_3.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_link_3.0" />
              <geom name="link_3.0_collision" size="0.00980078 0.0110002 0.01345" pos="1.38e-07 5e-09 0.00470061" quat="2.9192e-05 -2.9739e-05 0.707105 0.707108" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="link_3.0_tip_visual0" pos="0 0 0.0267" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_link_tip" />
              <geom name="link_3.0_tip_collision" size="0.0122004" pos="2.531e-06 1.2071e-05 0.0271971" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="link_4.0" pos="0 0 0.0007">
        <inertial pos="0 0 0" mass="0.005" diaginertia="5.1458e-05 5.1458e-05 6.125e-05" />
        <joint name="joint_4.0" range="-0.47 0.47" limited="true" />
        <geom name="link_4.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_link_0.0" />
        <geom name="link_4.0_collision" size="0.0098 0.011 0.01345" pos="0 0 0.011" quat="0 0 0.707107 -0.707107" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="link_5.0" pos="0 0 0.0164">
          <inertial pos="0 0 0" mass="0.065" diaginertia="3.17176e-05 2.98497e-05 6.02962e-06" />
          <joint name="joint_5.0" range="-0.196 1.61" axis="0 1 0" limited="true" />
          <geom name="link_5.0_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_link_1.0" />
          <geom name="link_5.0_collision" size="0.0098 0.0135 0.0358" pos="0 -5e-05 0.027" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="link_6.0" pos="0 0 0.054">
            <inertial pos="0 0 0" mass="0.0355" diaginertia="1.06241e-05 9.60396e-06 3.2931e-06" />
            <joint name="joint_6.0" range="-0.174 1.709" axis="0 1 0" limited="true" />
            <geom name="link_6.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_link_2.0" />
            <geom name="link_6.0_collision" size="0.0098 0.0135 0.02675" pos="0 -5e-05 0.02045" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="link_7.0" pos="0 0 0.0384">
              <inertial pos="0 0 0.00767603" mass="0.0484" diaginertia="1.10861e-05 1.04907e-05 5.24176e-06" />
              <joint name="joint_7.0" range="-0.227 1.618" axis="0 1 0" limited="true" />
              <geom name="link_7.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_link_3.0" />
              <geom name="link_7.0_collision" size="0.00980078 0.0110002 0.01345" pos="1.38e-07 5e-09 0.00470061" quat="2.9192e-05 -2.9739e-05 0.707105 0.707108" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="link_7.0_tip_visual0" pos="0 0 0.0267" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_link_tip" />
              <geom name="link_7.0_tip_collision" size="0.0122004" pos="2.531e-06 1.2071e-05 0.0271971" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="link_8.0" pos="0 -0.0435 -0.001542" quat="0.999048 0.0436194 0 0">
        <inertial pos="0 0 0" mass="0.005" diaginertia="5.1458e-05 5.1458e-05 6.125e-05" />
        <joint name="joint_8.0" range="-0.47 0.47" limited="true" />
        <geom name="link_8.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_link_0.0" />
        <geom name="link_8.0_collision" size="0.0098 0.011 0.01345" pos="0 0 0.011" quat="0 0 0.707107 -0.707107" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="link_9.0" pos="0 0 0.0164">
          <inertial pos="0 0 0" mass="0.065" diaginertia="3.17176e-05 2.98497e-05 6.02962e-06" />
          <joint name="joint_9.0" range="-0.196 1.61" axis="0 1 0" limited="true" />
          <geom name="link_9.0_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_link_1.0" />
          <geom name="link_9.0_collision" size="0.0098 0.0135 0.0358" pos="0 -5e-05 0.027" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="link_10.0" pos="0 0 0.054">
            <inertial pos="0 0 0" mass="0.0355" diaginertia="1.06241e-05 9.60396e-06 3.2931e-06" />
            <joint name="joint_10.0" range="-0.174 1.709" axis="0 1 0" limited="true" />
            <geom name="link_10.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_link_2.0" />
            <geom name="link_10.0_collision" size="0.0098 0.0135 0.02675" pos="0 -5e-05 0.02045" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="link_11.0" pos="0 0 0.0384">
              <inertial pos="0 0 0.0246273" quat="0.609949 0.272756 -0.723874 0.171972" mass="0.0264" diaginertia="5.19348e-06 1.29944e-05 1.6067e-05" />
              <joint name="joint_11.0" range="-0.227 1.618" axis="0 1 0" limited="true" />
              <geom name="link_11.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_link_3.0" />
              <geom name="link_11.0_collision" size="0.00980078 0.0110002 0.01345" pos="1.38e-07 5e-09 0.00470061" quat="2.9192e-05 -2.9739e-05 0.707105 0.707108" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="link_11.0_tip_visual0" pos="0 0 0.0267" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_link_tip" />
              <geom name="link_11.0_tip_collision" size="0.0122004" pos="2.531e-06 1.2071e-05 0.0271971" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="link_12.0" pos="-0.0182 0.019333 -0.045987" quat="0.477714 -0.521334 -0.521334 -0.477714">
        <inertial pos="0 0 0" mass="0.0176" diaginertia="5.28917e-06 6.52423e-06 4.626e-06" />
        <joint name="joint_12.0" range="0.263 1.396" axis="-1 0 0" limited="true" />
        <geom name="link_12.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_link_12.0_right" />
        <geom name="link_12.0_collision" size="0.01445 0.0189975 0.0210375" pos="-0.01685 0.009 0.01675" quat="0 0.707107 -0.707107 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="link_13.0" pos="-0.027 0.005 0.0399">
          <inertial pos="0 0 0" mass="0.0119" diaginertia="1.19755e-06 8.60925e-07 1.09854e-06" />
          <joint name="joint_13.0" range="-0.105 1.163" limited="true" />
          <geom name="link_13.0_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_link_13.0" />
          <geom name="link_13.0_collision" size="0.0098 0.011 0.01345" pos="0 0 0.010833" quat="0 0 0.707107 -0.707107" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="link_14.0" pos="0 0 0.0177">
            <inertial pos="0 0 0" mass="0.038" diaginertia="1.63123e-05 1.52203e-05 3.52501e-06" />
            <joint name="joint_14.0" range="-0.189 1.644" axis="0 1 0" limited="true" />
            <geom name="link_14.0_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_link_14.0" />
            <geom name="link_14.0_collision" size="0.0098 0.0135 0.03325" pos="0 5e-05 0.02445" quat="0 0 1 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="link_15.0" pos="0 0 0.0514">
              <inertial pos="0 0 0.0164072" quat="0.618944 0.321457 -0.716537 0.0122078" mass="0.0556" diaginertia="2.81134e-05 5.08727e-05 7.36465e-05" />
              <joint name="joint_15.0" range="-0.162 1.719" axis="0 1 0" limited="true" />
              <geom name="link_15.0_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_link_15.0" />
              <geom name="link_15.0_collision" size="0.00985065 0.0135331 0.0200556" pos="-6.982e-06 5.0281e-05 0.0112519" quat="0.999998 7.971e-06 0.000384476 0.00172336" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="link_15.0_tip_visual0" pos="0 0 0.0423" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_link_tip" />
              <geom name="link_15.0_tip_collision" size="0.0122004" pos="2.531e-06 1.2071e-05 0.0427971" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
