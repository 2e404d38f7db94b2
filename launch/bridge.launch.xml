<?xml version="1.0"?>
<!--
  The hardware bridge: the plant node with backend:=bridge (a managed node over the valve I/O
  unit, msg_docs/valve_io_protocol.md), the controller and kinematics nodes, and a trajectory
  node unless your own node publishes pose_command. Everything runs on the wall clock. Start
  the unit first: the virtual one is `stewart rig` (docs/nodes.md has its command line).

    ros2 launch stewart_platform bridge.launch.xml unit_port:=5600 namespace:=rig1
    ros2 lifecycle set /rig1/plant_node configure
    ros2 lifecycle set /rig1/plant_node activate         # engage: the ramp to home

  The plant starts unconfigured (valves disabled) unless autostart:=true. docs/nodes.md lists
  the arguments.
-->
<launch>
  <arg name="preset" default="$(find-pkg-share stewart_platform)/config/ubc_1997.yaml"
       description="preset file (ROS parameter-file layout)"/>
  <arg name="namespace" default="" description="namespace of the platform's nodes and topics"/>
  <arg name="unit_address" default="127.0.0.1"
       description="host name or IPv4 address of the valve I/O unit"/>
  <arg name="unit_port" default="5600" description="UDP port of the valve I/O unit"/>
  <arg name="law" default="pressure_feedback"
       description="controller law: p, pressure_feedback or model_based"/>
  <arg name="autostart" default="false"
       description="configure and activate the plant without a lifecycle manager"/>
  <arg name="trajectory" default="true"
       description="start the trajectory node (false: pose_command comes from your node)"/>
  <arg name="amplitude" default="0.05" description="x-sine amplitude of the trajectory node [m]"/>
  <arg name="frequency_hz" default="1.0" description="x-sine frequency [Hz]"/>
  <arg name="max_samples" default="0"
       description="sensor samples the plant runs (0: until Ctrl-C)"/>

  <!-- every argument checked by the nodes' own parameter schema before anything starts -->
  <let name="arguments_checked"
       value="$(eval &quot;__import__('stewart_platform.app.launch_check', fromlist=['check_in_child']).check_in_child(preset='$(var preset)', namespace='$(var namespace)', unit_address='$(var unit_address)', unit_port='$(var unit_port)', law='$(var law)', autostart='$(var autostart)', trajectory='$(var trajectory)', amplitude='$(var amplitude)', frequency_hz='$(var frequency_hz)', max_samples='$(var max_samples)')&quot;)"/>
  <group>
    <push_ros_namespace namespace="$(var namespace)"/>
    <set_remap from="/clock"
               to="$(eval &quot;__import__('stewart_platform.app.launch_check', fromlist=['clock_topic']).clock_topic('$(var namespace)')&quot;)"/>
    <set_parameter name="use_sim_time" value="false"/>

    <node pkg="stewart_platform" exec="trajectory_node" name="trajectory_node" output="screen"
          if="$(var trajectory)">
      <param from="$(var preset)"/>
      <param name="generator" value="sine"/>
      <param name="axis" value="x"/>
      <param name="amplitude" value="$(var amplitude)"/>
      <param name="frequency_hz" value="$(var frequency_hz)"/>
      <param name="rate_hz" value="100.0"/>
    </node>
    <node pkg="stewart_platform" exec="kinematics_node" name="kinematics_node" output="screen">
      <param from="$(var preset)"/>
    </node>
    <node pkg="stewart_platform" exec="controller_node" name="controller_node" output="screen">
      <param from="$(var preset)"/>
      <param name="law" value="$(var law)"/>
      <param name="executor" value="events"/>
      <!-- the bridge engages (its ramp to home, then the handover): no second fade-in here -->
      <param name="engage_time_s" value="0.0"/>
    </node>
    <!-- the plant is the hardware: when it ends (max_samples, an autostart failure), all end -->
    <node pkg="stewart_platform" exec="plant_node" name="plant_node" output="screen"
          on_exit="shutdown">
      <param from="$(var preset)"/>
      <param name="backend" value="bridge"/>
      <param name="mode" value="realtime"/>
      <param name="unit_address" value="$(var unit_address)"/>
      <param name="unit_port" value="$(var unit_port)"/>
      <param name="autostart" value="$(var autostart)"/>
      <param name="max_samples" value="$(var max_samples)"/>
      <param name="executor" value="events"/>
    </node>
  </group>
</launch>
