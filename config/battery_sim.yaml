# battery_sim (uav_prop_model.ros.battery_sim_node): the simulated TRUE battery, driven by the
# predicted current of PropulsionState, publishing a noisy, quantised measured BatteryState on
# 'battery' and the noiseless truth on 'sim/battery_truth'. By default deliberately NOT the
# estimator's pack: usable charge -3 %, resistances +10 %.
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.
battery_sim:
  ros__parameters:
    # circuit parameter file (battery: section) the nameplate (pack_*) scales; empty = config/battery.yaml, the estimator's
    battery_file: ""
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
    # usable charge of the true pack relative to battery_file [-]; allowed [0.5, 1.5]
    capacity_scale: 0.97
    # all series resistances of the true pack relative to battery_file [-]; allowed [0.2, 5]
    resistance_scale: 1.1
    # true initial state of charge (rested pack) [-]; allowed [0, 1]
    initial_soc: 1.0
    # measurement rate in sim time [Hz]; allowed [0.1, 1000] Hz
    rate_hz: 10.0
    # Gaussian voltage noise, 1 sigma [V]; allowed [0, 5] V
    voltage_noise_std_v: 0.01
    # Gaussian current noise, 1 sigma [A]; allowed [0, 50] A
    current_noise_std_a: 0.1
    # voltage ADC resolution (0 = none) [V]; allowed [0, 1] V
    voltage_quantum_v: 0.01
    # current ADC resolution (0 = none) [A]; allowed [0, 10] A
    current_quantum_a: 0.02
    # publish the measured current (false: NaN, as a voltage-only monitor)
    publish_current: true
    # noise generator seed [-]; allowed [0, 2.14748e+09]
    seed: 42
    # largest integration step (longer input gaps are clipped) [s]; allowed [0.001, 60] s
    max_step_s: 1.0
    # an input gap longer than this restarts the sample grid at the new stamp (no flood of back-filled samples) [s]; allowed [0.01, 3600] s
    max_gap_s: 5.0
    # |current| taken from PropulsionState is clipped to this [A]; allowed [1, 10000] A
    max_current_a: 200.0
    # header.frame_id of the BatteryState messages
    frame_id: "battery"
