<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of a simulated episode (dressing_episode sets
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless it, or FASTDDS_DEFAULT_PROFILES_FILE,
  is set already; on hardware nothing is changed).

  Participants announce themselves every 0.5 s rather than Fast DDS's 3 s. Seven processes
  start at once on a busy machine; one that missed another's first five announcements
  (100 ms apart) otherwise waited for the next periodic one, and the episode's start with
  it: 2.7-3.0 s of about 13 s of wall time an episode (docs/evaluation.md).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="baxter_dressing_simulation" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
