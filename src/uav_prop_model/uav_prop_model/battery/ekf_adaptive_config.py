"""Tuning of the adaptive battery EKF's augmented states (:mod:`.battery_ekf_adaptive`).

``ADAPTIVE_SPECS`` is the one place the settings are declared (unit, range, description,
default); :class:`AdaptiveConfig` holds them. The ROS estimator node declares its parameters
from these specs.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from ..config import ParamSpec, read_yaml, validate_params

__all__ = ["ADAPTIVE_SPECS", "AdaptiveConfig"]


ADAPTIVE_SPECS: dict[str, ParamSpec] = {
    "initial_capacity_scale_sigma": ParamSpec("-", 1e-4, 1.0, "1-sigma of the initial k_c: "
                                                 "the pack's usable capacity against the "
                                                 "nameplate (fade) and the current sensor's "
                                                 "scale error", default=0.05),
    "initial_resistance_scale_sigma": ParamSpec("-", 1e-4, 5.0, "1-sigma of the initial k_r", default=1.0),
    "process_noise_capacity_scale_per_sqrt_s": ParamSpec("1/sqrt(s)", 0.0, 0.1,
                                                         "random-walk density of k_c", default=1.0e-6),
    "process_noise_resistance_rel_per_sqrt_s_at_1c": ParamSpec(
        "1/sqrt(s)", 0.0, 0.1, "relative random-walk density of k_r at a 1C discharge; it scales "
        "with |I|/I_1C (the Joule heat warms the pack and moves its resistance: no drift at rest)",
        default=0.006),
    "capacity_scale_min": ParamSpec("-", 0.05, 1.0, "lower clip of k_c", default=0.5),
    "capacity_scale_max": ParamSpec("-", 1.0, 5.0, "upper clip of k_c", default=1.5),
    "resistance_scale_min": ParamSpec("-", 0.05, 1.0, "lower clip of k_r", default=0.3),
    "resistance_scale_max": ParamSpec("-", 1.0, 20.0, "upper clip of k_r", default=20.0),
    "initial_voltage_bias_sigma_per_cell_v": ParamSpec(
        "V", 0.0, 0.5, "1-sigma per cell of the voltage bias b_v (sensor calibration offset and "
        "OCV-curve error of the pack)", default=0.01),
    "process_noise_voltage_bias_v_per_sqrt_s": ParamSpec(
        "V/sqrt(s)", 0.0, 0.1, "random-walk density of the voltage bias b_v", default=1.0e-4),
    "measurement_noise_window_s": ParamSpec(
        "s", 0.0, 3600.0, "window of the voltage-noise estimate from the innovations; 0 = the "
        "fixed measurement_noise_v", default=60.0),
    "measurement_noise_max_v": ParamSpec(
        "V", 1e-4, 10.0, "the learnt 1-sigma voltage noise stays below this", default=0.3),
    "load_model_sigma_rel": ParamSpec(
        "-", 0.0, 10.0, "1-sigma error of the circuit's load sag I x R_DC, relative (temperature, "
        "diffusion the circuit does not have); adds to the voltage noise under load", default=0.2),
}


@dataclass(frozen=True)
class AdaptiveConfig:
    """Extra tuning of the augmented states (units in the names; see ADAPTIVE_SPECS)."""

    initial_capacity_scale_sigma: float = 0.05
    initial_resistance_scale_sigma: float = 1.0
    process_noise_capacity_scale_per_sqrt_s: float = 1.0e-6
    process_noise_resistance_rel_per_sqrt_s_at_1c: float = 0.006
    capacity_scale_min: float = 0.5
    capacity_scale_max: float = 1.5
    resistance_scale_min: float = 0.3
    resistance_scale_max: float = 20.0
    initial_voltage_bias_sigma_per_cell_v: float = 0.01
    process_noise_voltage_bias_v_per_sqrt_s: float = 1.0e-4
    measurement_noise_window_s: float = 60.0
    measurement_noise_max_v: float = 0.3
    load_model_sigma_rel: float = 0.2

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], source: str = "<adaptive>") -> "AdaptiveConfig":
        return cls(**validate_params(values, ADAPTIVE_SPECS, source))

    @classmethod
    def from_yaml(cls, path: str | Path, section: str = "adaptive_estimator") -> "AdaptiveConfig":
        data = read_yaml(path)
        sub = data.get(section)
        if not isinstance(sub, dict):
            return cls()
        return cls.from_mapping(sub, f"{path} [{section}]")

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
