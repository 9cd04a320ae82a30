<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_cli</name>
  <version>0.1.0</version>
  <description>The `ros2` command where no ros2cli is installed (the PyPI wheels of ROS 2 Jazzy carry none): run and pkg as ros2run does them, bag (the project's recorder, replayer and info), the everyday topic / service / action / param / node / interface verbs and launch of XML and YAML launch files, with ros2cli's arguments and output.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_bags</exec_depend>
  <exec_depend>rosidl_parser</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
