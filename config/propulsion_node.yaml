# propulsion_node (uav_prop_model.ros.propulsion_node): flight condition -> PropulsionState
# (every component's operating point, predicted battery current and power).
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.
propulsion_node:
  ros__parameters:
    # input topics: one stamped FlightCondition, or airspeed/climb rate/altitude as separate std_msgs/Float64; allowed one of 'flight_condition', 'separate'
    input_mode: "flight_condition"
    # subscribe to the measured sensor_msgs/BatteryState and let the ESC see its voltage
    use_measured_battery: true
    # measured battery older than this is ignored (own circuit used) [s]; allowed [0.01, 3600] s (changeable at runtime)
    battery_timeout_s: 2.0
    # initial SOC of the node's own battery circuit [-]; allowed [0, 1]
    initial_soc: 1.0
    # largest own-circuit integration step (longer input gaps are clipped) [s]; allowed [0.001, 60] s
    max_step_s: 1.0
    # separate mode: climb rate/altitude older than this are treated as missing [s]; allowed [0.01, 3600] s (changeable at runtime)
    separate_timeout_s: 1.0
    # directory of aircraft/propeller/motor/esc/battery.yaml (the older form of an aircraft); empty = the aircraft file's
    config_dir: ""
    # aircraft file: a NAME in config/aircraft/ (e.g. paper_uav, generic_quad) or a PATH to a .yaml; its vehicle type, airframe, propeller, motor, ESC and pack nameplate (the pack_* parameters override the nameplate)
    aircraft: "paper_uav"
    # cells in series of the pack; 0 = detect from the first rest voltage (2.5-4.45 V/cell) in the estimator, the battery file's count elsewhere [-]; allowed [0, 24]
    pack_cells_series: 0
    # nameplate capacity of the pack; 0 = the battery file's [Ah]; allowed [0, 1000] Ah
    pack_capacity_ah: 0.0
    # cell chemistry: its open-circuit-voltage curve; allowed one of 'lipo', 'liion'
    pack_chemistry: "lipo"
    # DC resistance of the pack if known (all circuit resistances scaled to it); 0 = the paper's pack scaled to the nameplate, the estimator learns it in flight [ohm]; allowed [0, 10] ohm
    pack_resistance_ohm: 0.0
    # expected period of the flight condition; silent for more than 2x -> an invalid PropulsionState is published [s]; allowed [0.001, 60] s
    flight_period_s: 0.05
    # a stamp this much older than the previous one is a time jump back (bag loop): the own battery circuit resets [s]; allowed [0.001, 1e+06] s
    loop_jump_s: 1.0
    # plausible airspeed, lower limit (a fixed wing's; a multirotor or VTOL accepts 0) [m/s]; allowed [0, 100] m/s (changeable at runtime)
    min_airspeed_mps: 3.0
    # plausible airspeed, upper limit [m/s]; allowed [1, 150] m/s (changeable at runtime)
    max_airspeed_mps: 60.0
    # below this airspeed the aircraft is on the ground or water, not flying: no model power is published (the estimator uses the measured power); 0 = the aircraft's stall speed at ISA sea level (a multirotor or VTOL: 0, it hovers) [m/s]; allowed [0, 100] m/s
    min_model_airspeed_mps: 0.0
    # altitude changes faster than this between two samples are jumps (rejected) [m/s]; allowed [0.1, 1000] m/s (changeable at runtime)
    max_vertical_speed_mps: 50.0
