"""The estimator's outputs: the power the endurance is computed at (model, measured, learnt
load), endurance and its bounds, and the output records (:mod:`.results`: the content of
EstimatorState, EnduranceEstimate, the BatteryState estimate, PlanForecast).

A part of :class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` (a mixin: it uses
the processor's filter, parameters and inputs); tested through the processor.
"""
from __future__ import annotations

import math

from ..battery.endurance import endurance_quasi_steady, range_m
from ..forecast.processor import battery_estimate_of, capacity_rel_sigma_of
from .results import (STATUS_DEGRADED, STATUS_INVALID, STATUS_OK, BatteryStateEstimate,
                      Endurance, FilterState, Forecast, Outputs)


NAN = math.nan


class EstimatorOutputs:
    """Endurance power and bounds, and the output messages."""

    def _endurance_powers(self, t: float) -> tuple[float, float, float, str]:
        """(nominal, low, high, source) battery power for the endurance prediction.

        power_source model/auto with a fresh model: level-flight power at the present
        airspeed/altitude (filtered), bounds over [min, max](level, filtered actual) so a climb
        or descent transient is covered (endurance_power.py); measured (or model stale): the
        measured V x I filtered with power_filter_tau_s, bounds over it and the
        endurance_power_tau_s filter."""
        mode = self.p["power_source"]
        fresh = self._model_fresh(t)
        if mode != "measured" and fresh:
            if self._flight is not None:
                self.power.update_flight(self._flight[1], self._flight[2], self.ekf.charges_c,
                                         self._flight[0])
            nom, lo, hi, src = self.power.powers(True)
            if math.isfinite(nom):
                return nom, lo, hi, "model"
        if mode != "model" and self._p_meas is not None:
            # nominal: the measured V x I low-passed with power_filter_tau_s; bounds over it
            # and the slower endurance_power_tau_s filter (a load change is covered both ways)
            p = self._p_meas
            _, lo, hi, _ = self.power.powers(False)
            if math.isfinite(lo) and math.isfinite(hi):
                return p, min(lo, p), max(hi, p), "measured"
            return p, p, p, "measured"
        return NAN, NAN, NAN, ""

    def _endurance_and_bounds(self, power: float, p_lo: float, p_hi: float):
        """(result at SOC and ``power``, lower bound: SOC - k sigma at the high power, upper
        bound: SOC + k sigma at the low power) -- as BatteryEKF.endurance_bounds, all three
        from one quasi-steady evaluation (endurance.endurance_quasi_steady, which falls back
        to the forward simulation where the approximation does not hold)."""
        c, e = self.circuit, self.ekf
        if self.adaptive:   # the pack at the estimated capacity/resistance scales
            c, (qb, qcp, qcs), sig_q = e.endurance_model()
        else:
            qb, qcp, qcs = e.charges_c
            sig_q = e.qb_sigma_c
        lo_q, hi_q = c.charge_at_soc(0.0), c.charge_at_soc(1.0)
        sig_q = math.hypot(sig_q, self._soc_floor() * (hi_q - lo_q))   # calibration floor
        dq = self.cfg.bounds_k_sigma * sig_q
        res, lo, hi = endurance_quasi_steady(
            c, ((qb, qcp, qcs), (min(max(qb - dq, lo_q), hi_q), qcp, qcs),
                (min(max(qb + dq, lo_q), hi_q), qcp, qcs)), (power, p_hi, p_lo),
            self.cfg.reserve_soc)
        return res, lo.endurance_s, hi.endurance_s

    def _outputs(self, t: float, force: bool = False) -> Outputs:
        out = Outputs(self._estimator_state(t))
        if force or t - self._t_out >= self.p["output_period_s"] - 1e-9:
            self._t_out = t
            out.endurance = self._endurance(t)
            out.battery_estimate = self._battery_estimate(t, out.endurance)
            out.plan_forecast = self._plan_forecast(t, out.endurance)
        return out

    def _plan_forecast(self, t: float, end: Endurance) -> Forecast | None:
        """Every forecast_period_s a PlanForecast; the endurance message says which forecast
        it carries (plan / learnt_load: endurance and bounds from it; present_power: as
        computed above)."""
        bat = None
        if self.ekf.initialized and end is not None and end.valid:
            bat = battery_estimate_of(self.ekf, self.circuit, self.p["capacity_rel_std"],
                                      self.p["resistance_rel_std"])
        return self.forecast.step(t, self.power.powertrain, bat, self.cfg.reserve_soc,
                                  end.power_draw_w if end is not None else NAN, end)

    def _estimator_state(self, t: float) -> FilterState:
        """One per battery sample, NaN where not known."""
        e = self.ekf
        if e.initialized:
            xs = e.charges_c
            cov = e.charge_covariance_c2.ravel().tolist()
            inn, nis = e.innovation_v, e.nis
            inn_std = math.sqrt(e.innovation_var_v2) if e.innovation_var_v2 > 0 else NAN
        else:
            xs, cov, inn, inn_std, nis = (NAN, NAN, NAN), [NAN] * 9, NAN, NAN, NAN
        return FilterState(
            stamp_s=t, frame_id=self.p["frame_id"],
            qb_c=xs[0], qcp_c=xs[1], qcs_c=xs[2], covariance=cov,
            capacity_ah=self.capacity_ah, resistance_scale=self.resistance_scale,
            measured_voltage_v=self._v_meas, predicted_voltage_v=self._v_pred,
            innovation_v=inn, innovation_std_v=inn_std, nis=nis,
            discharge_current_a=self._i_used, current_source=self._source,
            updates=e.n_updates, rejected=e.n_rejected)

    def _endurance(self, t: float) -> Endurance:
        m = Endurance(t, self.p["frame_id"])
        m.reserve_soc = self.cfg.reserve_soc
        m.bound_sigma = self.cfg.bounds_k_sigma
        status, valid, notes = self._status(t)
        e = self.ekf
        if e.initialized:
            m.soc, m.soc_std = e.soc, self._soc_sigma()
            power, p_lo, p_hi, psrc = self._endurance_powers(t)
            m.power_draw_w = power
            if math.isfinite(power):
                try:
                    res, lo, hi = self._endurance_and_bounds(power, p_lo, p_hi)
                    widen = self.cfg.bounds_k_sigma * capacity_rel_sigma_of(
                        self.ekf, self.p["capacity_rel_std"])
                    lo, hi = lo * max(0.0, 1.0 - widen), hi * (1.0 + widen)
                    m.endurance_s, m.endurance_lower_s, m.endurance_upper_s = \
                        res.endurance_s, min(lo, res.endurance_s), max(hi, res.endurance_s)
                    m.limit = res.limit
                except Exception as exc:  # keep publishing, say why
                    valid = False
                    notes.append(f"endurance failed: {exc}")
                if psrc == "measured" and self.p["power_source"] == "auto" and \
                        self.prop_in.received:   # battery-only (no model ever): nothing to say
                    notes.append("power from measurement (model stale)")
            else:
                valid = False
                notes.append("no battery power known")
            speed = self._model[3] if self._model_fresh(t) else NAN
            m.speed_mps = speed
            if math.isfinite(speed):
                m.range_m = range_m(m.endurance_s, speed)
                m.range_lower_m = range_m(m.endurance_lower_s, speed)
                m.range_upper_m = range_m(m.endurance_upper_s, speed)
        if self._input_bad:
            valid = False       # this output answers a rejected/stale input
        finite_all = all(math.isfinite(v) for v in (m.soc, m.soc_std, m.endurance_s,
                                                     m.endurance_lower_s, m.endurance_upper_s,
                                                     m.power_draw_w))
        if valid and finite_all and m.power_draw_w <= 0.0:
            valid = False
            notes.append("no load (power <= 0): endurance unbounded")
        m.valid = bool(valid and finite_all)
        if not m.valid and status in (STATUS_OK, STATUS_DEGRADED):
            status = STATUS_INVALID
        m.status = status
        m.status_text = "; ".join(notes) if notes else "ok"
        return m

    def _battery_estimate(self, t: float, end: Endurance) -> BatteryStateEstimate:
        soc = end.soc if self.ekf.initialized else NAN
        return BatteryStateEstimate(t, self._v_meas, self._i_used, soc, self.capacity_ah,
                               self.params.capacity_ah, self.params.cells_series,
                               self.p["frame_id"])
