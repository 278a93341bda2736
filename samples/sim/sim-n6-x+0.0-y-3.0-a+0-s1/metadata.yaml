rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 3990000000
  files:
  - duration:
      nanoseconds: 3990000000
    message_count: 1200
    path: sim-n6-x+0.0-y-3.0-a+0-s1.mcap
    starting_time:
      nanoseconds_since_epoch: 1528000060000000000
  message_count: 1200
  relative_file_paths:
  - sim-n6-x+0.0-y-3.0-a+0-s1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1528000060000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 400
    topic_metadata:
      name: /ft_sensor/wrench
      offered_qos_profiles: ''
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 400
    topic_metadata:
      name: /peg_pose
      offered_qos_profiles: ''
      serialization_format: cdr
      type: geometry_msgs/msg/PoseStamped
      type_description_hash: 
        RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
  - message_count: 400
    topic_metadata:
      name: /tf
      offered_qos_profiles: ''
      serialization_format: cdr
      type: tf2_msgs/msg/TFMessage
      type_description_hash: 
        RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
  version: 8
