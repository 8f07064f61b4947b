rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    camera: '{"direction": 1, "height": 256, "model": "cylindrical", "offset": 0.0,
      "width": 1024}'
    description: Record a slow turn at goal F while the light dims to -30 % and 
      jumps to +30 %.
    details: '{"gain": [[0.0, 1.0], [2.0, 1.0], [3.0, 0.7], [5.0, 0.7], [5.2, 1.3],
      [7.0, 1.3], [7.2, 1.0], [8.0, 1.0]], "pose_start": [6.0, 5.8, -1.0]}'
    frames: '40'
    generator: python -m anglenav_ros.bagio.fixtures
    landmarks: '["L1", "L2", "L3"]'
    scenario: lighting_change
    scene: lab
  duration:
    nanoseconds: 7800000000
  files:
  - duration:
      nanoseconds: 7800000000
    message_count: 120
    path: lighting_change.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
  message_count: 120
  relative_file_paths:
  - lighting_change.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 40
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
  - message_count: 40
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
  - message_count: 40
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
