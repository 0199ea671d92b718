"""Settings of the battery filters: :class:`EstimatorConfig`, each setting declared once
(:func:`~uav_prop_model.params.setting`: type, default, unit, allowed range, meaning, whether
it may change on a running filter). ``ESTIMATOR_PARAMS`` is their table: the estimator node
declares its parameters from it (``estimation/estimator_params.py``) and
``config/estimator.yaml`` is generated from it (``python -m uav_prop_model.cli.params_files``)
and validated against it, every key required.

What the settings do (the filter: :mod:`.core`, :mod:`.fixed`):

* Process noise: a random walk added every predict, scaled by dt (Q and R: :mod:`.fixed`'s
  module docstring). Larger values: the filter trusts the model less and follows the
  voltage more (faster, noisier). The current noise enters Q via G = d(step)/dI and R via
  R_i.
* Measurement noise: the voltage's and the current's through R_i.
* Gating: a voltage sample is rejected when ``|nu|/sqrt(S) > gate_sigma`` (5 sigma: ~1 false
  rejection in 1.7 million for Gaussian noise); after ``max_consecutive_rejections`` (5 s at
  10 Hz) the next one is accepted anyway, so an overconfident filter cannot lock itself out.
* Update linearisation: ``update_iterations`` 1 = plain EKF, >1 = iterated EKF
  (Gauss-Newton on the voltage model), needed for large initial SOC errors because the OCV
  curve bends (a plain EKF overshoots a 30-point error to SOC > 1); ~2 us per extra
  linearisation, converged updates stop after 2; the adaptive filter iterates only a step
  that moves the gradient by 1 % or more (``kernel.ITERATE_MIN_SLOPE_CHANGE``).
* Initialisation: at rest (``|I| < rest_current_threshold_a``) SOC = OCV^-1(V); otherwise the
  voltage is corrected by I*(Ri+Rs+Rcp) first; an explicit SOC overrides both. Covariance
  hygiene after every update: ``P <- (P + P^T)/2``, the q_b variance floored at
  ``(min_soc_sigma*C_max)^2`` (1e-12 C^2 for the RC charges).
* Consistency monitor (model mismatch): running mean (time constant ``nis_window_s``) of the
  voltage NIS, expected ~1 (about 0.25 here: ``measurement_noise_v`` is conservative against
  a 5 mV sensor). Above ``nis_mismatch_threshold``: status DEGRADED "model mismatch", a
  floor on the SOC sigma grows by e every ``mismatch_inflation_tau_s`` (up to
  ``mismatch_max_soc_sigma``) and R is scaled by the mean NIS. Cleared below half the
  threshold; the floor then decays with ``mismatch_decay_tau_s`` (~ one flight: a pack seen
  not to fit stays suspect; 30 s broke the fixed filter's honesty on progpy_raw). The fixed
  filter also scales its consider sigmas while flagged (:mod:`.consider`). Fixed a priori
  (checked on docile_nominal only).
* Consider terms (fixed filter, ``adapt_parameters: false``): the resistance and capacity of
  battery.yaml are taken as given but their uncertainty is carried in the covariance
  (:mod:`.consider`). A priori values for a real pack of the nameplate: a LiPo's DC
  resistance varies by tens of % with temperature (about 2x between 0 and 25 degC),
  pack-to-pack and ageing; the usable capacity by ~10 %. 0 for both: the plain EKF.
* Endurance: zero at ``reserve_soc`` (paper: 20 %); the bounds are forward simulations from
  SOC -/+ ``bounds_k_sigma`` sigma (2: ~95 % for a Gaussian SOC error; load and model
  uncertainty not included).
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

from ..config import config_dir
from ..params import REQUIRED, Param, dataclass_from_values, load_params, params_of, setting


@dataclass(frozen=True)
class EstimatorConfig:
    """EKF tuning (units in the names; the module docstring explains them)."""

    process_noise_soc_per_sqrt_s: float = setting(
        2.0e-5, "SOC random-walk density", "1/sqrt(s)", 0.0, 0.1)
    process_noise_vcp_v_per_sqrt_s: float = setting(
        1.0e-3, "Rcp||Ccp voltage random-walk density", "V/sqrt(s)", 0.0, 1.0)
    process_noise_vcs_v_per_sqrt_s: float = setting(
        2.0e-3, "Rs||Cs voltage random-walk density", "V/sqrt(s)", 0.0, 1.0)
    current_noise_a: float = setting(0.1, "1-sigma current-sensor noise", "A", 0.0, 100.0)
    measurement_noise_v: float = setting(0.01, "1-sigma terminal-voltage noise", "V", 1e-5, 10.0)
    gate_sigma: float = setting(
        5.0, "Mahalanobis gate on the voltage innovation", "-", 1.0, 1e6, runtime_changeable=True)
    max_consecutive_rejections: int = setting(50, "forced accept after this many", "-", 1, 1e9)
    rest_current_threshold_a: float = setting(0.5, "|I| below this is 'at rest'", "A", 0.0, 100.0)
    initial_soc_sigma: float = setting(0.35, "1-sigma of the initial SOC", "-", 1e-4, 2.0)
    initial_vcp_sigma_v: float = setting(
        0.02, "1-sigma of the initial Rcp||Ccp voltage", "V", 0.0, 10.0)
    initial_vcs_sigma_v: float = setting(
        0.1, "1-sigma of the initial Rs||Cs voltage", "V", 0.0, 10.0)
    min_soc_sigma: float = setting(1.0e-4, "floor on the SOC 1-sigma", "-", 0.0, 0.1)
    reserve_soc: float = setting(
        0.2, "SOC at which endurance/range are zero", "-", 0.0, 0.9, runtime_changeable=True)
    bounds_k_sigma: float = setting(
        2.0, "k of the SOC -/+ k*sigma endurance bounds", "-", 0.0, 10.0, runtime_changeable=True)
    update_iterations: int = setting(5, "max linearisations per update (1: plain EKF)", "-", 1, 20)
    nis_window_s: float = setting(
        30.0, "time constant of the running mean of the NIS", "s", 0.1, 3600.0)
    nis_mismatch_threshold: float = setting(
        8.0, "running-mean NIS above this: the model does not fit (covariance inflated, flagged)",
        "-", 1.0, 1e6)
    mismatch_inflation_tau_s: float = setting(
        10.0, "e-folding time of the covariance inflation while the model does not fit",
        "s", 0.1, 1e6)
    mismatch_max_soc_sigma: float = setting(
        0.5, "the inflation stops at this SOC sigma", "-", 0.0, 1.0)
    mismatch_decay_tau_s: float = setting(
        3600.0, "e-folding time of the SOC-sigma floor's decay once the model fits again",
        "s", 0.1, 1e6)
    consider_resistance_rel_std: float = setting(
        0.3, "fixed filter: 1-sigma relative error of the configured pack resistance, a consider "
        "parameter (in sigma, not estimated)", "-", 0.0, 5.0)
    consider_capacity_rel_std: float = setting(
        0.1, "fixed filter: 1-sigma relative error of the configured usable capacity, a consider "
        "parameter (in sigma, not estimated)", "-", 0.0, 1.0)

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "EstimatorConfig":
        """Load the ``estimator:`` section (default ``config_dir()/estimator.yaml``); every
        key is required there."""
        path = Path(path) if path is not None else config_dir() / "estimator.yaml"
        every_key_required = {k: replace(p, default=REQUIRED) for k, p in ESTIMATOR_PARAMS.items()}
        vals = load_params(path, every_key_required, section="estimator")
        return dataclass_from_values(cls, vals, f"{path} [estimator]")

    @classmethod
    def from_dict(cls, values: dict) -> "EstimatorConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})


ESTIMATOR_PARAMS: dict[str, Param] = params_of(EstimatorConfig)
