rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    complete: 'true'
    recorder: picker_bag
  duration:
    nanoseconds: 162029166667
  files:
  - duration:
      nanoseconds: 162029166667
    message_count: 34411
    path: harvest_timing.mcap
    starting_time:
      nanoseconds_since_epoch: 1145833333
  message_count: 34411
  relative_file_paths:
  - harvest_timing.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1145833333
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 16292
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: best_effort
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  - message_count: 458
    topic_metadata:
      name: /gripper/state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: picker_interfaces/msg/GripperState
      type_description_hash: 
        RIHS01_b3a3d160e38c9b71c75b77947e6d26221eebc47d9aca62d2ef5653bf0fad3440
  - message_count: 6972
    topic_metadata:
      name: /joint_states
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 6670
    topic_metadata:
      name: /odom
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 121
    topic_metadata:
      name: /sim/events
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: picker_interfaces/msg/Event
      type_description_hash: 
        RIHS01_533c12815b4e321d5db975cad92031890e93ae48a33f979a6c133241730160e7
  - message_count: 324
    topic_metadata:
      name: /sim/fruits
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: picker_interfaces/msg/FruitArray
      type_description_hash: 
        RIHS01_be9e14bf8a63d97f3d879e384126c2d5b6cd09f9d9f9370017fba43750695768
  - message_count: 343
    topic_metadata:
      name: /planner/status
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 3231
    topic_metadata:
      name: /arm/servo_state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: picker_interfaces/msg/ServoState
      type_description_hash: 
        RIHS01_cfb35a47ce4d7246557ad8a55be44084b8cad2b302b70e12fc59cef6fbe9f7ec
  version: 9
