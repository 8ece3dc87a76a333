rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 9950000000
  starting_time:
    nanoseconds_since_epoch: 1767225600050000000
  message_count: 697
  topics_with_message_count:
  - topic_metadata:
      name: /roller/vibration
      type: roller_twin_msgs/msg/RollerVibration
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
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
      type_description_hash: RIHS01_62b55aeaa245d85968d4298a15ae676ff18721e1a80612b308487cfae11510d7
    message_count: 200
  - topic_metadata:
      name: /twin/truth
      type: roller_twin_msgs/msg/TwinTruth
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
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
      type_description_hash: RIHS01_dad94c2378ce016602524c3355f54c3a9ab59653275a4151fbb52e33b4c3b516
    message_count: 200
  - topic_metadata:
      name: /roller/soil_stiffness
      type: roller_twin_msgs/msg/SoilStiffness
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_last
        depth: 10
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
      type_description_hash: RIHS01_6f507df1a79bef0c4678fb92c6882b4901cde06bdddaffe300a5afca40d8af82
    message_count: 297
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - twin_pass_0.mcap
  files:
  - path: twin_pass_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600050000000
    duration:
      nanoseconds: 9950000000
    message_count: 697
  custom_data:
    made_by: bags/make_samples.py
  ros_distro: jazzy
