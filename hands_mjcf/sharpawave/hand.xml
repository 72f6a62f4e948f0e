<mujoco model="Right_Sharpa_HA4">
  <compiler angle="radian" meshdir="../../../shared/assets/hands/sharpawave" inertiafromgeom="false" />

  <asset>
    <mesh name="mesh0_right_hand_C_MC_visual" content_type="model/stl" file="meshes/right_hand_C_MC_visual.STL" />
    <mesh name="mesh1_right_thumb_CMC_VL_visual" content_type="model/stl" file="meshes/right_thumb_CMC_VL_visual.STL" />
    <mesh name="mesh2_right_thumb_MC_visual" content_type="model/stl" file="meshes/right_thumb_MC_visual.STL" />
    <mesh name="mesh3_right_thumb_MCP_VL_visual" content_type="model/stl" file="meshes/right_thumb_MCP_VL_visual.STL" />
    <mesh name="mesh4_right_thumb_PP_visual" content_type="model/stl" file="meshes/right_thumb_PP_visual.STL" />
    <mesh name="mesh5_right_thumb_DP_visual" content_type="model/stl" file="meshes/right_thumb_DP_visual.STL" />
    <mesh name="mesh6_thumb_elastomer_surface" content_type="model/stl" file="meshes/thumb_elastomer_surface.STL" />
    <mesh name="mesh7_right_MCP_VL_visual" content_type="model/stl" file="meshes/right_MCP_VL_visual.STL" />
    <mesh name="mesh8_right_PP_visual" content_type="model/stl" file="meshes/right_PP_visual.STL" />
    <mesh name="mesh9_right_MP_visual" content_type="model/stl" file="meshes/right_MP_visual.STL" />
    <mesh name="mesh10_right_DP_visual" content_type="model/stl" file="meshes/right_DP_visual.STL" />
    <mesh name="mesh11_elastomer_surface" content_type="model/stl" file="meshes/elastomer_surface.STL" />
    <mesh name="mesh12_right_pinky_MC_visual" content_type="model/stl" file="meshes/right_pinky_MC_visual.STL" />
  </asset>

  <worldbody>
    <body name="right_hand_C_MC">
      <inertial pos="-0.00162604 0.00610333 0.0404204" quat="0.128396 0.686826 0.173136 0.694124" mass="0.72045" diaginertia="0.000308504 0.000571346 0.000674825" />
      <joint name="wrist_tx" type="slide" axis="1 0 0" limited="false" />
      <joint name="wrist_ty" type="slide" axis="0 1 0" limited="false" />
      <joint name="wrist_tz" type="slide" limited="false" />
      <joint name="wrist_rx" axis="1 0 0" limited="false" />
      <joint name="wrist_ry" axis="0 1 0" limited="false" />
      <joint name="wrist_rz" limited="false" />
      <geom name="right_hand_C_MC_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh0_right_hand_C_MC_visual" />
      <geom name="right_hand_C_MC_collision" size="0.0211502 0.0361794 0.0419963" pos="0.000352264 0.00111406 0.0494405" quat="0 0.999954 0.00954011 0" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
      <body name="right_thumb_CMC_VL" pos="0.01 0.026 0.0212" quat="2.597e-06 -0.707105 -0.707108 2.597e-06">
        <inertial pos="0 0 0" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
        <joint name="right_thumb_CMC_FE" range="-0.1745 1.9199" limited="true" />
        <geom name="right_thumb_CMC_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh1_right_thumb_CMC_VL_visual" />
        <geom name="right_thumb_CMC_VL_collision" size="0.00574975 0.0101062 0.0101184" pos="-5.216e-06 1.479e-06 -1.358e-06" quat="0.500987 0.499053 0.500974 -0.498982" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="right_thumb_MC" pos="0 -0.005 0" quat="0.65328 -0.653282 0.270598 0.270599">
          <inertial pos="0.0378875 -0.0105001 0.00999649" quat="0.961674 0.269451 0.0144853 0.0486715" mass="0.116" diaginertia="1.64399e-05 3.37238e-05 3.87084e-05" />
          <joint name="right_thumb_CMC_AA" range="-0.3491 0.3491" limited="true" />
          <geom name="right_thumb_MC_visual0" pos="0 0 0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh2_right_thumb_MC_visual" />
          <geom name="right_thumb_MC_collision" size="0.0114717 0.0166256 0.0288155" pos="0.038656 -0.0107472 0.011314" quat="0.15768 -0.677464 -0.178882 0.695831" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="right_thumb_MCP_VL" pos="0.065 -0.006 0.010392" quat="0.965926 0.25882 0 0">
            <inertial pos="5e-09 0.000869809 -4e-09" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
            <joint name="right_thumb_MCP_FE" range="-0.5236 1.3963" limited="true" />
            <geom name="right_thumb_MCP_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh3_right_thumb_MCP_VL_visual" />
            <geom name="right_thumb_MCP_VL_collision" size="0.005244 0.00845998 0.0101166" pos="-0.00167174 -0.000169276 0" quat="0.474214 -0.52452 0.474214 0.52452" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="right_thumb_PP" quat="0.707105 -0.707108 0 0">
              <inertial pos="0.0219649 -0.000155785 -0.00149071" quat="0.705134 0.70724 0.0353478 -0.0367248" mass="0.04955" diaginertia="2.59479e-06 4.39424e-06 4.63211e-06" />
              <joint name="right_thumb_MCP_AA" range="-0.3491 0.3491" limited="true" />
              <geom name="right_thumb_PP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh4_right_thumb_PP_visual" />
              <geom name="right_thumb_PP_collision" size="0.00838394 0.00972726 0.0153697" pos="0.0266371 0.00010004 -0.000742429" quat="0.525904 0.472445 0.514053 0.485769" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="right_thumb_DP" pos="0.039 0 0" quat="0.707105 0.707108 0 0">
                <inertial pos="0.0169738 -0.00345505 6.16e-07" quat="0.689303 -0.68919 0.157955 -0.157888" mass="0.005987" diaginertia="1.86268e-07 2.65824e-07 2.87562e-07" />
                <joint name="right_thumb_IP" range="0 1.7453" limited="true" />
                <geom name="right_thumb_DP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh5_right_thumb_DP_visual" />
                <geom name="right_thumb_DP_collision" size="0.00768657 0.00755279" pos="0.0148622 -0.00240022 0.0010019" quat="0.637536 0.228012 -0.70015 -0.226601" type="capsule" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <geom name="right_thumb_elastomer_visual0" quat="0.499998 0.5 -0.5 0.500002" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh6_thumb_elastomer_surface" />
                <geom name="right_thumb_elastomer_collision" size="0.00475658 0.00695386 0.00917621" pos="0.0204136 -0.00086256 -3.1566e-05" quat="0.553168 0.557878 0.439575 0.435375" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_index_MCP_VL" pos="0.001 0.0303 0.0957" quat="0.499998 -0.500002 -0.5 -0.5">
        <inertial pos="5e-09 0.00086981 -4e-09" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
        <joint name="right_index_MCP_FE" range="-0.174533 1.5708" limited="true" />
        <geom name="right_index_MCP_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_right_MCP_VL_visual" />
        <geom name="right_index_MCP_VL_collision" size="0.005244 0.00951149 0.0101171" pos="-0.000359578 0.000401664 0" quat="0.499772 0.500228 0.499772 -0.500228" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="right_index_PP" quat="0.707105 -0.707108 0 0">
          <inertial pos="0.0243772 1.003e-06 -0.000755901" quat="0.706457 0.706586 0.02876 -0.0287732" mass="0.04138" diaginertia="2.16753e-06 6.54097e-06 6.82371e-06" />
          <joint name="right_index_MCP_AA" range="-0.3491 0.3491" limited="true" />
          <geom name="right_index_PP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_right_PP_visual" />
          <geom name="right_index_PP_collision" size="0.00793006 0.00933756 0.0189413" pos="0.0336823 -4.4757e-05 0.000215107" quat="0.500541 0.500259 0.499347 0.499852" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="right_index_MP" pos="0.047 0 0" quat="0.707105 0.707108 0 0">
            <inertial pos="0.015316 -0.00138561 6.3e-08" quat="0.999617 7.6152e-05 4.933e-06 0.0276793" mass="0.02509" diaginertia="9.99868e-07 2.26758e-06 2.28516e-06" />
            <joint name="right_index_PIP" range="0 1.7453" limited="true" />
            <geom name="right_index_MP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_right_MP_visual" />
            <geom name="right_index_MP_collision" size="0.00720616 0.00773045 0.0156289" pos="0.0181113 -9.0737e-05 -4.8704e-05" quat="0.0121208 0.705961 0.0119656 -0.708046" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="right_index_DP" pos="0.0315 0 0">
              <inertial pos="0.0142196 -0.00289824 -7.96e-07" quat="0.700007 -0.700385 0.0987141 -0.0985252" mass="0.004103" diaginertia="1.03054e-07 1.5379e-07 1.5906e-07" />
              <joint name="right_index_DIP" range="0 1.3963" limited="true" />
              <geom name="right_index_DP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh10_right_DP_visual" />
              <geom name="right_index_DP_collision" size="0.00621211 0.00656995 0.0107259" pos="0.0136584 -0.00125903 -6.8444e-05" quat="0.498511 -0.496179 -0.499558 0.505702" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="right_index_elastomer_visual0" quat="0.499998 0.5 -0.5 0.500002" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh11_elastomer_surface" />
              <geom name="right_index_elastomer_collision" size="0.00468939 0.00624773 0.00779088" pos="0.0176779 -0.000493143 3.3306e-05" quat="0.458621 0.578525 0.465797 0.487861" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="right_middle_MCP_VL" pos="0 0.01 0.0987" quat="0.499998 -0.500002 -0.5 -0.5">
        <inertial pos="0 0 0" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
        <joint name="right_middle_MCP_FE" range="-0.174533 1.5708" limited="true" />
        <geom name="right_middle_MCP_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_right_MCP_VL_visual" />
        <geom name="right_middle_MCP_VL_collision" size="0.005244 0.00951149 0.0101171" pos="-0.000359578 0.000401664 0" quat="0.499772 0.500228 0.499772 -0.500228" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="right_middle_PP" quat="0.707105 -0.707108 0 0">
          <inertial pos="0.0243772 1.003e-06 -0.000755901" quat="0.706457 0.706586 0.02876 -0.0287732" mass="0.04138" diaginertia="2.16753e-06 6.54097e-06 6.82371e-06" />
          <joint name="right_middle_MCP_AA" range="-0.3491 0.3491" limited="true" />
          <geom name="right_middle_PP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_right_PP_visual" />
          <geom name="right_middle_PP_collision" size="0.00793006 0.00933756 0.0189413" pos="0.0336823 -4.4757e-05 0.000215107" quat="0.500541 0.500259 0.499347 0.499852" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="right_middle_MP" pos="0.047 0 0" quat="0.707105 0.707108 0 0">
            <inertial pos="0.015316 -0.00138561 6.3e-08" quat="0.999617 7.6152e-05 4.933e-06 0.0276793" mass="0.02509" diaginertia="9.99868e-07 2.26758e-06 2.28516e-06" />
            <joint name="right_middle_PIP" range="0 1.7453" limited="true" />
            <geom name="right_middle_MP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_right_MP_visual" />
            <geom name="right_middle_MP_collision" size="0.00720616 0.00773045 0.0156289" pos="0.0181113 -9.0737e-05 -4.8704e-05" quat="0.0121208 0.705961 0.0119656 -0.708046" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="right_middle_DP" pos="0.0315 0 0">
              <inertial pos="0.0142196 -0.00289825 -8.14e-07" quat="0.700023 -0.700368 0.0987149 -0.0985271" mass="0.004103" diaginertia="1.03053e-07 1.5379e-07 1.5906e-07" />
              <joint name="right_middle_DIP" range="0 1.3963" limited="true" />
              <geom name="right_middle_DP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh10_right_DP_visual" />
              <geom name="right_middle_DP_collision" size="0.00621211 0.00656995 0.0107259" pos="0.0136584 -0.00125903 -6.8444e-05" quat="0.498511 -0.496179 -0.499558 0.505702" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="right_middle_elastomer_visual0" quat="0.5 0.5 -0.5 0.5" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh11_elastomer_surface" />
              <geom name="right_middle_elastomer_collision" size="0.00468939 0.00624773 0.00779088" pos="0.0176779 -0.000493208 3.3241e-05" quat="0.458621 0.578527 0.465797 0.48786" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="right_ring_MCP_VL" pos="0.0015 -0.0103 0.0927" quat="0.499998 -0.500002 -0.5 -0.5">
        <inertial pos="5e-09 0.00086981 -4e-09" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
        <joint name="right_ring_MCP_FE" range="-0.174533 1.5708" limited="true" />
        <geom name="right_ring_MCP_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_right_MCP_VL_visual" />
        <geom name="right_ring_MCP_VL_collision" size="0.005244 0.00951149 0.0101171" pos="-0.000359578 0.000401664 0" quat="0.499772 0.500228 0.499772 -0.500228" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="right_ring_PP" quat="0.707105 -0.707108 0 0">
          <inertial pos="0.0243772 1.003e-06 -0.000755901" quat="0.706457 0.706586 0.02876 -0.0287732" mass="0.04138" diaginertia="2.16753e-06 6.54097e-06 6.82371e-06" />
          <joint name="right_ring_MCP_AA" range="-0.3491 0.3491" limited="true" />
          <geom name="right_ring_PP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_right_PP_visual" />
          <geom name="right_ring_PP_collision" size="0.00793006 0.00933756 0.0189413" pos="0.0336823 -4.4757e-05 0.000215107" quat="0.500541 0.500259 0.499347 0.499852" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="right_ring_MP" pos="0.047 0 0" quat="0.707105 0.707108 0 0">
            <inertial pos="0.015316 -0.00138561 6.3e-08" quat="0.999617 7.6152e-05 4.933e-06 0.0276793" mass="0.02509" diaginertia="9.99868e-07 2.26758e-06 2.28516e-06" />
            <joint name="right_ring_PIP" range="0 1.7453" limited="true" />
            <geom name="right_ring_MP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_right_MP_visual" />
            <geom name="right_ring_MP_collision" size="0.00720616 0.00773045 0.0156289" pos="0.0181113 -9.0737e-05 -4.8704e-05" quat="0.0121208 0.705961 0.0119656 -0.708046" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="right_ring_DP" pos="0.0315 0 0">
              <inertial pos="0.0142196 -0.00289824 -7.96e-07" quat="0.700007 -0.700385 0.0987141 -0.0985252" mass="0.004103" diaginertia="1.03054e-07 1.5379e-07 1.5906e-07" />
              <joint name="right_ring_DIP" range="0 1.3963" limited="true" />
              <geom name="right_ring_DP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh10_right_DP_visual" />
              <geom name="right_ring_DP_collision" size="0.00621211 0.00656995 0.0107259" pos="0.0136584 -0.00125903 -6.8444e-05" quat="0.498511 -0.496179 -0.499558 0.505702" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <geom name="right_ring_elastomer_visual0" quat="0.499998 0.5 -0.5 0.500002" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh11_elastomer_surface" />
              <geom name="right_ring_elastomer_collision" size="0.00468939 0.00624773 0.00779088" pos="0.0176779 -0.000493143 3.3306e-05" quat="0.458621 0.578525 0.465797 0.487861" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            </body>
          </body>
        </body>
      </body>
      <body name="right_pinky_MC" pos="0.01136 -0.0263 0.0867" quat="3.673e-06 0 0 -1">
        <inertial pos="0.0107985 0.00598801 -0.0335125" quat="0.414077 -0.44433 -0.564199 -0.559277" mass="0.12541" diaginertia="2.14424e-05 2.46485e-05 3.57685e-05" />
        <joint name="right_pinky_CMC" range="0 0.2618" limited="true" />
        <geom name="right_pinky_MC_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh12_right_pinky_MC_visual" />
        <geom name="right_pinky_MC_collision" size="0.0113028 0.0203556 0.0272523" pos="0.0119817 0.00754011 -0.0261668" quat="0.707106 0.0012451 -0.0012451 -0.707106" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
        <body name="right_pinky_MCP_VL" pos="0.00836 0.0048 0" quat="0.499998 0.5 -0.5 0.500002">
          <inertial pos="5e-09 0.00086981 -4e-09" mass="0.0001" diaginertia="2e-12 2e-12 2e-12" />
          <joint name="right_pinky_MCP_FE" range="-0.174533 1.5708" limited="true" />
          <geom name="right_pinky_MCP_VL_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh7_right_MCP_VL_visual" />
          <geom name="right_pinky_MCP_VL_collision" size="0.005244 0.00951149 0.0101171" pos="-0.000359578 0.000401664 0" quat="0.499772 0.500228 0.499772 -0.500228" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
          <body name="right_pinky_PP" quat="0.707105 -0.707108 0 0">
            <inertial pos="0.0243772 1.003e-06 -0.000755901" quat="0.706457 0.706586 0.02876 -0.0287732" mass="0.04138" diaginertia="2.16753e-06 6.54097e-06 6.82371e-06" />
            <joint name="right_pinky_MCP_AA" range="-0.3491 0.3491" limited="true" />
            <geom name="right_pinky_PP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh8_right_PP_visual" />
            <geom name="right_pinky_PP_collision" size="0.00793006 0.00933756 0.0189413" pos="0.0336823 -4.4757e-05 0.000215107" quat="0.500541 0.500259 0.499347 0.499852" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
            <body name="right_pinky_MP" pos="0.047 0 0" quat="0.707105 0.707108 0 0">
              <inertial pos="0.015316 -0.00138561 6.3e-08" quat="0.999617 7.6152e-05 4.933e-06 0.0276793" mass="0.02509" diaginertia="9.99868e-07 2.26758e-06 2.28516e-06" />
              <joint name="right_pinky_PIP" range="0 1.7453" limited="true" />
              <geom name="right_pinky_MP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh9_right_MP_visual" />
              <geom name="right_pinky_MP_collision" size="0.00720616 0.00773045 0.0156289" pos="0.0181113 -9.0737e-05 -4.8704e-05" quat="0.0121208 0.705961 0.0119656 -0.708046" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              <body name="right_pinky_DP" pos="0.0315 0 0">
                <inertial pos="0.0142196 -0.00289824 -7.96e-07" quat="0.700007 -0.700385 0.0987141 -0.0985252" mass="0.004103" diaginertia="1.03054e-07 1.5379e-07 1.5906e-07" />
                <joint name="right_pinky_DIP" range="0 1.3963" limited="true" />
                <geom name="right_pinky_DP_visual0" quat="1 0 0 0" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh10_right_DP_visual" />
                <geom name="right_pinky_DP_collision" size="0.00621211 0.00656995 0.0107259" pos="0.0136584 -0.00125903 -6.8444e-05" quat="0.498511 -0.496179 -0.499558 0.505702" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
                <geom name="right_pinky_elastomer_visual0" quat="0.499998 0.5 -0.5 0.500002" type="mesh" contype="0" conaffinity="0" group="2" rgba="0.75 0.75 0.8 1" mesh="mesh11_elastomer_surface" />
                <geom name="right_pinky_elastomer_collision" size="0.00468939 0.00624773 0.00779088" pos="0.0176779 -0.000493143 3.3306e-05" quat="0.458621 0.578525 0.465797 0.487861" type="box" contype="2" group="3" rgba="0.2 0.6 0.9 0.5" />
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
