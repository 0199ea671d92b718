# Estimator benchmark settings (python -m uav_prop_model.bench; docs/bench.md).
# NOT tuned on the test scenarios: the uav_prop EKF uses config/estimator.yaml as is; the
# extra settings below were fixed a priori and only checked (no divergence, k_c, k_r stay
# near 1) on ONE scenario, docile_nominal, then held fixed for all others.
bench:
  tuning_scenario: docile_nominal   # the one scenario the settings were checked on
  eval_period_s: 10.0               # [s] endurance evaluated every 10 s ...
  eval_start_s: 300.0               # [s] ... from 5 min ...
  min_true_remaining_s: 60.0        # [s] ... while >= 60 s remain (relative error ill-conditioned near 0)
  soc_rmse_start_s: 120.0           # [s] SOC / voltage RMSE from 120 s on

# uav_prop_ekf_adaptive (filters.adaptive.AdaptiveBatteryEKF): the node's own defaults
# (filters.adaptive_settings.AdaptiveConfig, the one place they are declared), no bench-only copy.

# progpy_ukf: ProgPy UnscentedKalmanFilter on BatteryCircuit configured for the pack. Its noise
# densities and initial SOC sigma are estimator.yaml's (not repeated here), converted to
# ProgPy's per-predict-step Q.
progpy_ukf:
  rate_hz: 1.0                      # [Hz] update rate (mean current of the last 10 samples)
  predict_dt_s: 0.5                 # [s] Euler step of ProgPy's model inside the UKF predict
  fast_tau_s: 1.0                   # [s] time constant given to the fast pair that carries R_i
