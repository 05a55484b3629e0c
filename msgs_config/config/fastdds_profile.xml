<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS participant profile of every process lss run (and the test suite) starts, through
  FASTRTPS_DEFAULT_PROFILES_FILE unless the user sets a profile file of their own.

  It changes timing only. Discovery: a participant announces itself every 0.5 s (Fast DDS: 3 s) and
  ten times at 0.1 s when it starts (Fast DDS: five). A participant that missed the burst of another
  that started at the same instant otherwise finds it only at the next 3 s announcement, which
  adds seconds to a run's start-up (docs/benchmarks.md). The lease (20 s) is Fast DDS's default. Transports and the discovery range are
  left to rmw_fastrtps (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST still applies).

  Reliable repair: a writer with samples not yet acknowledged sends a heartbeat every 0.1 s (Fast
  DDS: 3 s), so a sample that a reader's transport dropped (its shared-memory port or socket full,
  as under a flood of 10,000 foreign messages a second) is asked for and sent again within about
  0.1 s, not after up to 3 s, which would outlast the plant's command timeout
  (tests/system/test_security.py floods a run).
  A writer whose samples are all acknowledged sends no periodic heartbeat, so an idle topic costs nothing.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="lss_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>20</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements><count>10</count><period><sec>0</sec><nanosec>100000000</nanosec></period></initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="lss_data_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
