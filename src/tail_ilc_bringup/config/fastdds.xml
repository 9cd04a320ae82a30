<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the testbed (env.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to this
  file unless it is already set). The messages here are large: a GetFeedforward request
  carries an 833 kB Trajectory, a RunTrial answer about 1 MB per axis. Fast DDS's default
  shared-memory segment (512 kB) cannot hold them: an 833 kB request took 10.3 ms
  (median) with Fast DDS's defaults here and 2.8 ms with this profile, both measured in
  one run of bench/dds.py. UDPv4 stays for discovery and other hosts.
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
</profiles>
