"""The propulsion model earns its trust before it touches a measurement (issue 23, item 4).

The propulsion model knows one aircraft (the paper's fixed-wing, or the aircraft files in
use). On another aircraft (a quadrotor), with a payload it does not know (a camera, a
heater) or simply mis-parametrised, its predicted current and power are wrong; a model that
is wrong must never overrule an honest measurement.

:class:`ModelTrust` compares the model's predicted battery power with the measured V x I of
the samples whose measured current passed the model-free checks (range, NaN, sign against
the voltage) and was not contradicted by the voltage (:class:`.fault_checks.CurrentCheck`):

* the **unmodelled load** L [W] = measured - model power, a random walk
  (``unmodelled_load_walk_w`` W/sqrt(s)) seen through a per-sample noise
  (``unmodelled_load_noise_w``), one scalar Kalman filter: a payload step is followed within
  tens of seconds, with its sigma;
* the **trust statistic**: the RMS of the model's error *before* the learnt load,
  (measured - model) / sigma_model, exponentially averaged over ``model_trust_tau_s``, where
  sigma_model = hypot(rel x |P_model|, ``model_power_abs_std_w``), rel = the aircraft file's
  ``power_rel_std`` (a calibrated file: its fit's relative error; ``model_power_rel_std``
  overrides it when not 0), is the
  model's own stated 1-sigma uncertainty. Before, not after, the learnt load: the load is
  fitted to the very error the statement is about (after a constant offset is learnt the
  residual is small whatever the offset), so only the error before it tests the statement
  "the model predicts this aircraft's power within its stated uncertainty". The residual
  after the load (model + learnt load as a one-step predictor) is reported too.

Trusted after ``model_trust_earn_s`` of comparisons with the statistic <= 1 (within the
stated sigma), lost as soon as it exceeds 2 (hysteresis; a clear disagreement is not
flapping). Until then the model's power is not used for the endurance, no measured current
is replaced by the model's on its word, and a model current that must be used (no
measurement) is "unverified".

The model's stated uncertainty is the one home of that number: the SOC sigma of a model
current (:meth:`ModelTrust.current_var_a2`) grows with it too.
"""
from __future__ import annotations

import math

from ..aircraft_file import DEFAULT_POWER_REL_STD, load_aircraft
from ..params import Param, Settings
from .input_checks import LEVEL_OK, LEVEL_WARN, DiagEntry

NAN = math.nan
TRUST_EARN_RMS = 1.0     # statistic (RMS error / stated sigma) to earn trust: within 1 sigma
TRUST_LOSE_RMS = 2.0     # ... and to lose it: beyond 2 sigma

MODEL_TRUST_PARAMS: dict[str, Param] = {
    "model_power_rel_std": Param(0.0, "the propulsion model's stated 1-sigma battery-power "
                                 "(and current) uncertainty, relative part (model_trust.py: "
                                 "the trust test; the SOC sigma of a model current); 0 = the "
                                 "aircraft file's power_rel_std", "-", 0.0, 10.0),
    "model_power_abs_std_w": Param(5.0, "the propulsion model's stated 1-sigma battery-power "
                                   "uncertainty, absolute part", "W", 0.01, 1e5),
    "model_trust_earn_s": Param(30.0, "the model is trusted after its error stayed within "
                                "its stated sigma for this long (lost beyond 2 sigma)", "s",
                                0.0, 3600.0),
    "model_trust_tau_s": Param(10.0, "averaging time of the model's RMS error (the trust "
                               "statistic)", "s", 0.1, 3600.0),
    "unmodelled_load_walk_w": Param(0.5, "random walk of the unmodelled load (measured - "
                                    "model power) the estimator learns", "W/sqrt(s)",
                                    0.0, 1000.0),
    "unmodelled_load_noise_w": Param(10.0, "per-sample 1-sigma noise of measured - model "
                                     "power (V x I noise, the model's fast errors)", "W",
                                     0.01, 1e5),
}


