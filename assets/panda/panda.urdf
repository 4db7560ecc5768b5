<?xml version="1.0"?>
<!--
  Franka Emika Panda, written for Cogent from Franka's published kinematic parameters
  (modified Denavit-Hartenberg table, joint limits from the FCI "robot and interface
  specifications"). Joint i's origin is the modified-DH transform
  RotX(alpha) * TransX(a) * TransZ(d), i.e. xyz = (a, -d*sin(alpha), d*cos(alpha)),
  rpy = (alpha, 0, 0), and every arm joint turns about its local z axis.

    joint   a (m)    d (m)   alpha (rad)
      1     0        0.333    0
      2     0        0        -pi/2
      3     0        0.316     pi/2
      4     0.0825   0         pi/2
      5    -0.0825   0.384    -pi/2
      6     0        0         pi/2
      7     0.088    0         pi/2
   flange   0        0.107     0      (hand: a further -pi/4 about z)

  Masses and centres of mass are approximations after Gaz et al. (2019), with diagonal
  inertia tensors only. Collision shapes are primitives (capsules and boxes): no meshes.
-->
<robot name="panda">
  <link name="panda_link0">
    <inertial>
      <origin xyz="-0.041 0 0.05" rpy="0 0 0"/>
      <mass value="2.9"/>
      <inertia ixx="0.011" ixy="0" ixz="0" iyy="0.013" iyz="0" izz="0.014"/>
    </inertial>
    <collision>
      <origin xyz="-0.04 0 0.07" rpy="0 0 0"/>
      <geometry><capsule radius="0.07" length="0.1"/></geometry>
    </collision>
  </link>

  <link name="panda_link1">
    <inertial>
      <origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/>
      <mass value="4.970684"/>
      <inertia ixx="0.0703" ixy="0" ixz="0" iyy="0.0706" iyz="0" izz="0.0091"/>
    </inertial>
    <collision>
      <origin xyz="0 0 -0.1" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <link name="panda_link2">
    <inertial>
      <origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/>
      <mass value="0.646926"/>
      <inertia ixx="0.007962" ixy="0" ixz="0" iyy="0.02811" iyz="0" izz="0.025995"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.15 0" rpy="1.5708 0 0"/>
      <geometry><capsule radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="87" velocity="2.175"/>
  </joint>

  <link name="panda_link3">
    <inertial>
      <origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/>
      <mass value="3.228604"/>
      <inertia ixx="0.037242" ixy="0" ixz="0" iyy="0.036155" iyz="0" izz="0.01083"/>
    </inertial>
    <collision>
      <origin xyz="0.04 0 -0.06" rpy="0 0 0"/>
      <geometry><capsule radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="87" velocity="2.175"/>
  </joint>

  <link name="panda_link4">
    <inertial>
      <origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/>
      <mass value="3.587895"/>
      <inertia ixx="0.025853" ixy="0" ixz="0" iyy="0.019552" iyz="0" izz="0.028323"/>
    </inertial>
    <collision>
      <origin xyz="-0.04 0.1 0" rpy="-1.5708 0 0"/>
      <geometry><capsule radius="0.055" length="0.15"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="87" velocity="2.175"/>
  </joint>

  <link name="panda_link5">
    <inertial>
      <origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/>
      <mass value="1.225946"/>
      <inertia ixx="0.035549" ixy="0" ixz="0" iyy="0.029474" iyz="0" izz="0.008627"/>
    </inertial>
    <collision>
      <origin xyz="0 0.04 -0.13" rpy="0 0 0"/>
      <geometry><capsule radius="0.05" length="0.18"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <link name="panda_link6">
    <inertial>
      <origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/>
      <mass value="1.666555"/>
      <inertia ixx="0.001964" ixy="0" ixz="0" iyy="0.004354" iyz="0" izz="0.005433"/>
    </inertial>
    <collision>
      <origin xyz="0.05 0 0" rpy="0 1.5708 0"/>
      <geometry><capsule radius="0.05" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="12" velocity="2.61"/>
  </joint>

  <link name="panda_link7">
    <inertial>
      <origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/>
      <mass value="0.735522"/>
      <inertia ixx="0.012516" ixy="0" ixz="0" iyy="0.010027" iyz="0" izz="0.004815"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <geometry><capsule radius="0.045" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="12" velocity="2.61"/>
  </joint>

  <!-- The flange (link8, d = 0.107) carries no body of its own: the hand is mounted on it
       directly, turned by -pi/4 about z. -->
  <link name="panda_hand">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.73"/>
      <inertia ixx="0.0025" ixy="0" ixz="0" iyy="0.0010" iyz="0" izz="0.0017"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.028" rpy="0 0 0"/>
      <geometry><box size="0.045 0.2 0.056"/></geometry>
    </collision>
  </link>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_hand"/>
    <origin xyz="0 0 0.107" rpy="0 0 -0.7853981633974483"/>
  </joint>

  <!-- Fingers: 0 (closed) to 0.04 m (open) each, along the hand's +y and -y. The pads'
       inner faces sit at the joint coordinate, so the opening is q1 + q2. -->
  <link name="panda_leftfinger">
    <inertial>
      <origin xyz="0 0.006 0.033" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.2e-5" iyz="0" izz="4e-6"/>
    </inertial>
    <collision>
      <origin xyz="0 0.006 0.033" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.045"/></geometry>
    </collision>
  </link>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>

  <link name="panda_rightfinger">
    <inertial>
      <origin xyz="0 -0.006 0.033" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="1.2e-5" ixy="0" ixz="0" iyy="1.2e-5" iyz="0" izz="4e-6"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.006 0.033" rpy="0 0 0"/>
      <geometry><box size="0.02 0.012 0.045"/></geometry>
    </collision>
  </link>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.04" effort="20" velocity="0.2"/>
  </joint>
</robot>
