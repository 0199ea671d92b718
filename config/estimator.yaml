# Battery state estimator (uav_prop_model.filters.fixed.BatteryEKF) parameters.
#
# An extended Kalman filter on the equivalent circuit of battery.yaml:
#   state       x = [q_b, q_cp, q_cs]  (coulombs: charge on Cb, Ccp, Cs)
#   input       battery current I [A], positive discharging (measured)
#   measurement terminal voltage V_t [V]
# Keys are flat numbers under `estimator:` (a ROS node may add its own sections beside it).
# All keys are required; a missing or out-of-range key fails at load naming file, key, range.
# YAML note: write exponents with a sign (1.0e-6 or 1.0e+3); PyYAML reads 1e3 as a string.
estimator:
  # ---- Process noise (random walk added every predict, scaled by dt) -------------------
  # Q = diag((s_soc*C_max)^2, (s_vcp*C_cp)^2, (s_vcs*C_s)^2) * dt  +  s_i^2 * G G^T
  # where G = d(step)/dI. Larger values: the filter trusts the model less and follows the
  # voltage more (faster, noisier). Units per sqrt(second).
  process_noise_soc_per_sqrt_s: 2.0e-5    # [1/sqrt(s)] SOC drift (capacity/coulomb-count error)
  process_noise_vcp_v_per_sqrt_s: 1.0e-3  # [V/sqrt(s)] drift of the Rcp||Ccp voltage
  process_noise_vcs_v_per_sqrt_s: 2.0e-3  # [V/sqrt(s)] drift of the Rs||Cs voltage (absorbs R error)
  current_noise_a: 0.1                    # [A] 1-sigma current-sensor noise (enters Q via G, and R via Ri)

  # ---- Measurement noise ---------------------------------------------------------------
  # R = measurement_noise_v^2 + (R_i * current_noise_a)^2
  measurement_noise_v: 0.01               # [V] 1-sigma terminal-voltage noise

  # ---- Innovation gating ---------------------------------------------------------------
  # A voltage sample is rejected when |nu|/sqrt(S) > gate_sigma (nu: innovation, S: its
  # predicted variance). 5 sigma is ~1 false rejection in 1.7 million for Gaussian noise.
  gate_sigma: 5.0                         # [-] Mahalanobis gate on the voltage innovation
  # After this many consecutive rejections the next sample is accepted anyway so that a
  # filter that has become overconfident cannot lock itself out of all measurements.
  max_consecutive_rejections: 50          # [-] samples (5 s at 10 Hz)

  # ---- Update linearisation ---------------------------------------------------------------
  # 1 = plain EKF. >1 = iterated EKF: the voltage model is re-linearised at the updated
  # state (Gauss-Newton) up to this many times; needed for large initial SOC errors because
  # the OCV curve bends (a plain EKF overshoots a 30-point error to SOC > 1). Costs ~2 us
  # per extra linearisation; converged updates stop after 2.
  update_iterations: 5                    # [-] max linearisations per update

  # ---- Initialisation --------------------------------------------------------------------
  # On the first sample: if |I| < rest_current_threshold_a, SOC = OCV^-1(V) (rested pack);
  # otherwise (or if no rest) the voltage is corrected by I*(Ri+Rs+Rcp) first. A SOC given
  # to the filter explicitly overrides both.
  rest_current_threshold_a: 0.5           # [A] |I| below this counts as "at rest"
  initial_soc_sigma: 0.35                 # [-] 1-sigma of the initial SOC (covers a 30-point error)
  initial_vcp_sigma_v: 0.02               # [V] 1-sigma of the initial Rcp||Ccp voltage
  initial_vcs_sigma_v: 0.1                # [V] 1-sigma of the initial Rs||Cs voltage
  # Covariance hygiene after every update: P <- (P + P^T)/2, diagonal floored at
  # (min_soc_sigma*C_max)^2 for q_b (and 1e-12 C^2 for the RC charges).
  min_soc_sigma: 1.0e-4                   # [-] floor on the SOC 1-sigma

  # ---- Consistency monitor (model mismatch) ----------------------------------------------
  # Running mean (time constant nis_window_s) of the voltage NIS = nu^2/S, expected ~1 (about
  # 0.25 here: measurement_noise_v is conservative against a 5 mV sensor). Above
  # nis_mismatch_threshold the model does not fit the pack: status DEGRADED "model mismatch",
  # a floor on the SOC sigma grows by e every mismatch_inflation_tau_s (up to
  # mismatch_max_soc_sigma) and R is scaled by the mean NIS, so sigma grows instead of a
  # confident wrong SOC. Cleared below half the threshold; then the floor decays with
  # mismatch_decay_tau_s. Fixed a priori (checked on docile_nominal only).
  # BatteryEKF (filters/consider.py) also, while flagged: scales its consider sigmas (below)
  # by lambda, growing e-fold every mismatch_inflation_tau_s (the NIS includes their
  # variance, so lambda stops where the innovations are explained), and sums the SOC the
  # voltage updates moved (the voltage of a pack the model does not describe cannot be told
  # from a SOC change): that amount is held in its sigma; both decay with mismatch_decay_tau_s
  # once the model fits again.
  nis_window_s: 30.0                      # [s]
  nis_mismatch_threshold: 8.0             # [-]
  mismatch_inflation_tau_s: 10.0          # [s]
  mismatch_max_soc_sigma: 0.5             # [-]
  mismatch_decay_tau_s: 3600.0            # [s] (~ one flight: a pack seen not to fit stays suspect; 30 s broke the fixed filter's honesty on progpy_raw)

  # ---- Pack parameters the fixed filter does not estimate (Schmidt consider terms) --------
  # BatteryEKF (adapt_parameters: false) takes the resistance and capacity of battery.yaml as
  # given but carries their uncertainty in its covariance (filters/consider.py): a resistance
  # error dR under load I moves the voltage-implied SOC by about I dR / (dOCV/dSOC), a capacity
  # error dC the coulomb count by (charge drawn) dC / C^2; the published SOC sigma covers both
  # and the gain weighs the voltage under load accordingly. A priori values for a real pack
  # of the nameplate (not fitted to any scenario): the DC resistance of a LiPo varies by tens
  # of % with temperature (about 2x between 0 and 25 degC), pack-to-pack and ageing; the usable
  # capacity by ~10 % (ageing, temperature). 0 for both: the plain EKF.
  consider_resistance_rel_std: 0.3        # [-] 1-sigma of k_r - 1 (R_i, R_s, R_cp x k_r)
  consider_capacity_rel_std: 0.1          # [-] 1-sigma of k_c - 1 (usable capacity x k_c)

  # ---- Endurance -----------------------------------------------------------------------
  reserve_soc: 0.2                        # [-] endurance/range are zero at this SOC (paper: 20 %)
  # endurance_bounds(): forward simulations from SOC -/+ k*sigma_SOC give the lower/upper
  # bound (k = 2: ~95 % for a Gaussian SOC error; load and model uncertainty not included).
  bounds_k_sigma: 2.0                     # [-] k
