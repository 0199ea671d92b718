"""Tuning of the adaptive battery EKF's augmented states (:mod:`.adaptive`).

:class:`AdaptiveConfig` declares each setting once (type, default, unit, allowed range,
meaning: :func:`~uav_prop_model.params.setting`); ``ADAPTIVE_PARAMS`` is their table
and is what the estimator node declares its parameters from and ``bench.yaml`` /
``-p`` overrides are validated against.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..params import Param, dataclass_from_values, params_of, setting, validate_params

__all__ = ["ADAPTIVE_PARAMS", "AdaptiveConfig"]


@dataclass(frozen=True)
class AdaptiveConfig:
    """Extra tuning of the augmented states (units in the names)."""

    initial_capacity_scale_sigma: float = setting(
        0.15, "1-sigma of the initial k_c: the pack's usable capacity against the nameplate "
        "(fade: nameplates 10-30 % optimistic on aged packs, 30 % at 2 sigma) and the current "
        "sensor's scale error (percent-level)", "-", 1e-4, 1.0)
    initial_resistance_scale_sigma: float = setting(
        1.0, "1-sigma of the initial k_r", "-", 1e-4, 5.0)
    initial_slow_resistance_scale_sigma: float = setting(
        1.0, "1-sigma of the initial k_s, the slow RC pair's resistance scale (R_s x k_s, C_s "
        "unchanged: its time constant grows with it)", "-", 1e-4, 5.0)
    resistance_scales_prior_correlation: float = setting(
        0.8, "prior correlation of k_r and k_s: a pack's resistances tend to grow together "
        "(ageing, cold), not exactly", "-", 0.0, 0.99)
    process_noise_capacity_scale_per_sqrt_s: float = setting(
        1.0e-6, "random-walk density of k_c", "1/sqrt(s)", 0.0, 0.1)
    process_noise_resistance_rel_per_sqrt_s_at_1c: float = setting(
        0.006, "relative random-walk density of k_r at a 1C discharge; it scales with |I|/I_1C "
        "(the Joule heat warms the pack and moves its resistance: no drift at rest); k_s walks "
        "the same way", "1/sqrt(s)", 0.0, 0.1)
    capacity_scale_min: float = setting(0.5, "lower clip of k_c", "-", 0.05, 1.0)
    capacity_scale_max: float = setting(1.5, "upper clip of k_c", "-", 1.0, 5.0)
    resistance_scale_min: float = setting(0.3, "lower clip of k_r and k_s", "-", 0.05, 1.0)
    resistance_scale_max: float = setting(20.0, "upper clip of k_r and k_s", "-", 1.0, 20.0)
    resistance_scale_mismatch_sigma: float = setting(
        5.0, "model mismatch when k_r is more than this many prior sigmas "
        "(initial_resistance_scale_sigma) from 1: the circuit's form (its RC time constants, the "
        "split of the resistance between them) no longer describes the pack; the voltage is "
        "down-weighted and the SOC it moved is held in the sigma", "-", 1.0, 100.0)
    initial_voltage_bias_sigma_per_cell_v: float = setting(
        0.01, "1-sigma per cell of the voltage bias b_v (sensor calibration offset and OCV-curve "
        "error of the pack)", "V", 0.0, 0.5)
    process_noise_voltage_bias_v_per_sqrt_s: float = setting(
        1.0e-4, "random-walk density of the voltage bias b_v", "V/sqrt(s)", 0.0, 0.1)
    measurement_noise_window_s: float = setting(
        60.0, "window of the voltage-noise estimate from the innovations; 0 = the fixed "
        "measurement_noise_v", "s", 0.0, 3600.0)
    measurement_noise_max_v: float = setting(
        0.3, "the learnt 1-sigma voltage noise stays below this", "V", 1e-4, 10.0)
    load_model_sigma_rel: float = setting(
        0.2, "1-sigma error of the circuit's load sag I x R_DC, relative (temperature, diffusion "
        "the circuit does not have); adds to the voltage noise under load", "-", 0.0, 10.0)

    capacity_scale_plausible_rel: float = setting(
        0.15, "calibration check: a learnt k_c more than this from 1 (and the flight's data "
        "alone 3 sigmas from 1) contradicts the nameplate: below, an aged pack or a wrong "
        "label (named); above, more charge than the pack holds -- a current sensor reading "
        "high or a voltage offset or drift (named, and the voltage's calibration fault held "
        "in the SOC sigma)", "-",
        0.01, 1.0)
    drift_window_s: float = setting(
        60.0, "calibration check: window of the voltage-drift test (the SOC estimate against "
        "the charge drawn over it)", "s", 5.0, 3600.0)
    drift_min_drawn_soc: float = setting(
        0.005, "calibration check: the drift test needs at least this share of the capacity "
        "drawn over its window (a sustained load)", "-", 1e-4, 0.5)
    drift_max_fall_share: float = setting(
        0.25, "calibration check: a voltage drift when the SOC estimate fell by less than this "
        "share of the charge drawn over the window (the voltage rising, or not falling, under "
        "discharge: an apparent capacity above 1/share; after a loaded re-initialisation also "
        "a SOC the voltage keeps pulling against the charge count)", "-", 0.0, 1.0)
    drift_persist_s: float = setting(
        30.0, "calibration check: the drift test's condition must hold this long on end (a "
        "load step's transient moves the SOC estimate for seconds, a drift for as long as it "
        "lasts)", "s", 0.0, 3600.0)
    suspect_voltage_bias_walk_v_per_sqrt_s: float = setting(
        5.0e-3, "random-walk density of the voltage bias b_v once the calibration check suspects "
        "the voltage (an offset or drift): a suspect voltage may drift, so its slow changes go "
        "to the bias and the SOC follows the charge drawn (a 1 mV/s drift is tracked within a "
        "few seconds)", "V/sqrt(s)", 0.0, 1.0)
    calibration_fault_voltage_rel: float = setting(
        0.02, "1-sigma of the voltage calibration error held in the SOC sigma once the "
        "calibration check suspects the voltage (relative to the pack's nominal voltage: "
        "percent-level calibration errors)", "-", 0.0, 0.5)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any],
                     source: str = "<adaptive>") -> "AdaptiveConfig":
        return dataclass_from_values(cls, validate_params(values, ADAPTIVE_PARAMS, source),
                                     source)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


ADAPTIVE_PARAMS: dict[str, Param] = params_of(AdaptiveConfig)
