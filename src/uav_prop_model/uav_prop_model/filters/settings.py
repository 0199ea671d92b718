"""Settings of the battery filters: :class:`EstimatorConfig`, each setting declared once
(type, default, unit, allowed range, meaning: :func:`~uav_prop_model.config.spec_field`).

``ESTIMATOR_SPECS`` (derived) is what ``config/estimator.yaml`` is validated against (there
every key is required and explained at length) and what the estimator node declares its
parameters from (``estimation/estimator_params.py``); a test checks that the file's values are
these defaults.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

from ..config import (ParamSpec, config_dir, config_from_values, load_params, required,
                      spec_field, specs_of)


@dataclass(frozen=True)
class EstimatorConfig:
    """EKF tuning (units in the names; config/estimator.yaml explains every field)."""

    process_noise_soc_per_sqrt_s: float = spec_field(
        "1/sqrt(s)", 0.0, 0.1, 2.0e-5, "SOC random-walk density")
    process_noise_vcp_v_per_sqrt_s: float = spec_field(
        "V/sqrt(s)", 0.0, 1.0, 1.0e-3, "Rcp||Ccp voltage random-walk density")
    process_noise_vcs_v_per_sqrt_s: float = spec_field(
        "V/sqrt(s)", 0.0, 1.0, 2.0e-3, "Rs||Cs voltage random-walk density")
    current_noise_a: float = spec_field("A", 0.0, 100.0, 0.1, "1-sigma current-sensor noise")
    measurement_noise_v: float = spec_field(
        "V", 1e-5, 10.0, 0.01, "1-sigma terminal-voltage noise")
    gate_sigma: float = spec_field(
        "-", 1.0, 1e6, 5.0, "Mahalanobis gate on the voltage innovation")
    max_consecutive_rejections: int = spec_field(
        "-", 1, 1e9, 50, "forced accept after this many")
    rest_current_threshold_a: float = spec_field(
        "A", 0.0, 100.0, 0.5, "|I| below this is 'at rest'")
    initial_soc_sigma: float = spec_field("-", 1e-4, 2.0, 0.35, "1-sigma of the initial SOC")
    initial_vcp_sigma_v: float = spec_field(
        "V", 0.0, 10.0, 0.02, "1-sigma of the initial Rcp||Ccp voltage")
    initial_vcs_sigma_v: float = spec_field(
        "V", 0.0, 10.0, 0.1, "1-sigma of the initial Rs||Cs voltage")
    min_soc_sigma: float = spec_field("-", 0.0, 0.1, 1.0e-4, "floor on the SOC 1-sigma")
    reserve_soc: float = spec_field(
        "-", 0.0, 0.9, 0.2, "SOC at which endurance/range are zero")
    bounds_k_sigma: float = spec_field(
        "-", 0.0, 10.0, 2.0, "k of the SOC -/+ k*sigma endurance bounds")
    update_iterations: int = spec_field(
        "-", 1, 20, 5, "max linearisations per update (1: plain EKF)")
    nis_window_s: float = spec_field(
        "s", 0.1, 3600.0, 30.0, "time constant of the running mean of the NIS")
    nis_mismatch_threshold: float = spec_field(
        "-", 1.0, 1e6, 8.0, "running-mean NIS above this: the model does not fit (covariance "
        "inflated, flagged)")
    mismatch_inflation_tau_s: float = spec_field(
        "s", 0.1, 1e6, 10.0, "e-folding time of the covariance inflation while the model "
        "does not fit")
    mismatch_max_soc_sigma: float = spec_field(
        "-", 0.0, 1.0, 0.5, "the inflation stops at this SOC sigma")
    mismatch_decay_tau_s: float = spec_field(
        "s", 0.1, 1e6, 3600.0, "e-folding time of the SOC-sigma floor's decay once the "
        "model fits again")
    consider_resistance_rel_std: float = spec_field(
        "-", 0.0, 5.0, 0.3, "fixed filter: 1-sigma relative error of the configured pack "
        "resistance, a consider parameter (in sigma, not estimated)")
    consider_capacity_rel_std: float = spec_field(
        "-", 0.0, 1.0, 0.1, "fixed filter: 1-sigma relative error of the configured usable "
        "capacity, a consider parameter (in sigma, not estimated)")

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "EstimatorConfig":
        """Load the ``estimator:`` section (default ``config_dir()/estimator.yaml``); every
        key is required there."""
        path = Path(path) if path is not None else config_dir() / "estimator.yaml"
        vals = load_params(path, required(ESTIMATOR_SPECS), section="estimator")
        return config_from_values(cls, vals, f"{path} [estimator]")

    @classmethod
    def from_dict(cls, values: dict) -> "EstimatorConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})


ESTIMATOR_SPECS: dict[str, ParamSpec] = specs_of(EstimatorConfig)
