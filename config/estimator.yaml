# Battery state estimator (uav_prop_model.filters.fixed.BatteryEKF) settings, for the tools and
# benchmarks that build a filter without a node (EstimatorConfig.from_yaml). The estimator node
# takes the same keys as parameters (config/estimator_node.yaml); filters/settings.py explains them.
# Keys are flat numbers under `estimator:`. All keys are required; a missing or out-of-range key
# fails at load naming file, key, range.
# Generated from EstimatorConfig by python -m uav_prop_model.cli.params_files.
estimator:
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
