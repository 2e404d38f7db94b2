<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>stewart_platform</name>
  <version>0.1.0</version>
  <description>
    Simulator of a hydraulic Stewart platform (6-DOF motion base): platform
    kinematics and dynamics, hydraulic actuator models, controllers and ROS 2
    nodes, with YAML presets.
  </description>
  <maintainer email="maintainers@stewart-platform.invalid">stewart_platform maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- the cueing node: vehicle motion in (Imu, Odometry), the motion-enable service -->
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <!-- the plant node's joint_states, lifecycle and e-stop service (the hardware bridge) -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- bags: the rosbags library (pip: rosbags; rosdep key python3-rosbags-pip) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- stewart sweep: the distributed engine, the results table, the progress bar -->
  <exec_depend>python3-dask</exec_depend>
  <exec_depend>python3-distributed</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- independent readers of the bags in the tests (pip: mcap, mcap-ros2-support) -->
  <test_depend>python3-mcap-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
