<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults of the mtc_planner processes (Fast DDS 2.14, rmw_fastrtps in Jazzy).

  mtc_planner.ros.dds_env points FASTRTPS_DEFAULT_PROFILES_FILE here for every process it
  starts and for every node and tool of the package, unless that variable is already set (a
  profile of your own wins). ROS QoS (reliability, history, depth, durability) still comes
  from the code; this file changes two timings, measured on this project's machine:

  * Participant announcements every 0.25 s instead of 3 s. A participant that starts while
    others run is not always discovered at once: the reply of one already running can be
    missed (about one start in three), and discovery then waits for that participant's next
    periodic announcement. A node took 0.1 s or 2.5 to 2.8 s to appear on the graph; with
    0.25 s the worst case is 0.3 s. The lease (how long a silent participant is kept) stays
    at its default of 20 s.

  Reliable writers send a heartbeat every 0.1 s instead of 3 s (the default data_writer
  profile below, so it holds for every topic in every namespace; a profile named after a
  topic, such as "/joint_states", would hold for that name only). A sample the transport
  drops, as shared memory does when a reader's port queue (512 samples) is full, is sent
  again only after a heartbeat tells the reader it is missing. With 3 s, a simulator's fast
  stream to a reader that lagged waited 6.1 s to be complete (a reader stopped while 2,000
  samples were written, then continued: 6.11 to 6.16 s in four runs), longer than the
  learning controller's 5 s rollout timeout (one fresh-clone CI run failed so: 544 of 601
  joint_states within 5 s). With 0.1 s: 0.15 to 0.36 s. Heartbeats are only sent while a
  writer has unacknowledged samples. The planner's latency did not change (1,000 requests,
  interleaved: raw p50 3.1 and 2.8 ms with it, 4.1 and 3.5 ms without, on a slow hour).
  An earlier session measured the planner's end-to-end p50 at 107 and 133 ms with a 0.1 s
  period; that was with a four-thread executor, and it did not come back.
  test_ros_dds_env checks the period in a real process through the repair time.

  Issue 15 (latency tails): the planner's p99 of 60 ms and max of 181 ms were its
  four-thread MultiThreadedExecutor (publish -> callback p99 53 ms; with one
  SingleThreadedExecutor thread p99 8.3 ms, max 12.8 ms at load 9: README "Latency"), not the
  transport. PlanResult is now flat arrays, 44 KB for 501 samples, under the 64 KiB at which
  Fast DDS fragments a sample, so a lost fragment waiting for the next heartbeat cannot delay
  an answer.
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
  <data_writer profile_name="mtc_planner_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
