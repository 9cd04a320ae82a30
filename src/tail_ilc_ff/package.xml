<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_ff</name>
  <version>0.1.0</version>
  <description>TAIL-ILC, its linear-latent variant, NN-ILC and mass feedforward: trained from the expert dataset, served over ROS 2.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_bags</exec_depend>
  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>mmpa_model</exec_depend>
  <exec_depend>expert_dataset</exec_depend>  <!-- what it trains from -->
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>  <!-- adapt waits for the refit on /diagnostics -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
