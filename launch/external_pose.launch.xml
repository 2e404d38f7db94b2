<?xml version="1.0"?>
<!--
  The pipeline without a trajectory node: pose_command comes from your own motion-cueing node
  (docs/cueing.md has the contract: rates, QoS, stamps).

    ros2 launch stewart_platform external_pose.launch.xml namespace:=rig1
-->
<launch>
  <arg name="preset" default="$(find-pkg-share stewart_platform)/config/ubc_1997.yaml"
       description="preset file (ROS parameter-file layout)"/>
  <arg name="namespace" default="" description="namespace of the platform's nodes and topics"/>
  <arg name="mode" default="lockstep" description="plant mode: lockstep or realtime"/>
  <arg name="law" default="pressure_feedback"
       description="controller law: p, pressure_feedback or model_based"/>
  <arg name="max_samples" default="0"
       description="control periods the plant runs (0: until Ctrl-C)"/>
  <arg name="view" default="true" description="start the view node (platform_markers)"/>
  <include file="$(find-pkg-share stewart_platform)/launch/pipeline.launch.xml">
    <arg name="preset" value="$(var preset)"/>
    <arg name="namespace" value="$(var namespace)"/>
    <arg name="mode" value="$(var mode)"/>
    <arg name="law" value="$(var law)"/>
    <arg name="max_samples" value="$(var max_samples)"/>
    <arg name="view" value="$(var view)"/>
    <arg name="trajectory" value="false"/>
  </include>
</launch>
