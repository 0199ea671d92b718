"""The filters' consistency monitor: running mean of the voltage NIS, the model-mismatch
decision, and the SOC-sigma floor held while the model does not fit."""
from __future__ import annotations

import math

from .settings import EstimatorConfig


class NisMonitor:
    """Running mean of the voltage NIS and the model-mismatch decision (see module docstring).

    ``observe(nis, dt_s)`` per voltage sample; ``nis_mean``, ``mismatch``, ``r_scale`` (factor
    on R while mismatched) and ``advance_floor`` (the SOC-sigma floor, after every predict).

    ``mismatch`` is the NIS test or, set by the filter (``parameter_reason``), an estimated
    pack parameter far outside its prior: an adaptive filter can fit the voltage of a pack
    its model does not describe by moving a parameter, so its NIS stays small while its SOC
    is wrong (the ``progpy_raw`` bench pack: k_r 10-13 against the prior 1 +/- 1, NIS ~0).
    """

    def __init__(self, cfg: EstimatorConfig):
        self.window_s = float(cfg.nis_window_s)
        self.threshold = float(cfg.nis_mismatch_threshold)
        self.inflation_tau_s = float(cfg.mismatch_inflation_tau_s)
        self.decay_tau_s = float(cfg.mismatch_decay_tau_s)
        self.set_gate(cfg.gate_sigma)
        self.reset()

    def set_gate(self, gate_sigma: float) -> None:
        """The NIS is clipped at 4 gate^2 before it enters the running mean."""
        self.cap = 4.0 * gate_sigma ** 2

    @property
    def mismatch(self) -> bool:
        """The NIS test, a parameter far outside its prior, or a calibration fault found by
        the adaptive filter's calibration check (``calibration_reason``, filters.calibration)."""
        return self.nis_mismatch or bool(self.parameter_reason) or bool(self.calibration_reason)

    @property
    def fit_mismatch(self) -> bool:
        """The model does not fit (NIS or parameter): what moves and holds ``moved_soc``."""
        return self.nis_mismatch or bool(self.parameter_reason)

    def reset(self) -> None:
        self.nis_mean = 1.0
        self.nis_mismatch = False
        self.parameter_reason = ""  # why a parameter estimate says the model does not fit
        self.parameter_r_scale = 1.0  # factor on R while it does
        self.calibration_reason = ""  # a sensor calibration fault the data contradicts
        self.mismatch_samples = 0
        self.peak_nis_mean = 0.0    # largest running mean while mismatched
        self.sigma_floor = 0.0      # SOC sigma floor from model mismatch [-]
        self.moved_soc = 0.0        # net SOC the voltage updates moved while mismatched [-]

    def observe_correction(self, dsoc: float) -> None:
        """The SOC change [-] one voltage update made: summed while the model does not fit,
        it is how far the voltage of a pack the model does not describe has moved the SOC
        away from the charge count -- the size of the mismatch's effect on the SOC."""
        if self.fit_mismatch:
            self.moved_soc += dsoc

    def decay_moved(self, dt_s: float) -> None:
        """Once the model fits again, ``moved_soc`` decays with mismatch_decay_tau_s."""
        if not self.fit_mismatch and self.moved_soc != 0.0:
            self.moved_soc *= math.exp(-max(dt_s, 0.0) / self.decay_tau_s)
            if abs(self.moved_soc) < 1e-6:
                self.moved_soc = 0.0

    def observe(self, nis: float, dt_s: float) -> None:
        if not math.isfinite(nis):
            return
        a = min(1.0, max(dt_s, 0.0) / self.window_s) if dt_s > 0.0 else 0.0
        self.nis_mean += a * (min(nis, self.cap) - self.nis_mean)
        if self.nis_mean > self.threshold:
            self.nis_mismatch = True
        elif self.nis_mean < 0.5 * self.threshold:
            self.nis_mismatch = False
        if self.mismatch:
            self.mismatch_samples += 1
            self.peak_nis_mean = max(self.peak_nis_mean, self.nis_mean)

    @property
    def r_scale(self) -> float:
        """Factor on R: the mean NIS while it flags a mismatch (the voltage is worth what it
        explains), times ``parameter_r_scale`` while a parameter does."""
        r = max(1.0, self.nis_mean) if self.nis_mismatch else 1.0
        return r * self.parameter_r_scale if self.parameter_reason else r

    def advance_floor(self, soc_sigma: float, dt_s: float, cap: float) -> float:
        """Grow (mismatch) or decay (fit) the SOC sigma floor over dt_s; returns it."""
        dt = max(dt_s, 0.0)
        if self.nis_mismatch:   # (a parameter mismatch holds the SOC the voltage moved)
            self.sigma_floor = min(cap, max(self.sigma_floor, soc_sigma)
                                   * math.exp(dt / self.inflation_tau_s))
        elif self.sigma_floor > 0.0:
            self.sigma_floor *= math.exp(-dt / self.decay_tau_s)
            if self.sigma_floor < 1e-6:
                self.sigma_floor = 0.0
        return self.sigma_floor
