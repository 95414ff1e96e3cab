rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 17015166377
  starting_time:
    nanoseconds_since_epoch: 1797345675857513797
  message_count: 6867
  topics_with_message_count:
  - topic_metadata:
      name: /force_plate/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 3200
  - topic_metadata:
      name: /stance/window
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 11
  - topic_metadata:
      name: /stance/modes
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 9
  - topic_metadata:
      name: /model/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 1781
  - topic_metadata:
      name: /lpm/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 1781
  - topic_metadata:
      name: /lpm/comparison
      type: std_msgs/msg/Float64MultiArray
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 9
  - topic_metadata:
      name: /diagnostics
      type: diagnostic_msgs/msg/DiagnosticArray
      serialization_format: cdr
      offered_qos_profiles: ''
      type_description_hash: ''
    message_count: 76
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - sample_treadmill_3s_0.mcap
  files:
  - path: sample_treadmill_3s_0.mcap
    starting_time:
      nanoseconds_since_epoch: 1797345675857513797
    duration:
      nanoseconds: 17015166377
    message_count: 6867
  custom_data: {}
  ros_distro: jazzy
