rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    uav_prop.generator: uav_prop_model.ros.make_bags
    uav_prop.mission: docile
    uav_prop.seed: '7'
  duration:
    nanoseconds: 3000003370838
  files:
  - duration:
      nanoseconds: 3000003370838
    message_count: 93003
    path: docile.mcap
    starting_time:
      nanoseconds_since_epoch: 1717236000000000000
  message_count: 93003
  relative_file_paths:
  - docile.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1717236000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 60001
    topic_metadata:
      name: /uav_prop/flight_condition
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: uav_prop_msgs/msg/FlightCondition
      type_description_hash: 
        RIHS01_e8d4347c6ab407f897c588b24b47bf7d0e59e5b7ea0bda8c1755b265193a8ba5
  - message_count: 30001
    topic_metadata:
      name: /mavros/battery
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/BatteryState
      type_description_hash: 
        RIHS01_4bee5dfce981c98faa6828b868307a0a73f992ed0789f374ee96c8f840e69741
  - message_count: 3001
    topic_metadata:
      name: /sim/battery_truth
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: sensor_msgs/msg/BatteryState
      type_description_hash: 
        RIHS01_4bee5dfce981c98faa6828b868307a0a73f992ed0789f374ee96c8f840e69741
  version: 9
