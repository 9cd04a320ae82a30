<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ilc_expert</name>
  <version>0.1.0</version>
  <description>The expert: frequency-domain ILC run across trials against the MMPA sim, and the expert dataset of the trajectory class.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_bags</exec_depend>
  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>expert_dataset</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>mmpa_model</exec_depend>
  <exec_depend>trajectory_server</exec_depend>  <!-- the convergence report's class -->
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
