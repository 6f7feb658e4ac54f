<?xml version="1.0"?>
<!-- The Kondo KHR-2HV, written by bsproxy from its model (crates/bsproxy-proto/src/khr2/).
     APPROXIMATE geometry: boxes and cylinders, no meshes. Kondo publishes no segment
     lengths; the joints' positions are the public Webots model's joint anchors taken
     as facts, the shapes about the robot's size (35 cm, 1.2 kg). Not manufacturer
     data: +-5 mm. Joint names are the JointState names bsproxy publishes; limits are
     the daemon's default servo limits about each joint's axis. -->
<robot name="khr2hv">
  <material name="body"><color rgba="0.75 0.75 0.78 1"/></material>
  <link name="base_link">
    <visual><origin xyz="0 0 0.0450" rpy="0 0 0"/><geometry><box size="0.0600 0.0960 0.1000"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0.0450" rpy="0 0 0"/><geometry><box size="0.0600 0.0960 0.1000"/></geometry></collision>
  </link>
  <link name="imu_link">
  </link>
  <link name="head_link">
    <visual><origin xyz="0 0 0.0400" rpy="0 0 0"/><geometry><box size="0.0440 0.0500 0.0370"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 0.0400" rpy="0 0 0"/><geometry><box size="0.0440 0.0500 0.0370"/></geometry></collision>
  </link>
  <link name="left_shoulder_link">
    <visual><origin xyz="0 0.0100 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.0120" length="0.0200"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0.0100 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.0120" length="0.0200"/></geometry></collision>
  </link>
  <link name="left_upper_arm_link">
    <visual><origin xyz="0 0 -0.0296" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0593"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0296" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0593"/></geometry></collision>
  </link>
  <link name="left_forearm_link">
    <visual><origin xyz="0 0 -0.0350" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0700"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0350" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0700"/></geometry></collision>
  </link>
  <link name="right_shoulder_link">
    <visual><origin xyz="0 -0.0100 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.0120" length="0.0200"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 -0.0100 0" rpy="1.570796 0 0"/><geometry><cylinder radius="0.0120" length="0.0200"/></geometry></collision>
  </link>
  <link name="right_upper_arm_link">
    <visual><origin xyz="0 0 -0.0296" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0593"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0296" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0593"/></geometry></collision>
  </link>
  <link name="right_forearm_link">
    <visual><origin xyz="0 0 -0.0350" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0700"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0350" rpy="0 0 0"/><geometry><box size="0.0240 0.0220 0.0700"/></geometry></collision>
  </link>
  <link name="left_hip_link">
    <visual><origin xyz="0 0 -0.0100" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0200"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0100" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0200"/></geometry></collision>
  </link>
  <link name="left_thigh_link">
    <visual><origin xyz="0 0 -0.0295" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0590"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0295" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0590"/></geometry></collision>
  </link>
  <link name="left_shin_link">
    <visual><origin xyz="0 0 -0.0291" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0583"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0291" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0583"/></geometry></collision>
  </link>
  <link name="left_ankle_link">
    <visual><origin xyz="-0.0030 0 -0.0200" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0300"/></geometry><material name="body"/></visual>
    <collision><origin xyz="-0.0030 0 -0.0200" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0300"/></geometry></collision>
  </link>
  <link name="left_foot_link">
    <visual><origin xyz="0.0128 0.0100 -0.0186" rpy="0 0 0"/><geometry><box size="0.1000 0.0610 0.0078"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.0128 0.0100 -0.0186" rpy="0 0 0"/><geometry><box size="0.1000 0.0610 0.0078"/></geometry></collision>
  </link>
  <link name="right_hip_link">
    <visual><origin xyz="0 0 -0.0100" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0200"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0100" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0200"/></geometry></collision>
  </link>
  <link name="right_thigh_link">
    <visual><origin xyz="0 0 -0.0295" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0590"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0295" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0590"/></geometry></collision>
  </link>
  <link name="right_shin_link">
    <visual><origin xyz="0 0 -0.0291" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0583"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0 0 -0.0291" rpy="0 0 0"/><geometry><box size="0.0300 0.0340 0.0583"/></geometry></collision>
  </link>
  <link name="right_ankle_link">
    <visual><origin xyz="-0.0030 0 -0.0200" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0300"/></geometry><material name="body"/></visual>
    <collision><origin xyz="-0.0030 0 -0.0200" rpy="0 0 0"/><geometry><box size="0.0300 0.0300 0.0300"/></geometry></collision>
  </link>
  <link name="right_foot_link">
    <visual><origin xyz="0.0128 -0.0100 -0.0186" rpy="0 0 0"/><geometry><box size="0.1000 0.0610 0.0078"/></geometry><material name="body"/></visual>
    <collision><origin xyz="0.0128 -0.0100 -0.0186" rpy="0 0 0"/><geometry><box size="0.1000 0.0610 0.0078"/></geometry></collision>
  </link>
  <joint name="imu_link_joint" type="fixed">
    <parent link="base_link"/><child link="imu_link"/>
    <origin xyz="-0.0200 0 0.0600" rpy="3.141593 0 0"/>
  </joint>
  <joint name="head_yaw" type="revolute">
    <parent link="base_link"/><child link="head_link"/>
    <origin xyz="0.0080 0 0.0802" rpy="0 0 0"/><axis xyz="0 0 1.0000"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="base_link"/><child link="left_shoulder_link"/>
    <origin xyz="0 0.0606 0.0800" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-2.356194" upper="2.356194" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_shoulder_link"/><child link="left_upper_arm_link"/>
    <origin xyz="0 0.0217 0" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper_arm_link"/><child link="left_forearm_link"/>
    <origin xyz="0 0 -0.0593" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="base_link"/><child link="right_shoulder_link"/>
    <origin xyz="0 -0.0606 0.0800" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-2.356194" upper="2.356194" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder_link"/><child link="right_upper_arm_link"/>
    <origin xyz="0 -0.0217 0" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_elbow" type="revolute">
    <parent link="right_upper_arm_link"/><child link="right_forearm_link"/>
    <origin xyz="0 0 -0.0593" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_hip_roll" type="revolute">
    <parent link="base_link"/><child link="left_hip_link"/>
    <origin xyz="0 0.0230 0.0140" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_hip_pitch" type="revolute">
    <parent link="left_hip_link"/><child link="left_thigh_link"/>
    <origin xyz="0.0064 0 -0.0450" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_knee" type="revolute">
    <parent link="left_thigh_link"/><child link="left_shin_link"/>
    <origin xyz="0 0 -0.0590" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-0.174533" upper="2.268928" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_ankle_pitch" type="revolute">
    <parent link="left_shin_link"/><child link="left_ankle_link"/>
    <origin xyz="0 0 -0.0583" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-1.047198" upper="1.047198" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="left_ankle_roll" type="revolute">
    <parent link="left_ankle_link"/><child link="left_foot_link"/>
    <origin xyz="-0.0064 0 -0.0442" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_hip_roll" type="revolute">
    <parent link="base_link"/><child link="right_hip_link"/>
    <origin xyz="0 -0.0230 0.0140" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_hip_pitch" type="revolute">
    <parent link="right_hip_link"/><child link="right_thigh_link"/>
    <origin xyz="0.0064 0 -0.0450" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-1.570796" upper="1.570796" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh_link"/><child link="right_shin_link"/>
    <origin xyz="0 0 -0.0590" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-0.174533" upper="2.268928" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_ankle_pitch" type="revolute">
    <parent link="right_shin_link"/><child link="right_ankle_link"/>
    <origin xyz="0 0 -0.0583" rpy="0 0 0"/><axis xyz="0 1.0000 0"/>
    <limit lower="-1.047198" upper="1.047198" effort="1" velocity="10.4720"/>
  </joint>
  <joint name="right_ankle_roll" type="revolute">
    <parent link="right_ankle_link"/><child link="right_foot_link"/>
    <origin xyz="-0.0064 0 -0.0442" rpy="0 0 0"/><axis xyz="1.0000 0 0"/>
    <limit lower="-0.523599" upper="0.523599" effort="1" velocity="10.4720"/>
  </joint>
</robot>
