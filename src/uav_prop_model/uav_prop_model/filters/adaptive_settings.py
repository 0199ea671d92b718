"""Tuning of the adaptive battery EKF's augmented states (:mod:`.ekf_adaptive`).

:class:`AdaptiveConfig` declares each setting once (type, default, unit, allowed range,
meaning: :func:`~uav_prop_model.config.spec_field`); ``ADAPTIVE_SPECS`` is derived from it
and is what the estimator node declares its parameters from and ``bench.yaml`` /
``-p`` overrides are validated against.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..config import ParamSpec, config_from_values, spec_field, specs_of, validate_params

__all__ = ["ADAPTIVE_SPECS", "AdaptiveConfig"]


@dataclass(frozen=True)
class AdaptiveConfig:
    """Extra tuning of the augmented states (units in the names)."""

    initial_capacity_scale_sigma: float = spec_field(
        "-", 1e-4, 1.0, 0.05, "1-sigma of the initial k_c: the pack's usable capacity "
        "against the nameplate (fade) and the current sensor's scale error")
    initial_resistance_scale_sigma: float = spec_field(
        "-", 1e-4, 5.0, 1.0, "1-sigma of the initial k_r")
    initial_slow_resistance_scale_sigma: float = spec_field(
        "-", 1e-4, 5.0, 1.0, "1-sigma of the initial k_s, the slow RC pair's resistance "
        "scale (R_s x k_s, C_s unchanged: its time constant grows with it)")
    resistance_scales_prior_correlation: float = spec_field(
        "-", 0.0, 0.99, 0.8, "prior correlation of k_r and k_s: a pack's resistances tend to "
        "grow together (ageing, cold), not exactly")
    process_noise_capacity_scale_per_sqrt_s: float = spec_field(
        "1/sqrt(s)", 0.0, 0.1, 1.0e-6, "random-walk density of k_c")
    process_noise_resistance_rel_per_sqrt_s_at_1c: float = spec_field(
        "1/sqrt(s)", 0.0, 0.1, 0.006, "relative random-walk density of k_r at a 1C "
        "discharge; it scales with |I|/I_1C (the Joule heat warms the pack and moves its "
        "resistance: no drift at rest); k_s walks the same way")
    capacity_scale_min: float = spec_field("-", 0.05, 1.0, 0.5, "lower clip of k_c")
    capacity_scale_max: float = spec_field("-", 1.0, 5.0, 1.5, "upper clip of k_c")
    resistance_scale_min: float = spec_field("-", 0.05, 1.0, 0.3, "lower clip of k_r and k_s")
    resistance_scale_max: float = spec_field("-", 1.0, 20.0, 20.0, "upper clip of k_r and k_s")
    resistance_scale_mismatch_sigma: float = spec_field(
        "-", 1.0, 100.0, 5.0, "model mismatch when k_r is more than this many prior sigmas "
        "(initial_resistance_scale_sigma) from 1: the circuit's form (its RC time constants, "
        "the split of the resistance between them) no longer describes the pack; the voltage "
        "is down-weighted and the SOC it moved is held in the sigma")
    initial_voltage_bias_sigma_per_cell_v: float = spec_field(
        "V", 0.0, 0.5, 0.01, "1-sigma per cell of the voltage bias b_v (sensor calibration "
        "offset and OCV-curve error of the pack)")
    process_noise_voltage_bias_v_per_sqrt_s: float = spec_field(
        "V/sqrt(s)", 0.0, 0.1, 1.0e-4, "random-walk density of the voltage bias b_v")
    measurement_noise_window_s: float = spec_field(
        "s", 0.0, 3600.0, 60.0, "window of the voltage-noise estimate from the innovations; "
        "0 = the fixed measurement_noise_v")
    measurement_noise_max_v: float = spec_field(
        "V", 1e-4, 10.0, 0.3, "the learnt 1-sigma voltage noise stays below this")
    load_model_sigma_rel: float = spec_field(
        "-", 0.0, 10.0, 0.2, "1-sigma error of the circuit's load sag I x R_DC, relative "
        "(temperature, diffusion the circuit does not have); adds to the voltage noise under "
        "load")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any],
                     source: str = "<adaptive>") -> "AdaptiveConfig":
        return config_from_values(cls, validate_params(values, ADAPTIVE_SPECS, source), source)

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


ADAPTIVE_SPECS: dict[str, ParamSpec] = specs_of(AdaptiveConfig)
