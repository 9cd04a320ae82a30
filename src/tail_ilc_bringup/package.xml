<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tail_ilc_bringup</name>
  <version>0.1.0</version>
  <description>The end-to-end study (make demo: datasets, training, evaluation, report and figures), a day in the lab, the launch file of the graph and the study's configuration (presets, plants, Fast DDS profiles).</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_bags</exec_depend>
  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>expert_dataset</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>mmpa_model</exec_depend>
  <exec_depend>mmpa_sim</exec_depend>  <!-- the demo runs its sims -->
  <exec_depend>ilc_expert</exec_depend>
  <exec_depend>tail_ilc_ff</exec_depend>
  <exec_depend>trajectory_server</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
