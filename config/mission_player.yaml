# mission_player (uav_prop_model.ros.mission_player): mission YAML -> FlightCondition
# stream and /clock (the player runs on wall time; the other nodes use use_sim_time: true).
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.ros.params_files.
mission_player:
  ros__parameters:
    # mission to play: a name in config/missions (docile, dynamic) or a path to a mission YAML
    mission: "docile"
    # FlightCondition (and /clock) rate in simulation time [Hz]; allowed [0.1, 1000] Hz
    rate_hz: 20.0
    # simulation speed as a multiple of real time; 0 = as fast as the graph keeps up (bounded-lead lockstep) [x]; allowed [0, 10000] x
    speed: 0.0
    # mission time of the first tick [s]; allowed [0, 1e+06] s
    start_time_s: 0.0
    # stop at this mission time; NaN = mission end [s]; allowed [0, 1e+06] s or NaN
    end_time_s: .nan
    # speed 0: how far (sim time) the player may run ahead of the latest EstimatorState [s]; allowed [0, 60] s
    lockstep_max_lead_s: 0.5
    # speed 0: wall time without an ack after which the next tick goes out anyway [s]; allowed [0.01, 600] s
    lockstep_timeout_s: 2.0
    # start playing by itself (after waiting up to wait_for_subscribers_s for a FlightCondition subscriber)
    autostart: true
    # autostart: wall time to wait for a subscriber [s]; allowed [0, 600] s
    wait_for_subscribers_s: 5.0
    # header.frame_id of the FlightCondition messages
    frame_id: "base_link"
