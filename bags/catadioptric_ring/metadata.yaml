rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    camera: '{"cx": 240.0, "cy": 240.0, "direction": 1, "image_height": 480, "image_width":
      480, "model": "catadioptric", "offset": 0.0, "r_inner": 60.0, "r_outer": 230.0}'
    description: Raw catadioptric (donut) images, 480 x 480, driving past the 
      landmarks.
    details: '{"camera": {"cx": 240.0, "cy": 240.0, "direction": 1, "image_height":
      480, "image_width": 480, "model": "catadioptric", "offset": 0.0, "r_inner":
      60.0, "r_outer": 230.0}}'
    frames: '30'
    generator: python -m anglenav_ros.bagio.fixtures
    landmarks: '["L1", "L2", "L3"]'
    scenario: catadioptric_ring
    scene: lab
  duration:
    nanoseconds: 5800000000
  files:
  - duration:
      nanoseconds: 5800000000
    message_count: 90
    path: catadioptric_ring.mcap
    starting_time:
      nanoseconds_since_epoch: 1700000000000000000
  message_count: 90
  relative_file_paths:
  - catadioptric_ring.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1700000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 30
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
  - message_count: 30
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
  - message_count: 30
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
