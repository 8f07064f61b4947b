rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    camera: '{"direction": 1, "height": 256, "model": "cylindrical", "offset": 0.0,
      "width": 1024}'
    description: "Record a full homing run to goal A: 2 s of the goal view, then the
      run from a start. The run is closed loop in simulation: exact bearings -> hybrid
      automaton (Sec. IV) -> command shaper -> unicycle base at the B21R's limits,
      10 Hz control, 5 Hz frames."
    details: '{"final_error_m": 0.004260090120449738, "goal": "A", "goal_pose": [6.0,
      4.3, 0.0], "goal_view": [0.0, 2.0], "reached": true, "start_pose": [4.6, 3.3,
      0.55]}'
    frames: '83'
    generator: python -m anglenav_ros.bagio.fixtures
    landmarks: '["L1", "L2", "L3"]'
    scenario: homing_run
    scene: lab
  duration:
    nanoseconds: 16400000000
  files:
  - duration:
      nanoseconds: 16400000000
    message_count: 249
    path: homing_run.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
  message_count: 249
  relative_file_paths:
  - homing_run.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 83
    topic_metadata:
      name: /image/compressed
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 5
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: best_effort
      serialization_format: cdr
      type: sensor_msgs/msg/CompressedImage
      type_description_hash: 
        RIHS01_15640771531571185e2efc8a100baf923961a4d15d5569652e6cb6691e8e371a
  - message_count: 83
    topic_metadata:
      name: /odom
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 83
    topic_metadata:
      name: /bearings_truth
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: system_default
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  version: 9
