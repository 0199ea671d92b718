# propulsion_node (uav_prop_model.ros.propulsion): flight condition -> PropulsionState
# (every component's operating point, predicted battery current and power).
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
propulsion_node:
  ros__parameters:
    # input topics: one stamped FlightCondition, or airspeed/climb rate/altitude as separate std_msgs/Float64; allowed one of 'flight_condition', 'separate'
    input_mode: "flight_condition"
    # subscribe to the measured sensor_msgs/BatteryState and let the ESC see its voltage
    use_measured_battery: true
    # measured battery older than this is ignored (own circuit used) [s]; allowed [0.01, 3600] s
    battery_timeout_s: 2.0
    # initial SOC of the node's own battery circuit [-]; allowed [0, 1]
    initial_soc: 1.0
    # largest own-circuit integration step (longer input gaps are clipped) [s]; allowed [0.001, 60] s
    max_step_s: 1.0
    # separate mode: climb rate/altitude older than this are treated as missing [s]; allowed [0.01, 3600] s
    separate_timeout_s: 1.0
    # directory of aircraft/propeller/motor/esc/battery.yaml; empty = the package config (UAV_PROP_CONFIG_DIR)
    config_dir: ""
