"""What the estimator does with its inputs between updates: the current it steps the filter
with (measured, model, with a covariance for the model's error), gaps predicted in
sub-steps, staleness, and the guard that resets a filter whose state or covariance broke.

A part of :class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` (a mixin: it uses
the processor's filter, parameters and inputs); tested through the processor.
"""
from __future__ import annotations

import math

import numpy as np

from .faults import IMPLAUSIBLE, SIGN_FLIP


NAN = math.nan
MAX_GAP_SUBSTEPS = 200       # an input gap is predicted in at most this many sub-steps
GAP_CURRENT_REL_STD = 0.1    # 1-sigma of the held current during a gap, relative
LONG_GAP_S = 60.0            # a gap this long may hide a landing: its load is unknown
RC_SETTLE_S = 60.0           # its last minute predicted with the current after it (RC states)


def min_eigenvalue(P) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix [C^2] (numpy eigvalsh)."""
    return float(np.linalg.eigvalsh(np.asarray(P, dtype=float)).min())


def _clearly_pd(P) -> bool:
    """True only if the symmetric 3x3 P (lower triangle, what eigvalsh reads) is certainly
    positive definite *as eigvalsh sees it*: Sylvester's minors with margins such that
    lambda_min >= det/tr^2 > 1e-10 tr, far above eigvalsh's rounding (~1e-15 tr) and the
    minors' own. Otherwise (near-singular, badly scaled) the caller decides with the
    eigenvalues as before, so the decision is eigvalsh's without its ~20 us per sample."""
    a, b, c = P[0][0], P[1][1], P[2][2]
    d, e, f = P[1][0], P[2][0], P[2][1]
    tr = a + b + c
    if not (a > 0.0 and b > 0.0 and c > 0.0):
        return False
    m2 = a * b - d * d
    det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    return m2 > 1e-10 * tr * tr and det > 1e-10 * tr * tr * tr


class EstimatorInputs:
    """Current choice, gap prediction, staleness and the filter guard."""

    def _filter_power(self, p_now: float, dt: float) -> None:
        """First-order low-pass of the measured V*I (time constant power_filter_tau_s)."""
        tau = self.p["power_filter_tau_s"]
        if self._p_meas is None or tau <= 0.0:
            self._p_meas = p_now
        else:
            self._p_meas += min(1.0, dt / tau) * (p_now - self._p_meas)

    def _predict_to(self, t: float, current: float) -> float:
        """Predict the filter from the last sample's stamp to ``t``; returns dt [s].

        dt <= max_dt_s: one step with this sample's current (as every sample). A longer gap
        (dropped best-effort samples, a sensor pause) is predicted over its whole length, so
        the charge drawn meanwhile is counted: ceil(dt / max_dt_s) sub-steps (at most
        MAX_GAP_SUBSTEPS, then longer ones) with the last used current held, the last one
        with this sample's current; the q_b variance grows by (GAP_CURRENT_REL_STD x
        |I_hold| x dt)^2 for the unknown current during the gap. A gap longer than
        stale_timeout_s makes this output not valid (it answers a stale input). Over a gap
        longer than LONG_GAP_S the load is unknown (the aircraft may have landed, or flown
        on): the current is taken as uniform in [0, I_max] (I_max = the larger of the last
        and this sample's discharge current), mean I_max/2, variance (I_max dt)^2/12, and
        its last RC_SETTLE_S with this sample's current (the RC polarisation then)."""
        e = self.ekf
        dt = t - self._t_batt
        mx = self.p["max_dt_s"]
        if dt <= max(mx, self.batt_in.stale_after_s):   # a normal sample of this input
            e.predict(current, dt)
            self._i_hold = current
            return dt
        i_hold = self._i_hold if math.isfinite(self._i_hold) else current
        var = 0.0
        n = min(math.ceil(dt / mx - 1e-9), MAX_GAP_SUBSTEPS)
        h = dt / n
        k_now = n - 1            # sub-steps from here on with this sample's current
        if dt > LONG_GAP_S:
            i_max = max(i_hold, current, 0.0)
            i_hold = 0.5 * i_max
            var = (i_max * dt) ** 2 / 12.0
            # the polarisation at the end of the gap follows the load of its last minute:
            # this sample's (landed and still at rest, or flying again)
            k_now = max(0, n - math.ceil(RC_SETTLE_S / h))
        for k in range(n):
            e.predict(i_hold if k < k_now else current, h)
        var += (GAP_CURRENT_REL_STD * abs(i_hold) * dt) ** 2
        e.inflate_soc_variance(var)
        self._i_hold = current
        self._notes.append(f"gap {dt:.2f} s predicted in {n} steps with the last current "
                           f"{i_hold:.2f} A")
        if dt > self._stale_timeout_s():
            self._input_bad = True
        return dt

    def _stale_timeout_s(self) -> float:
        """stale_timeout_s, or longer for a slower battery input (1.25 x its stale time)."""
        return max(self.p["stale_timeout_s"], 1.25 * self.batt_in.stale_after_s)

    def _model_fresh(self, t: float) -> bool:
        return self._model is not None and abs(t - self._model[0]) <= self.p["model_timeout_s"]

    def _current(self, r, t: float) -> tuple[float | None, str]:
        mode = self.p["current_source"]
        fresh = self._model_fresh(t)
        self._current_note = ""
        if mode != "model" and r.current_ok:
            i = r.discharge_current_a
            if not (self.p["current_check"] and r.voltage_ok):
                return i, "measured"
            m = self._model if fresh else None
            v = self.current_check.observe(t, r.voltage_v, i, m and m[1], m and m[2])
            if v.fault == SIGN_FLIP:
                if v.new:   # the samples before the detection went in with the wrong sign
                    self._reinit_pack("current sign flip detected", in_flight=True)
                self._notes.append(v.note)
                return v.current_a, "measured_sign_corrected"
            if (v.fault == IMPLAUSIBLE or v.suspect) and mode != "measured" and fresh:
                # declared, or disagreeing and not yet declared: a suspect current must not
                # reach the filter (one sample can move an adaptive filter's SOC by points)
                self._current_note = "" if v.fault == IMPLAUSIBLE else f"suspect {v.suspect}"
                return self._model[1], "model"
            if v.fault == IMPLAUSIBLE:
                self._notes.append(v.note)
            return i, "measured"
        if mode != "measured" and fresh:
            return self._model[1], "model"
        return None, ""

    def _guard(self, t: float) -> None:
        """State finite, SOC sane and P symmetric positive definite, else reset the filter."""
        e = self.ekf
        if not e.initialized:
            return
        why = ""
        P = e.charge_covariance_c2.tolist()
        vals = list(e.charges_c) + [v for row in P for v in row]
        if not math.isfinite(sum(vals)) and not all(math.isfinite(v) for v in vals):
            why = "non-finite state/covariance"    # (a finite sum implies all finite)
        elif not -0.2 <= e.soc <= 1.2:
            why = f"SOC {e.soc:.3f} outside [-0.2, 1.2]"
        elif not _clearly_pd(P) and min_eigenvalue(P) <= 0.0:
            why = "covariance not positive definite"
        if why:
            self.nan_guard_hits += 1
            self.filter_resets += 1
            self.last_reset_reason = why
            self.ekf = self._make_filter(None, in_flight=True)
            self._t_batt = None
            self._notes.append(f"EKF re-initialised ({why})")

    def covariance_min_eigenvalue(self) -> float:
        return min_eigenvalue(self.ekf.charge_covariance_c2) if self.ekf.initialized else NAN
