# estimator_node (uav_prop_model.ros.estimator_node): battery EKF -> EnduranceEstimate,
# EstimatorState and a sensor_msgs/BatteryState estimate. The EKF tuning keys are the filters' settings
# (uav_prop_model.filters.settings, adaptive_settings; explained in filters/settings.py).
#
# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args --params-file <this>
# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values outside the
# range stop the node at start-up with the node name, key and range.
# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.
estimator_node:
  ros__parameters:
    # estimate the usable capacity, resistance and voltage bias of the pack in flight, with the voltage noise learnt from the innovations (filters.adaptive.AdaptiveBatteryEKF, 7 states); false = the fixed-parameter BatteryEKF (docs/bench.md)
    adapt_parameters: true
    # initial SOC; NaN = from the first voltage sample [-]; allowed [0, 1] or NaN
    initial_soc: .nan
    # EKF input current: measured if finite else model (auto), measured only, or the propulsion model's prediction only; allowed one of 'auto', 'measured', 'model'
    current_source: "auto"
    # battery power for the endurance prediction: the model's prediction (+ the learnt unmodelled load) while fresh and trusted else measured V*I (auto), model, measured; allowed one of 'auto', 'model', 'measured'
    power_source: "auto"
    # low-pass time constant of the measured power [s]; allowed [0, 3600] s (changeable at runtime)
    power_filter_tau_s: 10.0
    # EnduranceEstimate/BatteryState estimate period (sim time) [s]; allowed [0.01, 3600] s (changeable at runtime)
    output_period_s: 0.5
    # largest EKF predict step (a longer input gap is predicted in sub-steps with the last current, and flagged) [s]; allowed [0.001, 60] s
    max_dt_s: 1.0
    # PropulsionState older than this is not used [s]; allowed [0.01, 3600] s (changeable at runtime)
    model_timeout_s: 1.0
    # no valid battery sample for this long -> STALE [s]; allowed [0.01, 3600] s (changeable at runtime)
    stale_timeout_s: 2.0
    # estimates with a larger SOC sigma are flagged not valid [-]; allowed [0.0001, 1] (changeable at runtime)
    max_valid_soc_std: 0.05
    # under a discharge current the SOC shown does not rise (the lowest since the discharge began, the gap to the filter's in the sigma); after this long at rest it is the filter's again [s]; allowed [0, 3600] s (changeable at runtime)
    soc_hold_rest_s: 30.0
    # 1-sigma relative uncertainty of the usable capacity (ageing, temperature, pack-to-pack) for a filter that carries none (adapt_parameters false and no consider terms); the adaptive filter's own k_c sigma or the consider prior is used otherwise. Widens the present-power endurance bounds by -/+ bounds_k_sigma x the capacity sigma [-]; allowed [0, 0.5] (changeable at runtime)
    capacity_rel_std: 0.03
    # circuit parameter file of the characterised pack the nameplate (pack_*) scales; empty = config/battery.yaml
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
    # header.frame_id of the outputs
    frame_id: "battery"
    # expected period of the measured BatteryState; silent for more than 2x -> outputs invalid (STALE) [s]; allowed [0.001, 60] s
    battery_period_s: 0.1
    # battery samples (by stamp) within 0.75 x this of the last filter step are averaged into one update (sample_window.py: a 1 kHz input is filtered like a 10 Hz one); 0 = every sample is an update [s]; allowed [0, 10] s
    min_update_period_s: 0.1
    # expected period of PropulsionState; silent for more than 2x -> model current/power not used [s]; allowed [0.001, 60] s
    propulsion_period_s: 0.05
    # a stamp this much older than the previous one is a time jump back (bag loop, clock reset): the estimator resets [s]; allowed [0.001, 1e+06] s
    loop_jump_s: 1.0
    # battery voltage below cells x this is a sensor fault (0 V = PX4 'no reading') [V]; allowed [0, 5] V
    min_cell_voltage_v: 2.0
    # battery voltage above cells x this is a sensor fault [V]; allowed [1, 10] V
    max_cell_voltage_v: 4.5
    # |current| beyond this is a sensor fault (current then from the model) [A]; allowed [1, 10000] A
    max_abs_current_a: 200.0
    # low-pass time constant of the level-flight and actual powers used for endurance (climb transients) [s]; allowed [0, 3600] s (changeable at runtime)
    endurance_power_tau_s: 30.0
    # directory of aircraft/propeller/motor/esc/battery.yaml for the level-flight power (the older form of an aircraft); empty = the aircraft file's
    config_dir: ""
    # estimator state file (saved periodically and atomically, resumed at start-up); empty = no persistence
    state_file: ""
    # a state file older than this (wall time) is ignored [s]; allowed [0, 1e+09] s
    state_max_age_s: 600.0
    # save the state every this much (stamp time) [s]; allowed [0.01, 3600] s
    state_save_period_s: 1.0
    # cross-check the measured current against the propulsion model's predicted current/power, the voltage deciding, and the voltage sag (stuck, sign flip); implausible -> model current, flipped -> -I
    current_check: true
    # measured vs model current tolerance, absolute part [A]; allowed [0.1, 1000] A
    current_check_abs_tol_a: 3.0
    # measured vs model current tolerance, relative to the model current [-]; allowed [0, 10]
    current_check_rel_tol: 0.5
    # a current is declared implausible (or flipped) only when the filter's predicted voltage with it misses the measured voltage by this many sigma more than with the model's current (or -I): the voltage decides, not the model [-]; allowed [0, 100]
    current_check_voltage_k: 2.0
    # a current fault is declared (and cleared) after its evidence persisted this long [s]; allowed [0, 600] s
    current_check_window_s: 2.0
    # a rested sample this far (per cell) from the filter's predicted voltage is another pack (swap / hot plug): re-initialised from the rest voltage [V]; allowed [0.01, 5] V
    swap_step_v_per_cell: 0.1
    # 1-sigma calibration uncertainty of the voltage sensor; the published SOC sigma is at least this / dOCV/dSOC (an offset below the full-charge OCV is not observable) [V]; allowed [0, 5] V
    voltage_calibration_std_v: 0.02
    # header stamps differing from the node clock by more than this are reported (time diagnostic); stamps behind it (delivered late) in steady seconds, a 0.1 s wait being 1 s of a 10x sim clock [s]; allowed [0, 1e+09] s
    stamp_clock_tolerance_s: 1.0
    # 1-sigma uncertainty of where the OCV curve's knee lies on a real pack (SOC); the published SOC sigma is at least this at and below the configured curve's knee (weak_pack_check.knee_soc_sigma) [-]; allowed [0, 0.5]
    ocv_knee_soc_std: 0.04
    # relative 1-sigma of a weak pack's capacity: the adaptive filter's capacity-scale sigma is raised to this when one is found [-]; allowed [0, 1]
    weak_pack_capacity_std: 0.2
    # the propulsion model's stated 1-sigma battery-power (and current) uncertainty, relative part (model_trust.py: the trust test; the SOC sigma of a model current); 0 = the aircraft file's power_rel_std [-]; allowed [0, 10]
    model_power_rel_std: 0.0
    # the propulsion model's stated 1-sigma battery-power uncertainty, absolute part [W]; allowed [0.01, 100000] W
    model_power_abs_std_w: 5.0
    # the model is trusted after its error stayed within its stated sigma for this long (lost beyond 2 sigma) [s]; allowed [0, 3600] s
    model_trust_earn_s: 30.0
    # averaging time of the model's RMS error (the trust statistic) [s]; allowed [0.1, 3600] s
    model_trust_tau_s: 10.0
    # random walk of the unmodelled load (measured - model power) the estimator learns [W/sqrt(s)]; allowed [0, 1000] W/sqrt(s)
    unmodelled_load_walk_w: 0.5
    # per-sample 1-sigma noise of measured - model power (V x I noise, the model's fast errors) [W]; allowed [0.01, 100000] W
    unmodelled_load_noise_w: 10.0
    # in-flight refinement of the aircraft's power terms: one update per this much of stamps (0 = off) [s]; allowed [0, 3600] s
    aircraft_terms_period_s: 1.0
    # PlanForecast period (sim time); the endurance message uses the latest forecast in between [s]; allowed [0.05, 3600] s
    forecast_period_s: 1.0
    # integration step of the forecast along the plan [s]; allowed [0.5, 60] s
    forecast_dt_s: 5.0
    # integration step after the plan (and without a plan), where one flight condition is held until the reserve; a step that would pass the reserve or the cut-off is redone at forecast_dt_s, which locates it [s]; allowed [0.5, 600] s
    forecast_held_dt_s: 30.0
    # nominal coverage of the forecast bounds (central interval) [-]; allowed [0.5, 0.999]
    forecast_coverage: 0.9
    # load forecast without a plan (chosen on the bench, docs/bench.md): the higher of the mean since take-off and the 30 s low-passed draw (higher), mean since take-off, the last window_s, mean level-flight power + measured-minus-model bias (level), or the low-passed draw (recent); allowed one of 'since_takeoff', 'window', 'level', 'recent', 'higher'
    no_plan_forecast: "higher"
    # flight time before the learnt load replaces the present power [s]; allowed [0, 3600] s
    load_learn_s: 120.0
    # time constant of the measured-minus-model power bias (an unmodelled payload shows within ~3x this) [s]; allowed [0.1, 600] s
    load_bias_tau_s: 20.0
    # 1-sigma of each wind component when the navigation gives none (way-home bounds) [m/s]; allowed [0, 50] m/s
    wind_std_mps: 1.0
    # airspeed of a plan leg that gives none [m/s]; allowed [1, 150] m/s
    cruise_airspeed_mps: 14.0
    # home when the navigation gives none [deg]; allowed [-90, 90] deg or NaN
    home_latitude_deg: .nan
    # home when the navigation gives none [deg]; allowed [-180, 180] deg or NaN
    home_longitude_deg: .nan
    # 1-sigma relative pack resistance uncertainty of the fixed filter (forecast bounds) [-]; allowed [0, 2]
    resistance_rel_std: 0.1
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
    # Mahalanobis gate on the voltage innovation [-]; allowed [1, 1e+06] (changeable at runtime)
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
    # SOC at which endurance/range are zero [-]; allowed [0, 0.9] (changeable at runtime)
    reserve_soc: 0.2
    # k of the SOC -/+ k*sigma endurance bounds [-]; allowed [0, 10] (changeable at runtime)
    bounds_k_sigma: 2.0
    # max linearisations per update (1: plain EKF) [-]; allowed [1, 20]
    update_iterations: 5
    # time constant of the running mean of the NIS [s]; allowed [0.1, 3600] s
    nis_window_s: 30.0
    # running-mean NIS above this: the model does not fit (covariance inflated, flagged) [-]; allowed [1, 1e+06]
    nis_mismatch_threshold: 8.0
    # e-folding time of the covariance inflation while the model does not fit [s]; allowed [0.1, 1e+06] s
    mismatch_inflation_tau_s: 10.0
    # the inflation stops at this SOC sigma [-]; allowed [0, 1]
    mismatch_max_soc_sigma: 0.5
    # e-folding time of the SOC-sigma floor's decay once the model fits again [s]; allowed [0.1, 1e+06] s
    mismatch_decay_tau_s: 3600.0
    # fixed filter: 1-sigma relative error of the configured pack resistance, a consider parameter (in sigma, not estimated) [-]; allowed [0, 5]
    consider_resistance_rel_std: 0.3
    # fixed filter: 1-sigma relative error of the configured usable capacity, a consider parameter (in sigma, not estimated) [-]; allowed [0, 1]
    consider_capacity_rel_std: 0.1
    # 1-sigma of the initial k_c: the pack's usable capacity against the nameplate (fade: nameplates 10-30 % optimistic on aged packs, 30 % at 2 sigma) and the current sensor's scale error (percent-level) [-]; allowed [0.0001, 1]
    initial_capacity_scale_sigma: 0.15
    # 1-sigma of the initial k_r [-]; allowed [0.0001, 5]
    initial_resistance_scale_sigma: 1.0
    # 1-sigma of the initial k_s, the slow RC pair's resistance scale (R_s x k_s, C_s unchanged: its time constant grows with it) [-]; allowed [0.0001, 5]
    initial_slow_resistance_scale_sigma: 1.0
    # prior correlation of k_r and k_s: a pack's resistances tend to grow together (ageing, cold), not exactly [-]; allowed [0, 0.99]
    resistance_scales_prior_correlation: 0.8
    # random-walk density of k_c [1/sqrt(s)]; allowed [0, 0.1] 1/sqrt(s)
    process_noise_capacity_scale_per_sqrt_s: 1.0e-06
    # relative random-walk density of k_r at a 1C discharge; it scales with |I|/I_1C (the Joule heat warms the pack and moves its resistance: no drift at rest); k_s walks the same way [1/sqrt(s)]; allowed [0, 0.1] 1/sqrt(s)
    process_noise_resistance_rel_per_sqrt_s_at_1c: 0.006
    # lower clip of k_c [-]; allowed [0.05, 1]
    capacity_scale_min: 0.5
    # upper clip of k_c [-]; allowed [1, 5]
    capacity_scale_max: 1.5
    # lower clip of k_r and k_s [-]; allowed [0.05, 1]
    resistance_scale_min: 0.3
    # upper clip of k_r and k_s [-]; allowed [1, 20]
    resistance_scale_max: 20.0
    # model mismatch when k_r is more than this many prior sigmas (initial_resistance_scale_sigma) from 1: the circuit's form (its RC time constants, the split of the resistance between them) no longer describes the pack; the voltage is down-weighted and the SOC it moved is held in the sigma [-]; allowed [1, 100]
    resistance_scale_mismatch_sigma: 5.0
    # 1-sigma per cell of the voltage bias b_v (sensor calibration offset and OCV-curve error of the pack) [V]; allowed [0, 0.5] V
    initial_voltage_bias_sigma_per_cell_v: 0.01
    # random-walk density of the voltage bias b_v [V/sqrt(s)]; allowed [0, 0.1] V/sqrt(s)
    process_noise_voltage_bias_v_per_sqrt_s: 0.0001
    # window of the voltage-noise estimate from the innovations; 0 = the fixed measurement_noise_v [s]; allowed [0, 3600] s
    measurement_noise_window_s: 60.0
    # the learnt 1-sigma voltage noise stays below this [V]; allowed [0.0001, 10] V
    measurement_noise_max_v: 0.3
    # 1-sigma error of the circuit's load sag I x R_DC, relative (temperature, diffusion the circuit does not have); adds to the voltage noise under load [-]; allowed [0, 10]
    load_model_sigma_rel: 0.2
    # calibration check: a learnt k_c more than this from 1 (and the flight's data alone 3 sigmas from 1) contradicts the nameplate: below, an aged pack or a wrong label (named); above, more charge than the pack holds -- a current sensor reading high or a voltage offset or drift (named, and the voltage's calibration fault held in the SOC sigma) [-]; allowed [0.01, 1]
    capacity_scale_plausible_rel: 0.15
    # calibration check: window of the voltage-drift test (the SOC estimate against the charge drawn over it) [s]; allowed [5, 3600] s
    drift_window_s: 60.0
    # calibration check: the drift test needs at least this share of the capacity drawn over its window (a sustained load) [-]; allowed [0.0001, 0.5]
    drift_min_drawn_soc: 0.005
    # calibration check: a voltage drift when the SOC estimate fell by less than this share of the charge drawn over the window (the voltage rising, or not falling, under discharge: an apparent capacity above 1/share; after a loaded re-initialisation also a SOC the voltage keeps pulling against the charge count) [-]; allowed [0, 1]
    drift_max_fall_share: 0.25
    # calibration check: the drift test's condition must hold this long on end (a load step's transient moves the SOC estimate for seconds, a drift for as long as it lasts) [s]; allowed [0, 3600] s
    drift_persist_s: 30.0
    # random-walk density of the voltage bias b_v once the calibration check suspects the voltage (an offset or drift): a suspect voltage may drift, so its slow changes go to the bias and the SOC follows the charge drawn (a 1 mV/s drift is tracked within a few seconds) [V/sqrt(s)]; allowed [0, 1] V/sqrt(s)
    suspect_voltage_bias_walk_v_per_sqrt_s: 0.005
    # 1-sigma of the voltage calibration error held in the SOC sigma once the calibration check suspects the voltage (relative to the pack's nominal voltage: percent-level calibration errors) [-]; allowed [0, 0.5]
    calibration_fault_voltage_rel: 0.02
