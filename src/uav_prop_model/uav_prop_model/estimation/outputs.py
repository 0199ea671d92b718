"""The estimator's output builder: the power the endurance is computed at (model, measured,
learnt load), endurance and its bounds, and the output records (:mod:`.results`: the content
of EstimatorState, EnduranceEstimate, the BatteryState estimate, PlanForecast).

The endurance (EnduranceEstimate): constant-power discharge at the present battery power to
``reserve_soc`` or the cut-off voltage of the pack **as the forecasts see it**
(``forecast.battery_estimate.battery_estimate_of``: the adaptive filter's capacity moved
toward the data when prior and data conflict; one estimate, so the endurance does not jump
when the learnt-load or plan forecast takes over), from its charge and charge -/+
``bounds_k_sigma`` sigma, then widened by -/+ k x its capacity sigma (endurance is
proportional to the usable capacity: the adaptive filter's k_c sigma, the fixed filter's
consider prior, else ``capacity_rel_std``): ``forecast.constant_power.present_power_endurance``;
range = endurance x ground speed, else airspeed.

Power used for the prediction (``power_source``): ``model`` = the propulsion model's predicted
battery power (noise-free, follows the flight condition), ``measured`` = V x I of the
samples low-pass filtered with ``power_filter_tau_s``; ``auto`` = model + the learnt
unmodelled load while fresh and trusted (:class:`.model_trust.ModelTrust`: a model that has
not shown it predicts this aircraft's power within its stated uncertainty is not used), else
measured.

:class:`OutputBuilder` owns the endurance power (forecast.endurance_power.EndurancePower),
the low-passed measured power and the output period; it reads the filter part, the input
monitor and the forecast through their methods.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..battery.endurance import range_m
from ..forecast.endurance_power import EndurancePower
from ..forecast.battery_estimate import battery_estimate_of
from ..forecast.constant_power import present_power_endurance
from ..params import Settings
from .discharge_hold import DischargeHold
from .pack_filter import PackFilter
from .forecast_hook import PlanForecastHook
from .inputs import EstimatorInputs
from .results import (STATUS_DEGRADED, STATUS_INVALID, STATUS_OK, BatteryStateEstimate,
                      Endurance, FilterState, Forecast)
from .status import OutputStatus

NAN = math.nan
NOT_FLYING = "not flying (no load): endurance unbounded"
SAID_GAP_SOC = 0.005   # a held gap from this size on is said in the status text


@dataclass(frozen=True)
class UsedSample:
    """The battery sample the filter was last stepped with (NaN/'' before the first)."""
    voltage_v: float = NAN              # measured (offset subtracted)
    predicted_voltage_v: float = NAN    # the filter's before the update
    current_a: float = NAN              # discharge current used
    source: str = ""                    # where that current came from (CurrentChoice.source)


class OutputBuilder:
    """Endurance power and bounds, and the output records."""

    def __init__(self, p: Settings, filt: PackFilter, inputs: EstimatorInputs,
                 forecast: PlanForecastHook):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.filter, self.inputs, self.forecast = filt, inputs, forecast
        self.power: EndurancePower | None = None     # set_powertrain
        self._measured_power_w: float | None = None   # low-passed measured V x I
        self._t_output_s = -math.inf
        self._estimate = None      # the pack's estimate of this output (_battery)
        self.hold = DischargeHold()     # the SOC shown under discharge does not rise

    def set_powertrain(self, powertrain) -> None:
        """The level-flight powertrain on the (new) pack (None: measured power only)."""
        self.power = EndurancePower(powertrain, self.p.endurance_power_tau_s)

    def reset(self) -> None:
        self._measured_power_w = None
        self._t_output_s = -math.inf
        self.power.reset()
        self.hold.reset()

    def reconfigure(self) -> None:
        """Runtime changes of the settings ``p``: the endurance powers' time constant."""
        self.power.set_tau(self.p.endurance_power_tau_s)

    def power_state(self) -> dict:
        """The filtered endurance powers, for the state file."""
        return self.power.state()

    def restore_power(self, state: dict) -> None:
        """The filtered endurance powers from the state file."""
        self.power.restore(state, 0.0)

    def due(self, t: float, force: bool) -> bool:
        """True every output_period_s (or when ``force``d): the endurance is due."""
        if force or t - self._t_output_s >= self.p.output_period_s - 1e-9:
            self._t_output_s = t
            return True
        return False

    def _low_pass_measured_power(self, power_w: float, dt_s: float) -> None:
        """First-order low-pass of the measured V*I (time constant power_filter_tau_s),
        started again at the first loaded sample after no load (a take-off from the pad:
        filtered up from 0 W the first seconds of flight had their endurance at a tenth of
        the power)."""
        tau = self.p.power_filter_tau_s
        if self._measured_power_w is None or tau <= 0.0 or \
                (self._measured_power_w <= 0.0 < power_w):   # leaving the pad: no lag from 0 W
            self._measured_power_w = power_w
        else:
            self._measured_power_w += min(1.0, dt_s / tau) * (power_w - self._measured_power_w)

    def _model_power_used(self, t: float) -> bool:
        """The endurance is computed at the model's power (power_source model, or auto with
        a fresh and trusted model)."""
        mode = self.p.power_source
        return mode == "model" or (mode == "auto" and self.inputs.model_fresh(t) and
                                   self.inputs.trust.trusted)

    def _learnt_load_w(self) -> float:
        """The unmodelled load a trusted model's power is completed with [W] (0 if not)."""
        trust = self.inputs.trust
        return trust.learnt_load_w() if trust.trusted else 0.0

    def on_model_power(self, power_w: float, t: float, flight) -> None:
        """A usable propulsion sample: its predicted battery power [W] at stamp ``t``, its
        flight condition (samples.FlightSample) for the forecast."""
        if self._model_power_used(t):
            self.power.update_actual(power_w + self._learnt_load_w(), t)
        self.forecast.on_flight(float(flight.airspeed_mps), float(flight.climb_rate_mps),
                                float(flight.altitude_m))

    def on_measured_sample(self, t: float, voltage_v: float, current_a: float, dt_s: float,
                           source: str) -> None:
        """A valid sample's voltage [V] and the discharge current the filter used [A]
        (``source``: where it came from) over ``dt_s``: the charge drawn (the SOC shown falls
        at least with it, discharge_hold); V x I low-passed, the actual power while the model
        is stale (or power_source measured), the forecast's measured power whenever the
        current sensor is healthy."""
        power_w = voltage_v * current_a
        self.hold.draw(current_a * dt_s)
        self._low_pass_measured_power(power_w, dt_s)
        model_fresh = self.inputs.model_fresh(t)
        if not self._model_power_used(t):
            self.power.update_actual(power_w, t)
        self.forecast.on_power(t, power_w if source == "measured" else NAN,
                               self.inputs.model.power_w if model_fresh else NAN)

    def _endurance_powers(self, t: float) -> tuple[float, float, float, str]:
        """(nominal, low, high, source) battery power for the endurance prediction.

        power_source model/auto with a fresh model: level-flight power at the present
        airspeed/altitude (filtered), bounds over [min, max](level, filtered actual) so a climb
        or descent transient is covered (endurance_power.py); measured (or model stale): the
        measured V x I filtered with power_filter_tau_s, bounds over it and the
        endurance_power_tau_s filter."""
        mode = self.p.power_source
        if mode != "measured" and self.inputs.model_fresh(t):
            fl = self.inputs.flight
            if fl is not None:
                self.power.update_flight(fl.airspeed_mps, fl.altitude_m,
                                         self.filter.ekf.charges_c, fl.stamp_s)
        if self._model_power_used(t):
            nom, lo, hi, src = self.power.powers(True, self._learnt_load_w())
            if math.isfinite(nom):
                return nom, lo, hi, "model"
        if mode != "model" and self._measured_power_w is not None:
            # nominal: the measured V x I low-passed with power_filter_tau_s; bounds over it
            # and the slower endurance_power_tau_s filter (a load change is covered both ways)
            p = self._measured_power_w
            _, lo, hi, _ = self.power.powers(False)
            if math.isfinite(lo) and math.isfinite(hi):
                return p, min(lo, p), max(hi, p), "measured"
            return p, p, p, "measured"
        return NAN, NAN, NAN, ""

    def plan_forecast(self, t: float, end: Endurance) -> Forecast | None:
        """Every forecast_period_s a PlanForecast; the endurance message says which forecast
        it carries (plan / learnt_load: endurance and bounds from it; present_power: as
        computed above)."""
        f = self.filter

        def battery():      # the pack as estimated: only when a forecast is due (1 Hz)
            if f.initialized and end is not None and end.valid:
                return self._battery()
            return None
        out = self.forecast.step(t, self.power.powertrain, battery, f.cfg.reserve_soc,
                                 end.power_draw_w if end is not None else NAN, end)
        self._estimate = None       # (the output is done)
        return out

    def _battery(self):
        """The pack as the forecasts see it (forecast.battery_estimate), the one estimate
        both the present-power endurance and the forecasts are computed from: computed once
        per output (``endurance`` forgets it; the filter does not move in between)."""
        if self._estimate is None:
            f = self.filter
            est = battery_estimate_of(f.ekf, f.circuit, self.p.capacity_rel_std,
                                      self.p.resistance_rel_std)
            gap = self.hold.gap_soc     # the SOC shown held below the filter's: its charge
            if gap > 0.0:
                soc = est.soc - gap
                est = replace(est, state=(est.circuit.charge_at_soc(soc), *est.state[1:]),
                              soc=soc, soc_sigma=math.hypot(est.soc_sigma, gap))
            self._estimate = est
        return self._estimate

    def filter_state(self, t: float, used: UsedSample) -> FilterState:
        """One per battery sample, NaN where not known."""
        f = self.filter
        e = f.ekf
        if e.initialized:
            xs = e.charges_c
            cov = e.charge_covariance_c2.ravel().tolist()
            inn, nis = e.innovation_v, e.nis
            inn_std = math.sqrt(e.innovation_var_v2) if e.innovation_var_v2 > 0 else NAN
        else:
            xs, cov, inn, inn_std, nis = (NAN, NAN, NAN), [NAN] * 9, NAN, NAN, NAN
        return FilterState(
            stamp_s=t, frame_id=self.p.frame_id,
            qb_c=xs[0], qcp_c=xs[1], qcs_c=xs[2], covariance=cov,
            capacity_ah=f.capacity_ah, resistance_scale=f.resistance_scale,
            measured_voltage_v=used.voltage_v, predicted_voltage_v=used.predicted_voltage_v,
            innovation_v=inn, innovation_std_v=inn_std, nis=nis,
            discharge_current_a=used.current_a, current_source=used.source,
            updates=e.n_updates, rejected=e.n_rejected)

    def _fill_endurance(self, m: Endurance, t: float, judged: OutputStatus,
                        current_a: float) -> None:
        """SOC (as :mod:`.discharge_hold` shows it at the discharge current ``current_a`` [A]),
        power, endurance, bounds and range of an initialised filter into ``m``."""
        f = self.filter
        discharging = current_a >= f.cfg.rest_current_threshold_a
        m.soc, m.soc_std = self.hold.show(
            f.ekf.soc, f.soc_sigma(), t, discharging=discharging, valid=judged.valid,
            started_s=f.anchor.since_s, capacity_c=f.capacity_ah * 3600.0,
            tau_s=f.circuit.tau_s_s, release_s=self.p.soc_hold_rest_s)
        if judged.valid and m.soc_std > self.p.max_valid_soc_std:
            judged.valid = False
            judged.notes.append(f"converging (SOC sigma {m.soc_std:.3f}: the SOC shown held "
                                f"{self.hold.gap_soc:.3f} below the filter's under discharge)")
        elif judged.valid and self.hold.gap_soc >= SAID_GAP_SOC:   # every output says it
            judged.notes.append(f"SOC shown held {self.hold.gap_soc:.3f} below the filter's "
                                "under discharge (the gap in its sigma)")
        power, p_lo, p_hi, psrc = self._endurance_powers(t)
        m.power_draw_w = power
        if math.isfinite(power):
            try:    # the pack as the forecasts see it: no jump when one takes over
                res, lo, hi = present_power_endurance(
                    self._battery(), power, p_lo, p_hi, f.cfg.reserve_soc,
                    f.cfg.bounds_k_sigma, f.soc_floor())
                m.endurance_s, m.endurance_lower_s, m.endurance_upper_s = \
                    res.endurance_s, lo, hi
                m.limit = res.limit
            except Exception as exc:  # keep publishing, say why
                judged.valid = False
                judged.notes.append(f"endurance failed: {exc}")
            if psrc == "measured" and self.p.power_source == "auto" and \
                    self.inputs.prop_in.received:   # battery-only (no model ever): nothing to say
                judged.notes.append("power from measurement (model stale)"
                                    if not self.inputs.model_fresh(t) else
                                    "power from measurement (model not trusted)")
        else:
            judged.valid = False
            judged.notes.append("no battery power known")
        speed = self.inputs.model.speed_mps if self.inputs.model_fresh(t) else NAN
        m.speed_mps = speed
        if math.isfinite(speed):
            m.range_m = range_m(m.endurance_s, speed)
            m.range_lower_m = range_m(m.endurance_lower_s, speed)
            m.range_upper_m = range_m(m.endurance_upper_s, speed)

    def endurance(self, t: float, judged: OutputStatus, input_bad: bool,
                  current_a: float = NAN) -> Endurance:
        """The EnduranceEstimate; ``judged``: the status of the outputs (status.py),
        ``input_bad``: this output answers a rejected or stale input (not valid);
        ``current_a``: the discharge current the filter was last stepped with [A]."""
        cfg = self.filter.cfg
        self._estimate = None       # a new output: the pack's estimate of this state
        m = Endurance(t, self.p.frame_id)
        m.reserve_soc = cfg.reserve_soc
        m.bound_sigma = cfg.bounds_k_sigma
        if self.filter.initialized:
            self._fill_endurance(m, t, judged, current_a)
        valid, notes, status = judged.valid, judged.notes, judged.status
        if input_bad:
            valid = False       # this output answers a rejected/stale input
        # not flying (on the pad, landed: no load) the SOC is what the operator needs and the
        # endurance is unbounded at the present power (inf, said), not a reason to withhold it
        no_load = math.isfinite(m.power_draw_w) and m.power_draw_w <= 0.0
        finite_all = all(math.isfinite(v) for v in (m.soc, m.soc_std, m.power_draw_w)) and \
            (no_load or all(math.isfinite(v) for v in (m.endurance_s, m.endurance_lower_s,
                                                         m.endurance_upper_s)))
        if no_load:
            m.endurance_s = m.endurance_lower_s = m.endurance_upper_s = math.inf
            notes.append(NOT_FLYING)
        m.valid = bool(valid and finite_all)
        if not m.valid and not notes:   # an output that is not valid always says why
            notes.append("answers a rejected or stale input" if input_bad else
                         "endurance not finite")
        if not m.valid and status in (STATUS_OK, STATUS_DEGRADED):
            status = STATUS_INVALID
        m.status = status
        m.status_text = "; ".join(notes) if notes else "ok"
        return m

    def battery_estimate(self, t: float, end: Endurance, used: UsedSample
                         ) -> BatteryStateEstimate:
        f = self.filter
        soc = end.soc if f.initialized else NAN
        return BatteryStateEstimate(t, used.voltage_v, used.current_a, soc, f.capacity_ah,
                                    f.params.capacity_ah, f.params.cells_series,
                                    self.p.frame_id)
