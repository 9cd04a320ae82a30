<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_core</name>
  <version>0.1.0</version>
  <description>The ROS-free numerics every package shares: the trajectory containers and the one definition of the axes and signal names, signal helpers (derivatives, zero-phase filter, delay advance), error metrics, config files read without ROS, seeds. numpy, scipy and PyYAML only.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
