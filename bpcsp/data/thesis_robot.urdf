<?xml version="1.0"?>
<!-- bpcsp's model of the thesis robot (Mongo, thesis 3.2 and 5.2).
     base_link: on the floor under the robot, X forward, Y left, Z up (REP 103).
     elevator_joint (prismatic, +Z) raises the arm; arm_joint (revolute about Y) pitches it.
     With all joints at 0 the camera is 0.5 m above the floor, tilted 15 deg down (thesis 5.4):
       camera_link = (0.1 + 0.05 cos 15deg, 0, 0.5) in base_link, pitch +15 deg (X points down).
     arm_joint origin z = 0.1 + 0.05 sin 15deg so that the camera, 0.05 m ahead of the pivot, sits at 0.5 m. -->
<robot name="mongo">
  <link name="base_link"/>
  <link name="elevator"/>
  <link name="arm"/>
  <link name="camera_link"/>
  <link name="camera_optical_frame"/>

  <joint name="elevator_joint" type="prismatic">
    <parent link="base_link"/>
    <child link="elevator"/>
    <origin xyz="0.1 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="1.2" effort="100" velocity="0.2"/>
  </joint>

  <joint name="arm_joint" type="revolute">
    <parent link="elevator"/>
    <child link="arm"/>
    <origin xyz="0 0 0.112940952255126" rpy="0 0.261799387799403 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.3" upper="1.3" effort="10" velocity="1.0"/>
  </joint>

  <joint name="camera_mount" type="fixed">
    <parent link="arm"/>
    <child link="camera_link"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
  </joint>

  <joint name="camera_optical_joint" type="fixed">
    <parent link="camera_link"/>
    <child link="camera_optical_frame"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
</robot>
