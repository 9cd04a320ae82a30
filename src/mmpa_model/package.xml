<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mmpa_model</name>
  <version>0.1.0</version>
  <description>The moving-magnet planar actuator as a ROS-free library: its parameters (config/mmpa.yaml), the true and nominal plant, the feedback controller design, stability and frequency responses (python-control), mass feedforward and the closed-loop trial simulator. The sim node, the ILC expert and the feedforward models import it.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_core</exec_depend>  <!-- config files, axes, metrics, the delay advance -->
  <exec_depend>python3-control</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
