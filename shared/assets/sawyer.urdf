<?xml version="1.0"?>
<!--
  Rethink Sawyer with the electric parallel-jaw gripper (standard_narrow fingers, slot 2,
  basic_soft_tip pads), written for Glint from the facts in shared/reference/sawyer.md
  (kinematic origins, limits, masses and inertias of sawyer_description, Apache-2.0).
  Collision geometry is primitives only. Link and joint names follow Rethink's so that
  drivers and tools that know Sawyer recognise them.
  Units: m, rad, kg, kg m^2, N, N m, rad/s.
-->
<robot name="sawyer">
  <link name="base"/>
  <joint name="right_arm_mount" type="fixed">
    <parent link="base"/>
    <child link="right_arm_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="right_arm_base_link">
    <inertial>
      <origin xyz="-0.0006241 -2.8025e-5 0.065404" rpy="0 0 0"/>
      <mass value="2.0687"/>
      <inertia ixx="0.0067599" iyy="0.0067877" izz="0.0074031" ixy="-4.2024e-5" ixz="-6.1904e-7" iyz="1.5888e-5"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.12" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.24"/></geometry>
    </collision>
  </link>

  <joint name="right_j0" type="revolute">
    <parent link="right_arm_base_link"/>
    <child link="right_l0"/>
    <origin xyz="0 0 0.08" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0503" upper="3.0503" velocity="1.74" effort="80"/>
  </joint>
  <link name="right_l0">
    <inertial>
      <origin xyz="0.024366 0.010969 0.14363" rpy="0 0 0"/>
      <mass value="5.3213"/>
      <inertia ixx="0.053314" iyy="0.057902" izz="0.023659" ixy="0.0047093" ixz="0.011734" iyz="0.0080179"/>
    </inertial>
    <collision>
      <origin xyz="0.08 0 0.23" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>

  <joint name="right_j1" type="revolute">
    <parent link="right_l0"/>
    <child link="right_l1"/>
    <origin xyz="0.081 0.05 0.237" rpy="-1.57079632679 1.57079632679 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.8095" upper="2.2736" velocity="1.328" effort="80"/>
  </joint>
  <link name="right_l1">
    <inertial>
      <origin xyz="-0.0030849 -0.026811 0.092521" rpy="0 0 0"/>
      <mass value="4.505"/>
      <inertia ixx="0.022398" iyy="0.014613" izz="0.017295" ixy="-0.00023986" ixz="-0.00029362" iyz="-0.0060875"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1225" rpy="0 0 0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.07" length="0.14"/></geometry>
    </collision>
  </link>

  <joint name="right_j2" type="revolute">
    <parent link="right_l1"/>
    <child link="right_l2"/>
    <origin xyz="0 -0.14 0.1425" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0426" upper="3.0426" velocity="1.957" effort="40"/>
  </joint>
  <link name="right_l2">
    <inertial>
      <origin xyz="-0.00016044 -0.014967 0.13582" rpy="0 0 0"/>
      <mass value="1.745"/>
      <inertia ixx="0.025506" iyy="0.0253" izz="0.0034179" ixy="4.4101e-6" ixz="1.4955e-5" iyz="-0.0033204"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.08" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.34"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0 0.26" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="right_j3" type="revolute">
    <parent link="right_l2"/>
    <child link="right_l3"/>
    <origin xyz="0 -0.042 0.26" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0439" upper="3.0439" velocity="1.957" effort="40"/>
  </joint>
  <link name="right_l3">
    <inertial>
      <origin xyz="-0.0048135 -0.0281 -0.084154" rpy="0 0 0"/>
      <mass value="2.5097"/>
      <inertia ixx="0.01016" iyy="0.0065685" izz="0.0069078" ixy="-9.7452e-6" ixz="0.00026624" iyz="0.0030316"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01 -0.12" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="right_j4" type="revolute">
    <parent link="right_l3"/>
    <child link="right_l4"/>
    <origin xyz="0 -0.125 -0.1265" rpy="1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9"/>
  </joint>
  <link name="right_l4">
    <inertial>
      <origin xyz="-0.0018844 0.0069001 0.1341" rpy="0 0 0"/>
      <mass value="1.1136"/>
      <inertia ixx="0.013557" iyy="0.013555" izz="0.0013658" ixy="1.8109e-5" ixz="0.00013523" iyz="0.0010561"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.11" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.30"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 0.01 0.26" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="right_j5" type="revolute">
    <parent link="right_l4"/>
    <child link="right_l5"/>
    <origin xyz="0 0.031 0.275" rpy="-1.57079632679 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9761" upper="2.9761" velocity="3.485" effort="9"/>
  </joint>
  <link name="right_l5">
    <inertial>
      <origin xyz="0.0061133 -0.023697 0.076416" rpy="0 0 0"/>
      <mass value="1.5625"/>
      <inertia ixx="0.0047328" iyy="0.0029676" izz="0.0031762" ixy="0.00011526" ixz="4.6269e-5" iyz="-0.0011557"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>

  <joint name="right_j6" type="revolute">
    <parent link="right_l5"/>
    <child link="right_l6"/>
    <origin xyz="0 -0.11 0.1053" rpy="-1.57079632679 -0.17453 3.1416"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.7124" upper="4.7124" velocity="4.545" effort="9"/>
  </joint>
  <link name="right_l6">
    <inertial>
      <origin xyz="-8.0726e-6 0.0085838 -0.0049566" rpy="0 0 0"/>
      <mass value="0.3292"/>
      <inertia ixx="0.00031105" iyy="0.00021549" izz="0.00035976" ixy="1.4771e-6" ixz="-3.7074e-7" iyz="-8.4533e-6"/>
    </inertial>
    <collision>
      <origin xyz="0 0.015 -0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.05"/></geometry>
    </collision>
  </link>

  <joint name="right_hand" type="fixed">
    <parent link="right_l6"/>
    <child link="right_hand"/>
    <origin xyz="0 0 0.0245" rpy="0 0 1.570796"/>
  </joint>
  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-8"/>
      <inertia ixx="1e-8" iyy="1e-8" izz="1e-8" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.03"/></geometry>
    </collision>
  </link>

  <!-- Electric gripper: connector plate, body, two prismatic fingers along right_hand y. -->
  <joint name="right_gripper_base_joint" type="fixed">
    <parent link="right_hand"/>
    <child link="right_gripper_base"/>
    <origin xyz="0 0 -0.005" rpy="0 0 0"/>
  </joint>
  <link name="right_gripper_base">
    <inertial>
      <origin xyz="0.0028 -0.0004 0.0343" rpy="0 0 0"/>
      <mass value="0.37"/>
      <inertia ixx="0.0003" iyy="0.0003" izz="0.0002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- connector plate: cylinder r 0.04, L 0.0302 centred 0.0135 above the plate base -->
    <collision>
      <origin xyz="0 0 0.0153" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.0302"/></geometry>
    </collision>
  </link>
  <joint name="right_electric_gripper_base_joint" type="fixed">
    <parent link="right_gripper_base"/>
    <child link="right_electric_gripper_base"/>
    <origin xyz="0 0 0.0194" rpy="0 0 0"/>
  </joint>
  <link name="right_electric_gripper_base">
    <!-- gripper body: cylinder r 0.029, L 0.1 with its axis along y -->
    <collision>
      <origin xyz="0.004 0 0.025" rpy="1.57079632679 0 0"/>
      <geometry><cylinder radius="0.029" length="0.1"/></geometry>
    </collision>
  </link>

  <joint name="right_gripper_l_finger_joint" type="prismatic">
    <parent link="right_electric_gripper_base"/>
    <child link="right_gripper_l_finger"/>
    <origin xyz="0 0 0.04552" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.020833" velocity="5.0" effort="20"/>
  </joint>
  <link name="right_gripper_l_finger">
    <inertial>
      <origin xyz="0 0.015 0.05" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-5" iyy="2e-5" izz="5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <!-- finger: 0.01 x 0.0135 x 0.075 -->
    <collision>
      <origin xyz="0 0.01725 0.04" rpy="0 0 0"/>
      <geometry><box size="0.01 0.0135 0.075"/></geometry>
    </collision>
    <!-- basic_soft_tip pad: inner face 7.75 mm from the centre line when closed -->
    <collision>
      <origin xyz="0 0.01125 0.06" rpy="0 0 0"/>
      <geometry><box size="0.016 0.007 0.037"/></geometry>
    </collision>
  </link>

  <joint name="right_gripper_r_finger_joint" type="prismatic">
    <parent link="right_electric_gripper_base"/>
    <child link="right_gripper_r_finger"/>
    <origin xyz="0 0 0.04552" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.020833" upper="0.0" velocity="5.0" effort="20"/>
    <mimic joint="right_gripper_l_finger_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="right_gripper_r_finger">
    <inertial>
      <origin xyz="0 -0.015 0.05" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-5" iyy="2e-5" izz="5e-6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.01725 0.04" rpy="0 0 0"/>
      <geometry><box size="0.01 0.0135 0.075"/></geometry>
    </collision>
    <collision>
      <origin xyz="0 -0.01125 0.06" rpy="0 0 0"/>
      <geometry><box size="0.016 0.007 0.037"/></geometry>
    </collision>
  </link>

  <joint name="right_gripper_tip_joint" type="fixed">
    <parent link="right_electric_gripper_base"/>
    <child link="right_gripper_tip"/>
    <origin xyz="0 0 0.12122" rpy="0 0 0"/>
  </joint>
  <link name="right_gripper_tip"/>
</robot>
