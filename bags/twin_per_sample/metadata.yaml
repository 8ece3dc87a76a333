rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 2999500000
  starting_time:
    nanoseconds_since_epoch: 1767225600000500000
  message_count: 6000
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
    message_count: 6000
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - twin_per_sample_0.mcap
  files:
  - path: twin_per_sample_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1767225600000500000
    duration:
      nanoseconds: 2999500000
    message_count: 6000
  custom_data:
    made_by: bags/make_samples.py
  ros_distro: jazzy
