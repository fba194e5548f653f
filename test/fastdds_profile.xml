<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile of the test session (conftest.py points
  FASTRTPS_DEFAULT_PROFILES_FILE here; the processes the tests start inherit it).

  Why: a participant that starts while others run is not always discovered at once. Its
  initial announcements arrive, but the reply of a participant already running can be missed
  (measured on this machine with Fast DDS 2.14 and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST:
  about one start in three), and discovery then waits for that participant's next periodic
  announcement, every 3 s by default: a node took 0.1 s or 2.5 to 2.8 s to appear on the
  graph. More initial announcements do not help (same measurement with 20 of them); a 0.25 s
  announcement period brings the worst case to 0.3 s. The lease (how long a silent
  participant is kept) stays at its default of 20 s.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="mtc_planner_tests" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
