<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults of the mtc_planner processes (Fast DDS 2.14, rmw_fastrtps in Jazzy).

  mtc_planner.ros.dds_env points FASTRTPS_DEFAULT_PROFILES_FILE here for every process it
  starts and for every node and tool of the package, unless that variable is already set (a
  profile of your own wins). ROS QoS (reliability, history, depth, durability) still comes
  from the code; this file changes one timing, measured on this project's machine:

  * Participant announcements every 0.25 s instead of 3 s. A participant that starts while
    others run is not always discovered at once: the reply of one already running can be
    missed (about one start in three), and discovery then waits for that participant's next
    periodic announcement. A node took 0.1 s or 2.5 to 2.8 s to appear on the graph; with
    0.25 s the worst case is 0.3 s. The lease (how long a silent participant is kept) stays
    at its default of 20 s.

  Reliable writers keep Fast DDS's 3 s heartbeat period. A 0.1 s period removed 2.4 to 3.2 s
  stalls of the simulator's fast stream (6 of 16 runs without it, 0 of 24 with it), but with
  it the planner's end-to-end p50 was 107 and 133 ms in two runs of the latency benchmark
  (3 to 62 ms in three runs without it; the cause is not understood), so it is left out.

  Issue 15 (latency tails): the planner's p99 of 60 ms and max of 181 ms were its
  four-thread MultiThreadedExecutor (publish -> callback p99 53 ms; with one
  SingleThreadedExecutor thread p99 8.3 ms, max 12.8 ms at load 9: README "Latency"), not the
  transport. PlanResult is now flat arrays, 44 KB for 501 samples, under the 64 KiB at which
  Fast DDS fragments a sample, so a lost fragment waiting for the next heartbeat cannot delay
  an answer. No per-topic profile was needed for that; rmw_fastrtps would load a
  <data_writer> profile named after a topic if one is added here.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="mtc_planner_participant" is_default_profile="true">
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