class ModelTrust:
    """Unmodelled load and the model's trust (see the module docstring)."""

    def __init__(self, p: Settings):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.rel_std = p.model_power_rel_std or (
            DEFAULT_POWER_REL_STD if p.config_dir else load_aircraft(p.aircraft).power_rel_std)
        self.reset()

    def reset(self) -> None:
        self.trusted = False
        self.load_w = 0.0                  # unmodelled load: measured - model power [W]
        self.load_var_w2 = math.inf        # its variance (inf: nothing compared yet)
        self.rms = NAN                     # trust statistic (error before the load / sigma)
        self.rms_after_load = NAN          # ... after the learnt load
        self.compared = 0                  # samples compared
        self.compared_s = 0.0              # time covered by them [s]
        self.times_lost = 0
        self._ms = self._ms_after = NAN
        self._agree_since = NAN
        self._t = NAN

    # ---- the model's stated uncertainty ---------------------------------------------------
    def power_sigma_w(self, model_power_w: float) -> float:
        """The model's stated 1-sigma battery-power uncertainty at ``model_power_w`` [W]."""
        return math.hypot(self.rel_std * abs(model_power_w),
                          self.p.model_power_abs_std_w)

    def current_var_a2(self, current_a: float, voltage_v: float) -> float:
        """Variance [A^2] of a model current ``current_a`` at ``voltage_v``: the stated
        power uncertainty in amperes (the SOC sigma of a model current grows with it)."""
        abs_a = self.p.model_power_abs_std_w / voltage_v if voltage_v > 0.0 else 0.0
        return (self.rel_std * current_a) ** 2 + abs_a ** 2

    # ---- comparisons ----------------------------------------------------------------------
    def observe(self, t: float, measured_power_w: float, model_power_w: float) -> None:
        """One sample: measured V x I [W] (current passed the checks) vs the model's."""
        if not (math.isfinite(measured_power_w) and math.isfinite(model_power_w)):
            return
        dt = t - self._t if math.isfinite(self._t) and t > self._t else 0.0
        dt = min(dt, 2.0 * self.p.battery_period_s)   # a sample weighs its own period, not
        # the gap since the last comparison (samples not compared in between)
        self._t = t
        sigma = self.power_sigma_w(model_power_w)
        err = measured_power_w - model_power_w
        after = err - self.load_w if math.isfinite(self.load_var_w2) else err
        self._learn_load(err, dt)
        a = min(1.0, dt / self.p.model_trust_tau_s)
        self._ms = (err / sigma) ** 2 if math.isnan(self._ms) else \
            self._ms + a * ((err / sigma) ** 2 - self._ms)
        self._ms_after = (after / sigma) ** 2 if math.isnan(self._ms_after) else \
            self._ms_after + a * ((after / sigma) ** 2 - self._ms_after)
        self.rms, self.rms_after_load = math.sqrt(self._ms), math.sqrt(self._ms_after)
        self.compared += 1
        self.compared_s += dt
        self._judge(t)

    def _learn_load(self, err_w: float, dt: float) -> None:
        """Scalar Kalman filter of the unmodelled load (random walk, noisy samples)."""
        r = self.p.unmodelled_load_noise_w ** 2
        if not math.isfinite(self.load_var_w2):
            self.load_w, self.load_var_w2 = err_w, r
            return
        pv = self.load_var_w2 + self.p.unmodelled_load_walk_w ** 2 * dt
        k = pv / (pv + r)
        self.load_w += k * (err_w - self.load_w)
        self.load_var_w2 = (1.0 - k) * pv

    def _judge(self, t: float) -> None:
        """Hysteresis: earned after model_trust_earn_s within 1 sigma, lost beyond 2."""
        if self.trusted:
            if self.rms > TRUST_LOSE_RMS:
                self.trusted = False
                self.times_lost += 1
                self._agree_since = NAN
            return
        if self.rms > TRUST_EARN_RMS:
            self._agree_since = NAN
            return
        if math.isnan(self._agree_since):
            self._agree_since = t
        self.trusted = t - self._agree_since >= self.p.model_trust_earn_s

    # ---- what the others use --------------------------------------------------------------
    @property
    def load_sigma_w(self) -> float:
        return math.sqrt(self.load_var_w2) if math.isfinite(self.load_var_w2) else NAN

    def learnt_load_w(self) -> float:
        """The unmodelled load to add to a trusted model's power [W]: the learnt one once it
        is significant (:meth:`load_significant`), else 0 -- a load within its own noise is
        not evidence of one, and adding that noise would only move a matching model."""
        return self.load_w if self.load_significant() else 0.0

    def load_significant(self) -> bool:
        """The learnt load is beyond 2 of its sigma and beyond the stated absolute sigma."""
        s = self.load_sigma_w
        return math.isfinite(s) and abs(self.load_w) > max(2.0 * s,
                                                           self.p.model_power_abs_std_w)

    def text(self) -> str:
        """One line: trusted or not, the statistic, the unmodelled load."""
        if not self.compared:
            return "model not compared yet (no measured current with a fresh model)"
        state = "trusted" if self.trusted else "not trusted"
        txt = f"model {state} (RMS error {self.rms:.2f} x its stated sigma)"
        if self.load_significant():
            txt += (f"; unmodelled load {self.load_w:+.0f} +/- {self.load_sigma_w:.0f} W "
                    "(payload?) or model error")
        return txt

    def diag(self, terms=None) -> DiagEntry:
        """The ``model`` entry of /diagnostics (``terms``: the in-flight terms, said too)."""
        lvl = LEVEL_WARN if self.compared and (not self.trusted or self.load_significant()) \
            else LEVEL_OK
        extra = terms.values() if terms is not None else {}
        text = self.text() + (f"; {terms.text()}" if terms is not None else "")
        return DiagEntry("model", lvl, text, {**extra,
            "trusted": self.trusted, "rms_error_over_sigma": self.rms,
            "rms_error_after_load_over_sigma": self.rms_after_load,
            "unmodelled_load_w": self.load_w if self.compared else NAN,
            "unmodelled_load_std_w": self.load_sigma_w,
            "samples_compared": self.compared, "seconds_compared": self.compared_s,
            "trust_lost": self.times_lost,
            "model_power_rel_std": self.rel_std,
            "model_power_abs_std_w": self.p.model_power_abs_std_w})
