<?xml version="1.0"?>
<!--
  A bare differential-drive base for mm_drake to mount arms on (mm_drake.robots.MountArm): the
  PMB-2 base of PAL Robotics' TIAGo, without its torso, arm, head and sensors.
  Root link: base_footprint, on the floor below the wheels' axle midpoint (reference offset 0).
  Mounting frame: mount_link (see below).

  Every figure is PAL's, as example-robot-data ships it (robots/tiago_description/robots/
  tiago_no_hand.urdf, the TIAGo description whose base is the PMB-2), links and joints renamed
  where noted; the meshes are that package's, through package://example-robot-data/:
  - base_link: 28.26649 kg, centre of mass (-1.06e-6, 1.09e-6, 3.87e-5) m, inertia ixx
    0.465408937, ixy 0.002160024, ixz -0.001760255, iyy 0.483193291, iyz -0.000655952, izz
    0.550939703 kg m^2; 0.0985 m above base_footprint (base_footprint_joint);
  - base_cover_link: 0.25821 kg at (0.22414, 2e-5, 0.04681) m (inertia as published), fixed
    0.13 m above base_footprint (cover_joint);
  - the driven wheels wheel_left_joint / wheel_right_joint: continuous, at (0, +-0.2022, 0) m
    from base_link, axis z of a joint frame turned -pi/2 about x (the file's -1.57079632679,
    written here as -pi/2 to double precision), limits 6 N m and 10.152284264 rad/s; each wheel
    1.82362 kg (centre of mass 0.00207 m off its middle along the axle, inertia as published),
    a collision cylinder of radius 0.0985 m and length 0.04 m: the wheels touch the floor
    (0.0985 - 0.0985 = 0);
  - four casters, each a fixed fork (caster_*_1_link, 0.101 kg, 0.0335 m below base_link at
    (+0.1695 | -0.1735, +-0.102) m) and a fixed ball (caster_*_2_link, 0.03677 kg, a collision
    sphere of radius 0.025 m, 0.016 m behind and 0.04 m below the fork): their lowest points are
    on the floor (0.0985 - 0.0335 - 0.04 - 0.025 = 0). As in the published file the casters do
    not swivel: at the base level they are rigid parts of the base.
  Total 28.26649 + 0.25821 + 2 x 1.82362 + 4 x (0.101 + 0.03677) = 32.72302 kg.

  mount_link (massless, chosen for mm_drake, not PAL's): a frame on the base's top, where TIAGo's
  torso is fixed to it (torso_fixed_joint: 0.193 m above base_link) but moved forward over the
  axle (x = 0 instead of TIAGo's -0.062 m), x forward, z up: an arm mounted there stands above
  the middle of the support polygon.
-->
<robot name="pmb2_base">
  <material name="pmb2_white">
    <color rgba="0.9 0.9 0.9 1" />
  </material>
  <material name="pmb2_dark_grey">
    <color rgba="0.3 0.3 0.3 1" />
  </material>
  <link name="base_footprint" />
  <joint name="base_footprint_joint" type="fixed">
    <origin xyz="0 0 0.0985" rpy="0 0 0" />
    <parent link="base_footprint" />
    <child link="base_link" />
  </joint>
  <link name="base_link">
    <inertial>
      <origin xyz="-0.00000106 0.00000109 0.0000387" rpy="0 0 0" />
      <mass value="28.26649" />
      <inertia ixx="0.465408937" ixy="0.002160024" ixz="-0.001760255" iyy="0.483193291"
               iyz="-0.000655952" izz="0.550939703" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/base/base.stl" />
      </geometry>
      <material name="pmb2_white" />
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/base/base_collision.stl" />
      </geometry>
    </collision>
  </link>
  <joint name="cover_joint" type="fixed">
    <origin xyz="0 0 0.13" rpy="0 0 0" />
    <parent link="base_footprint" />
    <child link="base_cover_link" />
  </joint>
  <link name="base_cover_link">
    <inertial>
      <origin xyz="0.22414 0.00002 0.04681" rpy="0 0 0" />
      <mass value="0.25821" />
      <inertia ixx="0.00023719188" ixy="0.00000006119" ixz="-0.00000011799" iyy="0.00028335052"
               iyz="0.00000000774" izz="0.00038497063" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/base/base_ring.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <origin xyz="0 0.2022 0" rpy="-1.5707963267948966 0 0" />
    <axis xyz="0 0 1" />
    <limit effort="6.0" velocity="10.152284264" />
    <parent link="base_link" />
    <child link="wheel_left_link" />
  </joint>
  <link name="wheel_left_link">
    <inertial>
      <origin xyz="0 0 0.00207" rpy="0 0 0" />
      <mass value="1.82362" />
      <inertia ixx="0.00499743171" ixy="-0.00000004464" ixz="-0.00000002245" iyy="0.00499741733"
               iyz="0.00000000164" izz="0.00839239692" />
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="-3.141592653589793 0 0" />
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/wheel.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <cylinder radius="0.0985" length="0.04" />
      </geometry>
    </collision>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <origin xyz="0 -0.2022 0" rpy="-1.5707963267948966 0 0" />
    <axis xyz="0 0 1" />
    <limit effort="6.0" velocity="10.152284264" />
    <parent link="base_link" />
    <child link="wheel_right_link" />
  </joint>
  <link name="wheel_right_link">
    <inertial>
      <origin xyz="0 0 -0.00207" rpy="0 0 0" />
      <mass value="1.82362" />
      <inertia ixx="0.00499743171" ixy="0.00000004464" ixz="-0.00000002245" iyy="0.00499741733"
               iyz="-0.00000000164" izz="0.00839239692" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/wheel.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <cylinder radius="0.0985" length="0.04" />
      </geometry>
    </collision>
  </link>
  <joint name="caster_front_left_1_joint" type="fixed">
    <origin xyz="0.1695 0.102 -0.0335" rpy="0 0 0" />
    <parent link="base_link" />
    <child link="caster_front_left_1_link" />
  </joint>
  <link name="caster_front_left_1_link">
    <inertial>
      <origin xyz="-0.01108 0.00003 -0.03" rpy="0 0 0" />
      <mass value="0.101" />
      <inertia ixx="0.00002779423" ixy="-0.00000001384" ixz="0.0000074479" iyy="0.00002767062"
               iyz="-0.00000002774" izz="0.00001727605" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_1.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
  </link>
  <joint name="caster_front_left_2_joint" type="fixed">
    <origin xyz="-0.016 0 -0.04" rpy="-1.5707963267948966 0 0" />
    <parent link="caster_front_left_1_link" />
    <child link="caster_front_left_2_link" />
  </joint>
  <link name="caster_front_left_2_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.03677" />
      <inertia ixx="0.00000755221" ixy="0" ixz="0" iyy="0.00000755221" iyz="0"
               izz="0.00001281996" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_2.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <sphere radius="0.025" />
      </geometry>
    </collision>
  </link>
  <joint name="caster_front_right_1_joint" type="fixed">
    <origin xyz="0.1695 -0.102 -0.0335" rpy="0 0 0" />
    <parent link="base_link" />
    <child link="caster_front_right_1_link" />
  </joint>
  <link name="caster_front_right_1_link">
    <inertial>
      <origin xyz="-0.01108 0.00003 -0.03" rpy="0 0 0" />
      <mass value="0.101" />
      <inertia ixx="0.00002779423" ixy="-0.00000001384" ixz="0.0000074479" iyy="0.00002767062"
               iyz="-0.00000002774" izz="0.00001727605" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_1.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
  </link>
  <joint name="caster_front_right_2_joint" type="fixed">
    <origin xyz="-0.016 0 -0.04" rpy="-1.5707963267948966 0 0" />
    <parent link="caster_front_right_1_link" />
    <child link="caster_front_right_2_link" />
  </joint>
  <link name="caster_front_right_2_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.03677" />
      <inertia ixx="0.00000755221" ixy="0" ixz="0" iyy="0.00000755221" iyz="0"
               izz="0.00001281996" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_2.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <sphere radius="0.025" />
      </geometry>
    </collision>
  </link>
  <joint name="caster_back_left_1_joint" type="fixed">
    <origin xyz="-0.1735 0.102 -0.0335" rpy="0 0 0" />
    <parent link="base_link" />
    <child link="caster_back_left_1_link" />
  </joint>
  <link name="caster_back_left_1_link">
    <inertial>
      <origin xyz="-0.01108 0.00003 -0.03" rpy="0 0 0" />
      <mass value="0.101" />
      <inertia ixx="0.00002779423" ixy="-0.00000001384" ixz="0.0000074479" iyy="0.00002767062"
               iyz="-0.00000002774" izz="0.00001727605" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_1.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
  </link>
  <joint name="caster_back_left_2_joint" type="fixed">
    <origin xyz="-0.016 0 -0.04" rpy="-1.5707963267948966 0 0" />
    <parent link="caster_back_left_1_link" />
    <child link="caster_back_left_2_link" />
  </joint>
  <link name="caster_back_left_2_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.03677" />
      <inertia ixx="0.00000755221" ixy="0" ixz="0" iyy="0.00000755221" iyz="0"
               izz="0.00001281996" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_2.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <sphere radius="0.025" />
      </geometry>
    </collision>
  </link>
  <joint name="caster_back_right_1_joint" type="fixed">
    <origin xyz="-0.1735 -0.102 -0.0335" rpy="0 0 0" />
    <parent link="base_link" />
    <child link="caster_back_right_1_link" />
  </joint>
  <link name="caster_back_right_1_link">
    <inertial>
      <origin xyz="-0.01108 0.00003 -0.03" rpy="0 0 0" />
      <mass value="0.101" />
      <inertia ixx="0.00002779423" ixy="-0.00000001384" ixz="0.0000074479" iyy="0.00002767062"
               iyz="-0.00000002774" izz="0.00001727605" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_1.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
  </link>
  <joint name="caster_back_right_2_joint" type="fixed">
    <origin xyz="-0.016 0 -0.04" rpy="-1.5707963267948966 0 0" />
    <parent link="caster_back_right_1_link" />
    <child link="caster_back_right_2_link" />
  </joint>
  <link name="caster_back_right_2_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="0.03677" />
      <inertia ixx="0.00000755221" ixy="0" ixz="0" iyy="0.00000755221" iyz="0"
               izz="0.00001281996" />
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://example-robot-data/robots/tiago_description/meshes/pmb2/wheels/caster_2.stl" />
      </geometry>
      <material name="pmb2_dark_grey" />
    </visual>
    <collision>
      <geometry>
        <sphere radius="0.025" />
      </geometry>
    </collision>
  </link>
  <joint name="mount_joint" type="fixed">
    <origin xyz="0 0 0.193" rpy="0 0 0" />
    <parent link="base_link" />
    <child link="mount_link" />
  </joint>
  <link name="mount_link" />
</robot>
