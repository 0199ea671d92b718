# mission_player (uav_prop_model.ros.mission_player_node): mission YAML -> FlightCondition
# stream and /clock (the player runs on wall time; the other nodes use use_sim_time: true).
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.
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
    # home (mission start) latitude for the plan's waypoints and the navigation [deg]; allowed [-90, 90] deg
    home_latitude_deg: 47.397742
    # home (mission start) longitude [deg]; allowed [-180, 180] deg
    home_longitude_deg: 8.545594
    # reserve SOC the plan must land with; NaN = the estimator's [-]; allowed [0, 0.9] or NaN
    plan_reserve_soc: .nan
    # NavigationState rate (missions with tracks) [Hz]; allowed [0.1, 100] Hz
    navigation_rate_hz: 2.0
