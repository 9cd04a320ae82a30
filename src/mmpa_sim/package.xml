<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mmpa_sim</name>
  <version>0.1.0</version>
  <description>The moving-magnet planar actuator (6 DOF, flexible modes, commutation error) with its feedback controller, simulated trial by trial over ROS 2: the node over mmpa_model, and the Bode and error-budget tools.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>mmpa_model</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_server</exec_depend>  <!-- the error budget's class trajectory -->
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
