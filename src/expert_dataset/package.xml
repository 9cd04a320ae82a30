<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>expert_dataset</name>
  <version>0.1.0</version>
  <description>The expert dataset of a task class: its format on disk and writer, the same dataset as a bag of ExpertRecord messages, and the loader of either; below the expert that writes it and the students that train from it.</description>
  <maintainer email="tail-ilc@example.org">TAIL-ILC testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>tail_ilc_core</exec_depend>
  <exec_depend>tail_ilc_common</exec_depend>
  <exec_depend>tail_ilc_bags</exec_depend>
  <exec_depend>tail_ilc_msgs</exec_depend>
  <exec_depend>rclpy</exec_depend>  <!-- the bag's CDR -->
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
