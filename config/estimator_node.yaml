# estimator_node (uav_prop_model.ros.estimator): battery EKF -> EnduranceEstimate,
# EstimatorState and a sensor_msgs/BatteryState estimate. The EKF tuning keys (from
# process_noise_soc_per_sqrt_s on) have the ranges of uav_prop_model.battery_ekf.ESTIMATOR_SPECS and
# the defaults of config/estimator.yaml; see that file for the longer explanation of each.
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
estimator_node:
  ros__parameters:
    # initial SOC; NaN = from the first voltage sample [-]; allowed [0, 1] or NaN
    initial_soc: .nan
    # EKF input current: measured if finite else model (auto), measured only, or the propulsion model's prediction only; allowed one of 'auto', 'measured', 'model'
    current_source: "auto"
    # battery power for the endurance prediction: the model's prediction while fresh else measured V*I (auto), model, measured; allowed one of 'auto', 'model', 'measured'
    power_source: "auto"
    # low-pass time constant of the measured power [s]; allowed [0, 3600] s
    power_filter_tau_s: 10.0
    # EnduranceEstimate/BatteryState estimate period (sim time) [s]; allowed [0.01, 3600] s
    output_period_s: 0.5
    # largest EKF predict step (longer gaps are clipped and flagged) [s]; allowed [0.001, 60] s
    max_dt_s: 1.0
    # PropulsionState older than this is not used [s]; allowed [0.01, 3600] s
    model_timeout_s: 1.0
    # no valid battery sample for this long -> STALE [s]; allowed [0.01, 3600] s
    stale_timeout_s: 2.0
    # estimates with a larger SOC sigma are flagged not valid [-]; allowed [0.0001, 1]
    max_valid_soc_std: 0.05
    # 1-sigma relative uncertainty of the usable capacity (ageing, temperature, pack-to-pack); widens the endurance bounds by -/+ bounds_k_sigma x this [-]; allowed [0, 0.5]
    capacity_rel_std: 0.03
    # circuit parameter file of the pack; empty = config/battery.yaml
    battery_file: ""
    # header.frame_id of the outputs
    frame_id: "battery"
    # SOC random-walk density [1/sqrt(s)]; allowed [0, 0.1] 1/sqrt(s)
    process_noise_soc_per_sqrt_s: 2.0e-05
    # Rcp||Ccp voltage random-walk density [V/sqrt(s)]; allowed [0, 1] V/sqrt(s)
    process_noise_vcp_v_per_sqrt_s: 0.001
    # Rs||Cs voltage random-walk density [V/sqrt(s)]; allowed [0, 1] V/sqrt(s)
    process_noise_vcs_v_per_sqrt_s: 0.002
    # 1-sigma current-sensor noise [A]; allowed [0, 100] A
    current_noise_a: 0.1
    # 1-sigma terminal-voltage noise [V]; allowed [1e-05, 10] V
    measurement_noise_v: 0.01
    # Mahalanobis gate on the voltage innovation [-]; allowed [1, 1e+06]
    gate_sigma: 5.0
    # forced accept after this many [-]; allowed [1, 1e+09]
    max_consecutive_rejections: 50
    # |I| below this is 'at rest' [A]; allowed [0, 100] A
    rest_current_threshold_a: 0.5
    # 1-sigma of the initial SOC [-]; allowed [0.0001, 2]
    initial_soc_sigma: 0.35
    # 1-sigma of the initial Rcp||Ccp voltage [V]; allowed [0, 10] V
    initial_vcp_sigma_v: 0.02
    # 1-sigma of the initial Rs||Cs voltage [V]; allowed [0, 10] V
    initial_vcs_sigma_v: 0.1
    # floor on the SOC 1-sigma [-]; allowed [0, 0.1]
    min_soc_sigma: 0.0001
    # SOC at which endurance/range are zero [-]; allowed [0, 0.9]
    reserve_soc: 0.2
    # k of the SOC -/+ k*sigma endurance bounds [-]; allowed [0, 10]
    bounds_k_sigma: 2.0
    # max linearisations per update (1: plain EKF) [-]; allowed [1, 20]
    update_iterations: 5
