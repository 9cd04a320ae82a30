<!--
  The TAIL-ILC testbed graph: trajectory server, 1-4 MMPA sims, the ILC expert and the
  feedforward server (and, with record:=true, a recorder of every topic).

    ros2 launch tail_ilc_bringup testbed.launch.xml
    ros2 launch tail_ilc_bringup testbed.launch.xml model:=reports/<run>/model sims:=2
    ros2 launch tail_ilc_bringup testbed.launch.xml namespace:=/lab plant_params:=bench/plants/aligned_array.yaml

  The same file runs with the real `ros2 launch` of a full ROS 2 Jazzy install.
-->
<launch>
  <arg name="model" default="" description="model directory the feedforward server serves (from `ros2 run tail_ilc_ff train`); empty: none yet"/>
  <arg name="sims" default="1" description="number of MMPA sims, 1 to 4 (mmpa_sim, mmpa_sim_2, ...)"/>
  <arg name="namespace" default="" description="namespace of every node (empty: none)"/>
  <arg name="plant_params" default="$(find-pkg-share mmpa_model)/config/mmpa.yaml" description="plant and controller parameters file of the sims; the expert designs its ILC from the same file"/>
  <arg name="record" default="false" description="true: record every topic into bags/"/>

  <node pkg="trajectory_server" exec="server" name="trajectory_server" namespace="$(var namespace)"/>

  <node pkg="mmpa_sim" exec="sim" name="mmpa_sim" namespace="$(var namespace)">
    <param from="$(var plant_params)"/>
  </node>
  <node pkg="mmpa_sim" exec="sim" name="mmpa_sim_2" namespace="$(var namespace)" if="$(eval '$(var sims) >= 2')">
    <param from="$(var plant_params)"/>
  </node>
  <node pkg="mmpa_sim" exec="sim" name="mmpa_sim_3" namespace="$(var namespace)" if="$(eval '$(var sims) >= 3')">
    <param from="$(var plant_params)"/>
  </node>
  <node pkg="mmpa_sim" exec="sim" name="mmpa_sim_4" namespace="$(var namespace)" if="$(eval '$(var sims) >= 4')">
    <param from="$(var plant_params)"/>
  </node>

  <node pkg="ilc_expert" exec="expert" name="ilc_expert" namespace="$(var namespace)">
    <param name="mmpa_config" value="$(var plant_params)"/>
  </node>

  <node pkg="tail_ilc_ff" exec="server" name="tail_ilc_ff" namespace="$(var namespace)">
    <param name="model" value="$(var model)"/>
  </node>

  <node pkg="tail_ilc_bags" exec="record" name="rosbag2_recorder" namespace="$(var namespace)" args="--all" if="$(var record)"/>
</launch>
