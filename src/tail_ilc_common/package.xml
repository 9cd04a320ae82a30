<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_common</name>
  <version>0.1.0</version>
  <description>The ROS plumbing the nodes share: parameters declared from config files, one node main, node processes, service calls, diagnostics, handler guards, thread pools, message conversions, the heap bound.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-torch</exec_depend>  <!-- compute_threads sets torch's pool (threads.py) -->
  <exec_depend>python3-threadpoolctl</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
