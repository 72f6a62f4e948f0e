<mujoco model="bhand_model">
  <compiler angle="radian" meshdir="../../../shared/assets/hands/barrett" inertiafromgeom="false" />

  <asset>
    <mesh name="mesh0_base_link" content_type="model/obj" file="meshes/visual/base_link.obj" />
    <mesh name="mesh1_prox_link" content_type="model/obj" file="meshes/visual/prox_link.obj" />
    <mesh name="mesh2_med_link" content_type="model/obj" file="meshes/visual/med_link.obj" />
    <mesh name="mesh3_dist_link" content_type="model/obj" file="meshes/visual/dist_link.obj" />
  </asset>

  <worldbody>
    <body name="base_link">
      <inertial pos="-1.5344e-05 -0.00277694 0.0352882" quat="0.636971 -0.306272 -0.633788 0.31429" mass="0.377966" diaginertia="0.000337306 0.000400804 0.00042733" />
      <joint name="wrist_tx" type="slide" axis="1 0 0" limited="false" />
      <joint name="wrist_ty" type="slide" axis="0 1 0" limited="false" />
      <joint name="wrist_tz" type="slide" limited="false" />
      <joint name="wrist_rx" axis="1 0 0" limited="false" />
      <joint name="wrist_ry" axis="0 1 0" limited="false" />
      <joint name="wrist_rz" limited="false" />
      <geom name="base_link_visual0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh0_base_link" />
      <geom name="base_link_collision" size="0.0376147 0.0383771 0.0448329" pos="-0.00440476 -0.00710657 0.0451495" quat="0.194067 0.194067 0.679954 0.679954" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
      <body name="finger_1_prox_link" pos="0.025 0 0.0415" quat="0.707105 0 0 -0.707108">
        <inertial pos="-0.288649 0.00099838 0.171253" quat="0.689868 0.712591 -0.0874126 0.093036" mass="0.561431" diaginertia="9.05655e-05 0.000307549 0.000339591" />
        <joint name="finger_1_prox_joint" range="-3.14 0" limited="true" />
        <geom name="finger_1_prox_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_prox_link" />
        <geom name="finger_1_prox_link_collision" size="0.0113188 0.0220996 0.0372671" pos="-0.0258788 1.051e-06 0.0215844" quat="0.466012 0.531789 0.531887 0.46597" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="finger_1_med_liink" pos="-0.05 0 0.0339" quat="0.707105 0.707108 0 0">
          <inertial pos="-0.0309182 0.0019693 0.00074337" quat="0.999613 0.00259711 0.000502708 0.0277069" mass="0.313211" diaginertia="2.13826e-05 0.000174065 0.000177657" />
          <joint name="finger_1_med_joint" range="-2.44 0" limited="true" />
          <geom name="finger_1_med_liink_visual0" pos="0 0 0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_med_link" />
          <geom name="finger_1_med_liink_collision" size="0.00966 0.0116075 0.0422639" pos="-0.0333281 0.00298184 0.0008" quat="0.706457 0.0303041 0.706457 -0.0303041" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="finger_1_dist_link" pos="-0.069936 0.003 0">
            <inertial pos="-0.0183315 0.0175634 0.000497128" quat="0.690518 -0.624957 -0.244624 0.269764" mass="0.193423" diaginertia="1.29472e-05 5.98921e-05 6.47196e-05" />
            <joint name="finger_1_dist_joint" range="-0.785 0" limited="true" />
            <geom name="finger_1_dist_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_dist_link" />
            <geom name="finger_1_dist_link_collision" size="0.00872239 0.01058 0.0312739" pos="-0.0173225 0.0173323 0.0006" quat="0.653424 0.653424 0.270253 0.270253" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          </body>
        </body>
      </body>
      <body name="finger_2_prox_link" pos="-0.025 0 0.0415" quat="0.707105 0 0 -0.707108">
        <inertial pos="-0.288649 0.00099838 0.171253" quat="0.689868 0.712591 -0.0874126 0.093036" mass="0.561431" diaginertia="9.05655e-05 0.000307549 0.000339591" />
        <joint name="finger_2_prox_joint" range="0 3.14" limited="true" />
        <geom name="finger_2_prox_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_prox_link" />
        <geom name="finger_2_prox_link_collision" size="0.0113188 0.0220996 0.0372671" pos="-0.0258788 1.051e-06 0.0215844" quat="0.466012 0.531789 0.531887 0.46597" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="finger_2_med_link" pos="-0.05 0 0.0339" quat="0.707105 0.707108 0 0">
          <inertial pos="-0.0309061 0.00214998 0.00074337" quat="0.999527 0.00281438 0.000516268 0.0306279" mass="0.313211" diaginertia="2.13826e-05 0.000174065 0.000177657" />
          <joint name="finger_2_med_joint" range="-2.44 0" limited="true" />
          <geom name="finger_2_med_link_visual0" pos="0 0 0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_med_link" />
          <geom name="finger_2_med_link_collision" size="0.00966 0.0116075 0.0422639" pos="-0.0333281 0.00298184 0.0008" quat="0.706457 0.0303041 0.706457 -0.0303041" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="finger_2_dist_link" pos="-0.069917 0.0034087 0">
            <inertial pos="-0.0181941 0.0177057 0.000497128" quat="0.689469 -0.623991 -0.246992 0.272513" mass="0.193423" diaginertia="1.29472e-05 5.9892e-05 6.47197e-05" />
            <joint name="finger_2_dist_joint" range="-0.785 0" limited="true" />
            <geom name="finger_2_dist_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_dist_link" />
            <geom name="finger_2_dist_link_collision" size="0.00872239 0.01058 0.0312739" pos="-0.0173225 0.0173323 0.0006" quat="0.653424 0.653424 0.270253 0.270253" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          </body>
        </body>
      </body>
      <body name="finger_3_med_link" pos="0 -0.05 0.0754" quat="0.499998 0.5 0.500002 0.5">
        <inertial pos="-0.0309182 0.0019693 0.00074337" quat="0.999613 0.00259711 0.000502708 0.0277069" mass="0.313211" diaginertia="2.13826e-05 0.000174065 0.000177657" />
        <joint name="finger_3_med_joint" range="-2.44 0" limited="true" />
        <geom name="finger_3_med_link_visual0" pos="0 0 0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_med_link" />
        <geom name="finger_3_med_link_collision" size="0.00966 0.0116075 0.0422639" pos="-0.0333281 0.00298184 0.0008" quat="0.706457 0.0303041 0.706457 -0.0303041" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="finger_3_dist_link" pos="-0.069936 0.003 0">
          <inertial pos="-0.0183315 0.0175634 0.000497128" quat="0.690518 -0.624957 -0.244624 0.269764" mass="0.193423" diaginertia="1.29472e-05 5.98921e-05 6.47196e-05" />
          <joint name="finger_3_dist_joint" range="-0.785 0" limited="true" />
          <geom name="finger_3_dist_link_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_dist_link" />
          <geom name="finger_3_dist_link_collision" size="0.00872239 0.01058 0.0312739" pos="-0.0173225 0.0173323 0.0006" quat="0.653424 0.653424 0.270253 0.270253" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
