"""The estimator node's parameters: one :class:`~uav_prop_model.params.Param` each (name,
default, range, unit, meaning, whether it may change at runtime).

The node declares them (``ros.params.declare_all``), ``cli.params_files`` writes
``config/estimator_node.yaml`` and ``docs/parameters.md`` from them, and the processor
validates a params file or a ``-p`` override against them. The filters' tuning comes from the
one declaration of each setting in ``filters.settings.EstimatorConfig`` and
``filters.adaptive_settings.AdaptiveConfig``, the pack from ``battery.pack_params.PACK_PARAMS``
(shared with the propulsion node and the battery simulator), the forecast's from
``forecast_hook.FORECAST_PARAMS``.
"""
from __future__ import annotations

import math

from ..battery.pack_params import PACK_PARAMS
from ..filters import ADAPTIVE_PARAMS, ESTIMATOR_PARAMS
from ..forecast.uncertainty import PACK_PRIOR_PARAMS
from ..params import Param
from .aircraft_terms import AIRCRAFT_TERMS_PARAMS
from .forecast_hook import FORECAST_PARAMS
from .model_trust import MODEL_TRUST_PARAMS

__all__ = ["NODE_NAME", "PARAMS"]

NODE_NAME = "estimator_node"
NAN = math.nan


PARAMS: dict[str, Param] = {
    "adapt_parameters": Param(True, "estimate the usable capacity, resistance and voltage "
                              "bias of the pack in flight, with the voltage noise learnt from "
                              "the innovations (filters.adaptive.AdaptiveBatteryEKF, 7 "
                              "states); false = the fixed-parameter BatteryEKF (docs/bench.md)"),
    "initial_soc": Param(NAN, "initial SOC; NaN = from the first voltage sample", "-",
                         0.0, 1.0, allow_nan=True),
    "current_source": Param("auto", "EKF input current: measured if finite else model (auto), "
                            "measured only, or the propulsion model's prediction only",
                            choices=("auto", "measured", "model")),
    "power_source": Param("auto", "battery power for the endurance prediction: the model's "
                          "prediction (+ the learnt unmodelled load) while fresh and trusted "
                          "else measured V*I (auto), model, measured",
                          choices=("auto", "model", "measured")),
    "power_filter_tau_s": Param(10.0, "low-pass time constant of the measured power", "s",
                                0.0, 3600.0, runtime_changeable=True),
    "output_period_s": Param(0.5, "EnduranceEstimate/BatteryState estimate period (sim time)",
                             "s", 0.01, 3600.0, runtime_changeable=True),
    "max_dt_s": Param(1.0, "largest EKF predict step (a longer input gap is predicted in "
                      "sub-steps with the last current, and flagged)", "s", 0.001, 60.0),
    "model_timeout_s": Param(1.0, "PropulsionState older than this is not used", "s",
                             0.01, 3600.0, runtime_changeable=True),
    "stale_timeout_s": Param(2.0, "no valid battery sample for this long -> STALE", "s",
                             0.01, 3600.0, runtime_changeable=True),
    "max_valid_soc_std": Param(0.05, "estimates with a larger SOC sigma are flagged not valid",
                               "-", 1e-4, 1.0, runtime_changeable=True),
    "soc_hold_rest_s": Param(30.0, "under a discharge current the SOC shown does not rise (the "
                             "lowest since the discharge began, the gap to the filter's in the "
                             "sigma); after this long at rest it is the filter's again",
                             "s", 0.0, 3600.0, runtime_changeable=True),
    "capacity_rel_std": PACK_PRIOR_PARAMS["capacity_rel_std"],
    "battery_file": Param("", "circuit parameter file of the characterised pack the nameplate "
                          "(pack_*) scales; empty = config/battery.yaml"),
    **PACK_PARAMS,
    "frame_id": Param("battery", "header.frame_id of the outputs"),
    # ---- hardening (docs/hardening.md)
    "battery_period_s": Param(0.1, "expected period of the measured BatteryState; silent for "
                              "more than 2x -> outputs invalid (STALE)", "s", 0.001, 60.0),
    "min_update_period_s": Param(0.1, "battery samples (by stamp) within 0.75 x this of the "
                                 "last filter step are averaged into one update "
                                 "(sample_window.py: a 1 kHz input is filtered like a 10 Hz "
                                 "one); 0 = every sample is an update", "s", 0.0, 10.0),
    "propulsion_period_s": Param(0.05, "expected period of PropulsionState; silent for more "
                                 "than 2x -> model current/power not used", "s", 0.001, 60.0),
    "loop_jump_s": Param(1.0, "a stamp this much older than the previous one is a time jump "
                         "back (bag loop, clock reset): the estimator resets", "s", 0.001, 1e6),
    "min_cell_voltage_v": Param(2.0, "battery voltage below cells x this is a sensor fault "
                                "(0 V = PX4 'no reading')", "V", 0.0, 5.0),
    "max_cell_voltage_v": Param(4.5, "battery voltage above cells x this is a sensor fault",
                                "V", 1.0, 10.0),
    "max_abs_current_a": Param(200.0, "|current| beyond this is a sensor fault (current then "
                               "from the model)", "A", 1.0, 10000.0),
    "endurance_power_tau_s": Param(30.0, "low-pass time constant of the level-flight and "
                                   "actual powers used for endurance (climb transients)", "s",
                                   0.0, 3600.0, runtime_changeable=True),
    "config_dir": Param("", "directory of aircraft/propeller/motor/esc/battery.yaml for the "
                        "level-flight power (the older form of an aircraft); empty = the "
                        "aircraft file's"),
    "state_file": Param("", "estimator state file (saved periodically and atomically, resumed "
                        "at start-up); empty = no persistence"),
    "state_max_age_s": Param(600.0, "a state file older than this (wall time) is ignored", "s",
                             0.0, 1e9),
    "state_save_period_s": Param(1.0, "save the state every this much (stamp time)", "s",
                                 0.01, 3600.0),
    # ---- sensor faults (fault_checks.py, docs/hardening.md "Sensor faults")
    "current_check": Param(True, "cross-check the measured current against the propulsion "
                           "model's predicted current/power, the voltage deciding, and the "
                           "voltage sag (stuck, sign flip); implausible -> model current, "
                           "flipped -> -I"),
    "current_check_abs_tol_a": Param(3.0, "measured vs model current tolerance, absolute "
                                     "part", "A", 0.1, 1000.0),
    "current_check_rel_tol": Param(0.5, "measured vs model current tolerance, relative to "
                                   "the model current", "-", 0.0, 10.0),
    "current_check_voltage_k": Param(2.0, "a current is declared implausible (or flipped) "
                                     "only when the filter's predicted voltage with it misses "
                                     "the measured voltage by this many sigma more than with "
                                     "the model's current (or -I): the voltage decides, not "
                                     "the model", "-", 0.0, 100.0),
    "current_check_window_s": Param(2.0, "a current fault is declared (and cleared) after its "
                                    "evidence persisted this long", "s", 0.0, 600.0),
    "swap_step_v_per_cell": Param(0.1, "a rested sample this far (per cell) from the filter's "
                                  "predicted voltage is another pack (swap / hot plug): "
                                  "re-initialised from the rest voltage", "V", 0.01, 5.0),
    "voltage_calibration_std_v": Param(0.02, "1-sigma calibration uncertainty of the voltage "
                                       "sensor; the published SOC sigma is at least "
                                       "this / dOCV/dSOC (an offset below the full-charge "
                                       "OCV is not observable)", "V", 0.0, 5.0),
    "stamp_clock_tolerance_s": Param(1.0, "header stamps differing from the node clock by "
                                     "more than this are reported (time diagnostic); stamps "
                                     "behind it (delivered late) in steady seconds, a 0.1 s "
                                     "wait being 1 s of a 10x sim clock", "s", 0.0, 1e9),
    "ocv_knee_soc_std": Param(0.04, "1-sigma uncertainty of where the OCV curve's knee lies "
                              "on a real pack (SOC); the published SOC sigma is at least "
                              "this at and below the configured curve's knee "
                              "(weak_pack_check.knee_soc_sigma)", "-", 0.0, 0.5),
    "weak_pack_capacity_std": Param(0.2, "relative 1-sigma of a weak pack's capacity: the "
                                    "adaptive filter's capacity-scale sigma is raised to "
                                    "this when one is found", "-", 0.0, 1.0),
    **MODEL_TRUST_PARAMS,  # the model's trust and the unmodelled load (model_trust.py)
    **AIRCRAFT_TERMS_PARAMS,
    **FORECAST_PARAMS,     # the forecast along the plan / learnt load (forecast_hook.py)
    **ESTIMATOR_PARAMS,
    **ADAPTIVE_PARAMS,
}
