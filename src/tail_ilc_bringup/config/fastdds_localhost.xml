<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The loopback variant of fastdds.xml (keep the two alike; tests/test_dds_profiles.py
  checks they differ only here): the same shared-memory and discovery settings, and the
  UDPv4 transport restricted to 127.0.0.1, so that with localhost discovery the nodes
  also listen on the loopback interface only (with fastdds.xml, rmw's localhost range
  restricts discovery, but the sockets bind 0.0.0.0). env.sh picks this file when
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; tail_ilc_common.node_process.use_private_domain
  does the same for the tests, benchmarks and the demo.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>shm_large_messages</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>       <!-- bytes per participant -->
      <maxMessageSize>16777216</maxMessageSize>   <!-- larger messages are fragmented -->
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>udp</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="tail_ilc_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>shm_large_messages</transport_id>
        <transport_id>udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <!-- announce every 1 s (default 3 s): a participant that joins late (a
               `ros2 topic list`, a restarted node) sees the graph within about a
               second; measured: up to 2.8 s with the default -->
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!-- Samples' memory allocated per sample and freed when they leave the history
       (rmw's own choice, PREALLOCATED_WITH_REALLOC, keeps the largest payload a writer
       ever sent: a trajectory server that answered one 350 MB trajectory stayed 350 MB
       larger). Applied because env.sh sets RMW_FASTRTPS_USE_QOS_FROM_XML=1; the ROS QoS
       the nodes set in code still apply. Measured in bench/memory.py and bench/dds.py. -->
  <data_writer profile_name="tail_ilc_writer" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_writer>
  <!-- A service's response writer (rmw_fastrtps takes the profile named "service" for
       them; it replaces the default profile, so the memory policy is repeated): a
       response waits up to max_blocking_time for the client's response reader to be
       discovered, then is dropped with "failed to send response (timeout): client will
       not receive response". With rmw's 100 ms, goals sent right after wait_for_server
       by a client starting beside 16 others on a loaded machine lose their acceptances
       (bench/load.py counts lost answers). -->
  <data_writer profile_name="service">
    <qos>
      <reliability>
        <max_blocking_time><sec>2</sec></max_blocking_time>
      </reliability>
    </qos>
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_writer>
  <!-- A reader keeps up to 100 000 samples not yet taken (Fast DDS's default: 5 000), so a
       KEEP_ALL subscription (the recorder's) takes bursts from several publishers whole;
       past the limit a reader refuses samples, and each refused one waits for a
       retransmission (bench/bags.py: 3 bursts of 5 000 PoseStamped). Memory is taken only
       for samples waiting. -->
  <data_reader profile_name="tail_ilc_reader" is_default_profile="true">
    <topic>
      <resourceLimitsQos>
        <max_samples>100000</max_samples>
        <max_instances>1</max_instances>  <!-- ROS topics have no keys: one instance -->
        <max_samples_per_instance>100000</max_samples_per_instance>
        <allocated_samples>100</allocated_samples>
      </resourceLimitsQos>
    </topic>
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_reader>
</profiles>
