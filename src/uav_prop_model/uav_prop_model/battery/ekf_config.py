"""Settings of the battery filters: :class:`EstimatorConfig` and its declared ranges
(``ESTIMATOR_SPECS``; defaults and documentation in ``config/estimator.yaml``)."""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path


from ..config import ConfigError, ParamSpec, config_dir, load_params


ESTIMATOR_SPECS: dict[str, ParamSpec] = {
    "process_noise_soc_per_sqrt_s": ParamSpec("1/sqrt(s)", 0.0, 0.1, "SOC random-walk density"),
    "process_noise_vcp_v_per_sqrt_s": ParamSpec("V/sqrt(s)", 0.0, 1.0,
                                                "Rcp||Ccp voltage random-walk density"),
    "process_noise_vcs_v_per_sqrt_s": ParamSpec("V/sqrt(s)", 0.0, 1.0,
                                                "Rs||Cs voltage random-walk density"),
    "current_noise_a": ParamSpec("A", 0.0, 100.0, "1-sigma current-sensor noise"),
    "measurement_noise_v": ParamSpec("V", 1e-5, 10.0, "1-sigma terminal-voltage noise"),
    "gate_sigma": ParamSpec("-", 1.0, 1e6, "Mahalanobis gate on the voltage innovation"),
    "max_consecutive_rejections": ParamSpec("-", 1, 1e9, "forced accept after this many"),
    "rest_current_threshold_a": ParamSpec("A", 0.0, 100.0, "|I| below this is 'at rest'"),
    "initial_soc_sigma": ParamSpec("-", 1e-4, 2.0, "1-sigma of the initial SOC"),
    "initial_vcp_sigma_v": ParamSpec("V", 0.0, 10.0, "1-sigma of the initial Rcp||Ccp voltage"),
    "initial_vcs_sigma_v": ParamSpec("V", 0.0, 10.0, "1-sigma of the initial Rs||Cs voltage"),
    "min_soc_sigma": ParamSpec("-", 0.0, 0.1, "floor on the SOC 1-sigma"),
    "reserve_soc": ParamSpec("-", 0.0, 0.9, "SOC at which endurance/range are zero"),
    "bounds_k_sigma": ParamSpec("-", 0.0, 10.0, "k of the SOC -/+ k*sigma endurance bounds"),
    "update_iterations": ParamSpec("-", 1, 20, "max linearisations per update (1: plain EKF)"),
    "nis_window_s": ParamSpec("s", 0.1, 3600.0, "time constant of the running mean of the NIS"),
    "nis_mismatch_threshold": ParamSpec("-", 1.0, 1e6, "running-mean NIS above this: the "
                                        "model does not fit (covariance inflated, flagged)"),
    "mismatch_inflation_tau_s": ParamSpec("s", 0.1, 1e6, "e-folding time of the covariance "
                                          "inflation while the model does not fit"),
    "mismatch_max_soc_sigma": ParamSpec("-", 0.0, 1.0, "the inflation stops at this SOC sigma"),
    "mismatch_decay_tau_s": ParamSpec("s", 0.1, 1e6, "e-folding time of the SOC-sigma floor's "
                                      "decay once the model fits again"),
    "consider_resistance_rel_std": ParamSpec("-", 0.0, 5.0, "fixed filter: 1-sigma relative "
                                             "error of the configured pack resistance, a "
                                             "consider parameter (in sigma, not estimated)"),
    "consider_capacity_rel_std": ParamSpec("-", 0.0, 1.0, "fixed filter: 1-sigma relative error "
                                           "of the configured usable capacity, a consider "
                                           "parameter (in sigma, not estimated)"),
}


@dataclass(frozen=True)
class EstimatorConfig:
    """EKF tuning (see config/estimator.yaml for meaning and units of every field)."""

    process_noise_soc_per_sqrt_s: float = 2.0e-5
    process_noise_vcp_v_per_sqrt_s: float = 1.0e-3
    process_noise_vcs_v_per_sqrt_s: float = 2.0e-3
    current_noise_a: float = 0.1
    measurement_noise_v: float = 0.01
    gate_sigma: float = 5.0
    max_consecutive_rejections: int = 50
    rest_current_threshold_a: float = 0.5
    initial_soc_sigma: float = 0.35
    initial_vcp_sigma_v: float = 0.02
    initial_vcs_sigma_v: float = 0.1
    min_soc_sigma: float = 1.0e-4
    reserve_soc: float = 0.2
    bounds_k_sigma: float = 2.0
    update_iterations: int = 5
    nis_window_s: float = 30.0
    nis_mismatch_threshold: float = 8.0
    mismatch_inflation_tau_s: float = 10.0
    mismatch_max_soc_sigma: float = 0.5
    mismatch_decay_tau_s: float = 3600.0
    consider_resistance_rel_std: float = 0.3
    consider_capacity_rel_std: float = 0.1

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "EstimatorConfig":
        """Load the ``estimator:`` section (default ``config_dir()/estimator.yaml``)."""
        path = Path(path) if path is not None else config_dir() / "estimator.yaml"
        vals = load_params(path, ESTIMATOR_SPECS, section="estimator")
        for key in ("max_consecutive_rejections", "update_iterations"):
            if vals[key] != int(vals[key]):
                raise ConfigError(f"{path} [estimator]: key '{key}' = {vals[key]!r} must be an "
                                  f"integer in {ESTIMATOR_SPECS[key].range_text()}")
            vals[key] = int(vals[key])
        return cls(**vals)

    @classmethod
    def from_dict(cls, values: dict) -> "EstimatorConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})
