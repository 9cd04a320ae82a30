<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_bringup</name>
  <version>0.1.0</version>
  <description>Recording every run to rosbag2-compatible MCAP bags, replay, bag info (and the end-to-end study).</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>mmpa_model</exec_depend>
  <exec_depend>mmpa_sim</exec_depend>  <!-- the demo runs its sims -->
  <exec_depend>ilc_expert</exec_depend>
  <exec_depend>tail_ilc_ff</exec_depend>
  <exec_depend>trajectory_server</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
