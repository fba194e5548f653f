rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 326352
  starting_time:
    nanoseconds_since_epoch: 1797206104099356524
  message_count: 6
  topics_with_message_count:
  - topic_metadata:
      name: /plan_request
      type: mtc_planner_msgs/msg/PlanRequest
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_bd089d36cba14ccb2c2542391ec1823ab4b44c4440accea71e3bbbf91e76639f
    message_count: 2
  - topic_metadata:
      name: /plan_result
      type: mtc_planner_msgs/msg/PlanResult
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_89326d9d7cbd1c371b480b4474abcbff679fc566a1f896cfe73bdc2aeec0a413
    message_count: 2
  - topic_metadata:
      name: /planned_trajectory
      type: trajectory_msgs/msg/JointTrajectory
      serialization_format: cdr
      offered_qos_profiles:
      - history: unknown
        depth: 0
        reliability: reliable
        durability: transient_local
        deadline:
          sec: 9223372036
          nsec: 854775807
        lifespan:
          sec: 9223372036
          nsec: 854775807
        liveliness: automatic
        liveliness_lease_duration:
          sec: 9223372036
          nsec: 854775807
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_179b33eba59d676f6d967ac71fe35e7ca2f64b2f3928f4a018cec115e213796e
    message_count: 2
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - spring_plan_0.mcap
  files:
  - path: spring_plan_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797206104099356524
    duration:
      nanoseconds: 326352
    message_count: 6
  custom_data: null
  ros_distro: jazzy
