<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the team's processes on one host: every node, the recorder, the live
  view and the CLI commands set FASTDDS_DEFAULT_PROFILES_FILE to it when no profile file is
  set (resilient_mas_ros.fastdds_profile). Runs across hosts take
  config/fastdds_network.xml instead.

  * A participant announces itself once as it starts, then every 3 s (Fast DDS default: also 5
    more times, 0.1 s apart, in its first half second). Fast DDS 3.2.3 can deadlock a
    participant whose event thread runs its announcement while a discovery thread removes a
    departing peer's writers (eProsima/Fast-DDS#6502; docs/architecture.md, "The middleware's
    own hangs"); those early announcements made a participant's first half second its most
    exposed time. benchmarks/bench_churn.py (participants living 0.3 s): 3 of 8 processes
    hung with the defaults, 0 of 8 with this profile. Discovery does not wait for the next
    announcement: a participant answers a newcomer's announcement with its own at once.
  * The fault injector's command reader frees each sample's buffer (DYNAMIC history; the
    injector also sets RMW_FASTRTPS_USE_QOS_FROM_XML=1 so that the middleware takes it from
    here). rmw_fastrtps gives every reader the PREALLOCATED_WITH_REALLOC history, whose sample
    buffers grow to the largest sample ever held and never shrink. The command topic is open to
    anyone on the domain; back-to-back 10 MB commands from a KEEP_ALL writer (each refused,
    unread, as too long) queued in the reader and left every queued buffer at 10 MB: +200 MB
    for 20 of them. With this profile the same 20 leave the injector's memory where it was.

  The other profiles restate what rmw_fastrtps sets by itself when it is not told to take the
  XML's (rmw_fastrtps defaults restated: rmw_fastrtps_shared_cpp participant.cpp,
  publisher.cpp, subscription.cpp): synchronous publishing, PREALLOCATED_WITH_REALLOC
  histories (also of discovery), no data sharing. The ROS QoS of each endpoint (reliability,
  durability, history, depth) is applied on top by the middleware as always.
  config/fastdds_network.xml carries the same writer and reader profiles.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="rmas_rmw_defaults_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <readerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</readerHistoryMemoryPolicy>
          <writerHistoryMemoryPolicy>PREALLOCATED_WITH_REALLOC</writerHistoryMemoryPolicy>
          <discovery_config>
            <initialAnnouncements>
              <count>0</count>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="rmas_rmw_defaults_writer" is_default_profile="true">
      <qos>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="rmas_rmw_defaults_reader" is_default_profile="true">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>
    <data_reader profile_name="/fault_injector/command">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
