<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for runs across hosts (scripts/*.sh with -network use it unless
  FASTDDS_DEFAULT_PROFILES_FILE is already set).

  * UDPv4 only: the shared-memory transport is for processes of one host; without it the
    traffic of co-located agents goes through the network stack like that of remote ones
    (and a test bed made of network namespaces on one kernel really uses its links).
  * A 50 ms heartbeat on reliable writers (Fast DDS default: 3 s). A reliable reader learns
    that it missed a sample only from a heartbeat, so on a lossy link the default makes a lost
    sample (and every later one, delivered in order behind it) late by up to seconds; measured
    on 5 % loss: latency p50 about 1 s with the defaults, about 20 ms with this profile
    (benchmarks/bench_network.py). The cost is one small heartbeat per writer per 50 ms.
  * Readers answer a heartbeat at once (heartbeat_response_delay 0): repairs do not wait.
  * The fault injector's command reader frees each sample's buffer (DYNAMIC history), and the
    settings rmw_fastrtps makes by itself are restated (rmw_fastrtps defaults restated), so the
    injector can take this file whole: see config/fastdds_team.xml.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>rmas_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="rmas_network_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>rmas_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <readerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</readerHistoryMemoryPolicy>
          <writerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</writerHistoryMemoryPolicy>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="rmas_network_writer" is_default_profile="true">
      <qos>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <times>
        <heartbeat_period>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeat_period>
        <nack_response_delay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </nack_response_delay>
      </times>
    </data_writer>
    <data_reader profile_name="rmas_network_reader" is_default_profile="true">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
      <times>
        <heartbeat_response_delay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </heartbeat_response_delay>
      </times>
    </data_reader>
    <!-- the fault injector's command reader (see config/fastdds_team.xml) -->
    <data_reader profile_name="/fault_injector/command">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
      <times>
        <heartbeat_response_delay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </heartbeat_response_delay>
      </times>
    </data_reader>
  </profiles>
</dds>
