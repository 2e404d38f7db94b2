<?xml version="1.0"?>
<!--
  The pipeline: trajectory, kinematics, controller and plant nodes, and the view node.

    ros2 launch stewart_platform pipeline.launch.xml
    ros2 launch stewart_platform pipeline.launch.xml namespace:=rig1 mode:=realtime law:=p
    ros2 launch stewart_platform pipeline.launch.xml preset:=/path/to/my_preset.yaml

  Every node runs on the plant's /clock (use_sim_time), in lockstep and in realtime; with a
  namespace, /clock moves to /<namespace>/clock on every node. docs/nodes.md lists the arguments.
-->
<launch>
  <arg name="preset" default="$(find-pkg-share stewart_platform)/config/ubc_1997.yaml"
       description="preset file (ROS parameter-file layout)"/>
  <arg name="namespace" default="" description="namespace of the platform's nodes and topics"/>
  <arg name="mode" default="lockstep" description="plant mode: lockstep or realtime"/>
  <arg name="law" default="pressure_feedback"
       description="controller law: p, pressure_feedback or model_based"/>
  <arg name="trajectory" default="true"
       description="start the trajectory node (false: pose_command comes from your node)"/>
  <arg name="amplitude" default="0.05" description="x-sine amplitude of the trajectory node [m]"/>
  <arg name="frequency_hz" default="1.0" description="x-sine frequency [Hz]"/>
  <arg name="max_samples" default="0"
       description="control periods the plant runs (0: until Ctrl-C)"/>
  <arg name="view" default="true" description="start the view node (platform_markers)"/>

  <!-- every argument checked by the nodes' own parameter schema before anything starts: a bad
       value ends the launch with the node's one-line error and exit status 1 -->
  <let name="arguments_checked"
       value="$(eval &quot;__import__('stewart_platform.app.launch_check', fromlist=['check_in_child']).check_in_child(preset='$(var preset)', namespace='$(var namespace)', mode='$(var mode)', law='$(var law)', trajectory='$(var trajectory)', amplitude='$(var amplitude)', frequency_hz='$(var frequency_hz)', max_samples='$(var max_samples)', view='$(var view)')&quot;)"/>
  <group>
    <push_ros_namespace namespace="$(var namespace)"/>
    <set_remap from="/clock"
               to="$(eval &quot;__import__('stewart_platform.app.launch_check', fromlist=['clock_topic']).clock_topic('$(var namespace)')&quot;)"/>
    <set_parameter name="use_sim_time" value="true"/>

    <node pkg="stewart_platform" exec="trajectory_node" name="trajectory_node" output="screen"
          if="$(var trajectory)">
      <param from="$(var preset)"/>
      <param name="generator" value="sine"/>
      <param name="axis" value="x"/>
      <param name="amplitude" value="$(var amplitude)"/>
      <param name="frequency_hz" value="$(var frequency_hz)"/>
      <param name="rate_hz" value="100.0"/>
      <param name="time_origin" value="zero"/>
    </node>
    <node pkg="stewart_platform" exec="kinematics_node" name="kinematics_node" output="screen">
      <param from="$(var preset)"/>
    </node>
    <node pkg="stewart_platform" exec="controller_node" name="controller_node" output="screen">
      <param from="$(var preset)"/>
      <param name="law" value="$(var law)"/>
    </node>
    <!-- the plant sets the pace: when it stops (max_samples, or a fault), everything stops -->
    <node pkg="stewart_platform" exec="plant_node" name="plant_node" output="screen"
          on_exit="shutdown">
      <param from="$(var preset)"/>
      <param name="use_sim_time" value="false"/>
      <param name="mode" value="$(var mode)"/>
      <param name="max_samples" value="$(var max_samples)"/>
    </node>
    <node pkg="stewart_platform" exec="viz_node" name="viz_node" output="screen"
          if="$(var view)">
      <param from="$(var preset)"/>
    </node>
  </group>
</launch>
