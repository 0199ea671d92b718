# mavlink_bridge (uav_prop_model.ros.mavlink_bridge_node): a PX4/ArduPilot MAVLink link ->
# FlightCondition, BatteryState, NavigationState, MissionPlan; optionally the estimate back
# to the ground station (docs/autopilot.md). Not part of the simulated graph.
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.
mavlink_bridge:
  ros__parameters:
    # aircraft file: a NAME in config/aircraft/ (e.g. paper_uav, generic_quad) or a PATH to a .yaml; its vehicle type, airframe, propeller, motor, ESC and pack nameplate (the pack_* parameters override the nameplate)
    aircraft: "paper_uav"
    # pymavlink connection string: udpin:HOST:PORT (listen), udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, or a serial device such as /dev/ttyACM0 (with baud)
    connection: "udpin:0.0.0.0:14550"
    # serial baud rate (serial devices only) [baud]; allowed [1200, 4e+06] baud
    baud: 57600
    # MAVLink system id of the bridge; 0 = the autopilot's own (so ground stations show the sent battery on that vehicle) [-]; allowed [0, 255]
    source_system: 0
    # MAVLink component id of the bridge (191 = MAV_COMP_ID_ONBOARD_COMPUTER) [-]; allowed [1, 255]
    source_component: 191
    # system id of the autopilot to follow; 0 = the first autopilot heartbeat heard [-]; allowed [0, 255]
    target_system: 0
    # battery input: BATTERY_STATUS of battery_id, SYS_STATUS, or auto (BATTERY_STATUS, else SYS_STATUS); allowed one of 'auto', 'battery_status', 'sys_status'
    battery_source: "auto"
    # BATTERY_STATUS id of the propulsion pack [-]; allowed [0, 254]
    battery_id: 0
    # auto: no BATTERY_STATUS of battery_id for this long -> SYS_STATUS is used [s]; allowed [0.1, 60] s
    battery_timeout_s: 2.0
    # VFR_HUD.airspeed is already true airspeed (else it is taken as indicated and converted with the air density)
    airspeed_is_true: false
    # no autopilot heartbeat for this long -> link lost [s]; allowed [0.5, 60] s
    link_timeout_s: 3.0
    # after a read/write error the connection is reopened after this [s]; allowed [0.05, 60] s
    reopen_period_s: 1.0
    # ask the autopilot for the message rates below (MAV_CMD_SET_MESSAGE_INTERVAL)
    request_rates: true
    # requested VFR_HUD rate (set propulsion_node flight_period_s to 1/this) [Hz]; allowed [0.2, 100] Hz
    flight_rate_hz: 20.0
    # requested BATTERY_STATUS/SYS_STATUS rate (set estimator_node battery_period_s to 1/this) [Hz]; allowed [0.2, 100] Hz
    battery_rate_hz: 10.0
    # requested GLOBAL_POSITION_INT rate [Hz]; allowed [0.1, 50] Hz
    position_rate_hz: 5.0
    # mission download: resend a request unanswered for this long [s]; allowed [0.05, 30] s
    mission_timeout_s: 1.5
    # mission download: resends per request before giving up [-]; allowed [0, 100]
    mission_retries: 5
    # cruise airspeed of mission legs without a speed item; NaN = the autopilot's parameter (FW_AIRSPD_TRIM, AIRSPEED_CRUISE, ...) [m/s]; allowed [1, 100] m/s or NaN
    cruise_airspeed_mps: .nan
    # header.frame_id of the published BatteryState
    frame_id: "battery"
    # send the endurance estimate back to the ground station (BATTERY_STATUS + NAMED_VALUE_FLOAT)
    send_estimates: false
    # period of the estimates sent back [s]; allowed [0.1, 60] s
    send_period_s: 1.0
    # BATTERY_STATUS id of the estimate sent back (must differ from battery_id) [-]; allowed [0, 254]
    send_battery_id: 9
    # separate connection for the estimates sent back (e.g. udpout:192.168.1.10:14550); empty = over the autopilot link
    gcs_url: ""
