"""The estimator: battery EKF, SOC +/- sigma, remaining endurance and range with bounds.

:class:`EstimatorProcessor` (no ROS, no clock; :mod:`.samples` in, :mod:`.results` out) is
what the estimator node (``ros/estimator_node.py``), the bag runner and the bench run.

* every measured battery sample (``battery``; faster ones averaged) is one EKF step: predict over
  the time since the previous sample (header stamps; a gap longer than ``max_dt_s`` in
  sub-steps, ``PackFilter.predict_over``) with the current, correct with the terminal
  voltage. Current: the measured one when it is finite (``current_source: auto|measured``),
  otherwise the propulsion model's predicted current from the latest propulsion sample
  (``auto|model``; status DEGRADED "current from model"; ``EstimatorInputs.choose_current``).
  One filter state (EstimatorState) per sample.
* the first valid sample initialises the filter (``initial_soc``, else from the voltage).
* every ``output_period_s`` of sim time: the endurance, its bounds and the range (at the
  power ``power_source`` says; :mod:`.outputs`) and the estimate as a BatteryState.

Bad input never raises: the outputs say why (docs/hardening.md). The thin loop (``on_battery``)
over the parts it owns (the package docstring lists them); parameters: ``estimator_params``.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

from ..params import changed_at_runtime, validate_all
from .estimator_params import NODE_NAME, PARAMS
from .fault_detector import FaultDetector
from .pack_filter import PackFilter
from .forecast_hook import PlanForecastHook
from .input_checks import (DUPLICATE, JUMP_BACK, OUT_OF_ORDER, BatteryCheck, DiagEntry,
                            check_battery)
from .inputs import EstimatorInputs
from .aircraft_terms import InFlightTerms
from .model_trust import ModelTrust
from .pack_health import HISTORY_SECTION, OnboardHistory
from .outputs import OutputBuilder, UsedSample
from .results import Outputs
from .samples import BatterySample, NavigationSample, PlanSample, PropulsionSample, stamp_or
from .state_file import saved_section
from .state_persistence import StatePersistence
from .status import FilterCounts, assumptions_diag, ekf_diag, output_status
from .weak_pack_check import WeakPackCheck

__all__ = ["EstimatorProcessor", "NODE_NAME", "PARAMS", "Outputs"]

NAN = math.nan
MODEL_CURRENT_CORR_S = 60.0  # correlation time of a model current's error (ModelTrust's sigma)


class EstimatorProcessor:
    """Battery (+ propulsion) samples in -> filter state / endurance / battery estimate.

    The parts (see the module docstring): ``inputs``, ``faults``, ``filter``, ``forecast``,
    ``outputs``, ``state``; each reads the frozen settings ``p`` (renewed by set_params)."""

    def __init__(self, params: dict | None = None, wall_clock=time.time):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.forecast = PlanForecastHook(self.p)
        self.filter = PackFilter(self.p)
        self.faults = FaultDetector(self.p)
        self.weak = WeakPackCheck.from_settings(self.p)   # weak or cold pack
        self.trust = ModelTrust(self.p)
        self.inputs = EstimatorInputs(self.p, self.trust)
        self.inputs.terms = self.terms = InFlightTerms(self.p)
        self.outputs = OutputBuilder(self.p, self.filter, self.inputs, self.forecast)
        self.state = StatePersistence(self.p, wall_clock)
        self.history = OnboardHistory(self.filter, self.faults)   # the packs' histories
        self._parts = (self.forecast, self.filter, self.faults, self.trust, self.terms,
                       self.inputs, self.outputs, self.state)
        self._set_pack_of_parts()
        self.resets = self.internal_errors = self.filter_resets = self.nan_guard_hits = 0  # said
        self.pack_reinits = self.current_fallbacks = self.samples = self.bad_samples = 0
        self.last_reset_reason = ""
        self._fresh_state()
        if self.p.state_file:
            try:
                self._resume()
            except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
                self._fresh_state()     # a malformed state file never stops a start
                self.state.malformed(exc)

    @property
    def ekf(self):
        """The battery filter (BatteryEKF or AdaptiveBatteryEKF)."""
        return self.filter.ekf

    @property
    def capacity_ah(self) -> float:
        """Usable capacity in use [Ah]: adapted (k_c C_max) when adapt_parameters."""
        return self.filter.capacity_ah

    resumed = property(lambda self: self.state.resumed, doc="resumed from the state file")
    state_message = property(lambda self: self.state.message, doc="the state file's note")
    powertrain_message = property(lambda self: self.filter.powertrain_message)

    @property
    def last_sample_stamp_s(self) -> float | None:
        """Stamp of the last battery sample the filter was stepped to (None: none yet)."""
        return self._t_batt

    def covariance_min_eigenvalue(self) -> float:
        return self.filter.covariance_min_eigenvalue()

    def snapshot(self):
        """The state file's snapshot now (None before the filter is initialised)."""
        snap = self.filter.get_state(self._t_batt, self.outputs.power_state())
        if snap is not None:   # and what outlives a flight: the aircraft's, the packs'
            snap.extra.update({"aircraft_terms": self.terms.state(),
                               HISTORY_SECTION: self.history.state(self._t_batt)})
        return snap

    def _set_pack_of_parts(self) -> None:
        """The parts that depend on the pack: swap detector, powertrain."""
        self.faults.set_pack(self.filter.params.cells_series,
                             self.filter.cfg.rest_current_threshold_a,
                             self.filter.circuit.tau_s_s)
        self.outputs.set_powertrain(self.filter.powertrain())

    def _fresh_state(self) -> None:
        self.filter.reset()
        self._t_batt: float | None = None        # stamp of the last sample used
        self._t_valid = -math.inf                # stamp of the last valid voltage
        self._used = UsedSample()
        self._notes: list[str] = []
        self._input_bad = False
        self.inputs.reset()
        self.faults.reset()
        self.trust.reset()
        self.outputs.reset()
        self.forecast.reset()

    def reset(self, reason: str) -> None:
        """Start over (time jumped back, or the filter became unusable); counted, said."""
        self.resets += 1
        self.last_reset_reason = reason
        self.state.restart_time_line()
        self._fresh_state()
        self.filter.anchor.pending_why = reason
        self.inputs.restart()

    def _resume(self) -> None:
        f = self.filter
        self.terms.resume(saved_section(self.p.state_file, "aircraft_terms"))
        self.history.resume(saved_section(self.p.state_file, HISTORY_SECTION))
        snap = self.state.load(f.cfg_hash, f.n_states, f.adaptive)
        if snap is None:
            return
        why = f.set_state(snap)
        self.outputs.restore_power(snap.extra.get("power", {}))
        self.state.resumed_from(snap, why)

    def _reinit_pack(self, why: str, in_flight: bool = False) -> None:
        """Another pack (swap, hot plug, swapped while down): start the filter over from this
        sample's voltage; counted and said."""
        self.pack_reinits += 1
        self._restart_filter(why, in_flight, f"{why}: re-initialised from the voltage")
        self.state.cancel_resume()
        self.faults.clear_pack_fault()

    def _restart_filter(self, why: str, in_flight: bool, note: str) -> None:
        """A new filter from the next voltage (PackFilter.restart); the reason kept, said."""
        self.last_reset_reason = why
        self.filter.restart(in_flight, why)
        self._t_batt = None
        self._notes.append(note)

    def _guard(self) -> None:
        """A filter whose state or covariance broke (PackFilter.broken) starts over."""
        why = self.filter.broken()
        if why:
            self.nan_guard_hits += 1
            self.filter_resets += 1
            self._restart_filter(why, True, f"EKF re-initialised ({why})")

    def _gate_rejected(self, voltage_v: float, v_pred: float, after_resume: bool) -> None:
        """The Mahalanobis gate rejected this voltage (``v_pred`` predicted): after a resume
        the pack was swapped while down (re-initialised), else said and not valid."""
        if after_resume:
            self._reinit_pack(f"first sample after the resume ({voltage_v:.2f} V vs "
                              f"{v_pred:.2f} V predicted) rejected by the gate: "
                              "pack swapped while down?")
        else:
            self._notes.append(f"voltage {voltage_v:.2f} V rejected by the "
                               f"Mahalanobis gate (NIS {self.filter.ekf.nis:.3g})")
            self._input_bad = True

    def on_propulsion(self, msg: PropulsionSample, t_s: float,
                      arrival_s: float | None = None) -> None:
        """Remember the model's predicted current, power and speed. ``t_s`` = receive time on
        the node clock; ``arrival_s`` = receive time on the steady clock (rates and
        staleness; default ``t_s``, as offline)."""
        t = stamp_or(msg.stamp_s, t_s)
        if self.inputs.take_propulsion(msg, t, t_s if arrival_s is None else arrival_s):
            self.outputs.on_model_power(self.inputs.model.power_w, t, msg.flight)

    def on_battery(self, msg: BatterySample, t_s: float,
                   arrival_s: float | None = None) -> Outputs:
        """One EKF step per measured sample; never raises. ``t_s`` = receive time on the
        node clock (the stamp when the sample has none; compared with the stamps),
        ``arrival_s`` = receive time on the steady clock, which rates and staleness are
        judged on (default ``t_s``: offline, the bag's receive time)."""
        self.inputs.arrival_s = t_s if arrival_s is None else arrival_s
        try:
            return self._on_battery(msg, t_s)
        except Exception as exc:  # last line of defence: reset, say so, publish invalid
            self.internal_errors += 1     # a bug: counted, ERROR diagnostic, soak/fuzz need 0
            self.reset(f"internal error {type(exc).__name__}: {exc}")
            self._notes = [f"estimator reset after internal error: {exc}"]
            t = stamp_or(msg.stamp_s, t_s)
            return self._outputs(t if math.isfinite(t) else t_s, force=True)

    def _admit(self, msg: BatterySample, t: float) -> Outputs | None:
        """Stamps (duplicates, jumps) and the cell count; the outputs when the sample goes
        no further, else None."""
        kind = self.inputs.classify_battery_stamp(t, self._t_batt, self._notes)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            return Outputs(self.outputs.filter_state(t, self._used))
        if kind == JUMP_BACK:
            back = (self._t_batt or t) - t
            self.reset(f"time jumped back {back:.1f} s (bag loop / clock reset)")
            self.inputs.restarted_at(t)
            self._notes.append(f"time jumped back {back:.1f} s: estimator reset")
        if self.filter.cells_pending:
            cells = self.filter.detect_cells(msg, self._notes)
            if cells is None:
                self.inputs.batt_in.reject("cell count not yet detected")
                return self._outputs(t, force=True)
            self._use_cells(cells)
        return None

    def _use_cells(self, cells: int) -> None:
        """The detected cell count: the resumed state's pack is kept (the gate checks the
        sample), another count configures the pack and starts over."""
        if self.state.resumed and self.state.resume_pending and \
                cells == self.filter.params.cells_series:
            return
        if self.state.resumed:
            self.state.drop_resume(f"the pack is {cells}S")
        self.filter.configure_pack(cells)
        self._set_pack_of_parts()
        self._fresh_state()

    def _on_battery(self, msg: BatterySample, t_s: float) -> Outputs:
        self.samples += 1
        t = stamp_or(msg.stamp_s, t_s)
        self._notes = []
        self._input_bad = False
        self.inputs.batt_in.arrived(self.inputs.arrival_s)
        self.inputs.check_stamp_clock(t, t_s)
        held = self._admit(msg, t)
        if held is not None:
            return held
        r = self.inputs.averaged(t, self.faults.corrected(
            check_battery(msg.voltage_v, msg.current_a, self.filter.limits)))
        if r is None:           # averaged into the next update (sample_window.py)
            return Outputs(self.outputs.filter_state(t, self._used))
        choice = self.inputs.choose_current(r, t, self.faults,
                                            self.filter.arbiter(r.voltage_v), self.filter)
        if choice.reinit:
            self._reinit_pack(choice.reinit, in_flight=True)
        if choice.note:
            self._notes.append(choice.note)
        current, source = choice.current_a, choice.source
        swap = self.faults.swap_check(msg, r, current, self.filter)
        if swap == "absent":
            r = replace(r, voltage_reason="battery not present (BatteryState.present false)")
        elif swap:
            self._reinit_pack(f"battery swap / hot plug: {swap}")
        if not r.voltage_ok:
            return self._bad_voltage(msg, r, t, current)
        if current is None:
            self.bad_samples += 1
            self.inputs.batt_in.reject("no usable current")
            self._notes.append(f"no usable current ({r.current_reason or 'measured NaN'}, "
                               "model stale)")
            self._input_bad = True
            return self._outputs(t, force=True)
        self.inputs.batt_in.accept(self.inputs.arrival_s)
        if source == "model":
            self.current_fallbacks += 1
            self.inputs.note_model_current(r, self.faults.current_note)
        return self._step(msg, r, t, current, source)

    def _bad_voltage(self, msg: BatterySample, r: BatteryCheck, t: float,
                     current: float | None) -> Outputs:
        """A sample without a usable voltage: not used for the update (the state is
        predicted with the current if there is one); said."""
        self.bad_samples += 1
        self.inputs.batt_in.reject(r.voltage_reason)
        wrong_pack = self.filter.wrong_pack(float(msg.voltage_v))
        self._notes.append(f"rejected battery sample: {wrong_pack or r.voltage_reason}")
        self._input_bad = True
        if self.filter.initialized and current is not None and self._t_batt is not None:
            self._predict_to(t, current)
            self._t_batt = t
            self._guard()
        return self._outputs(t, force=True)

    def _predict_to(self, t: float, current: float) -> float:
        """Predict the filter to ``t`` (PackFilter.predict_over); returns dt [s]. A gap
        longer than the stale timeout makes this output not valid (it answers a stale
        input)."""
        dt = t - self._t_batt
        note = self.filter.predict_over(dt, current, self.inputs.batt_in.stale_after_s)
        if note:
            self._notes.append(note)
            if dt > self.inputs.stale_timeout_s():
                self._input_bad = True
        return dt

    def _step(self, msg: BatterySample, r: BatteryCheck, t: float, current: float,
              source: str) -> Outputs:
        """A valid sample: predict, correct (or initialise), guard, powers, outputs, save."""
        f = self.filter
        v_meas, v_pred = r.voltage_v, self._used.predicted_voltage_v   # (before pack_checks)
        dt = 0.0
        after_resume = self.state.resume_pending and f.initialized
        if after_resume:   # predict over the time the node was down (inflates P)
            self._t_batt = t - self.state.take_resume_gap_s(t)
        if f.initialized and self._t_batt is not None:
            dt = self._predict_to(t, current)
            if source == "model":   # the model current's stated error: sigma grows with it
                f.inflate_soc_variance(self.trust.current_var_a2(current, r.voltage_v) * dt *
                                       MODEL_CURRENT_CORR_S)
            ok, v_pred = f.correct(r.voltage_v, current)
            self.weak.observe(t, r.voltage_v, v_pred, current, f.ekf, self._notes)
            if not ok:
                self._gate_rejected(r.voltage_v, v_pred, after_resume)
        if not f.initialized:
            r = self.faults.pack_checks(msg, r, current, f.circuit, f.params.cells_series)
            f.initialize(r.voltage_v, current, t)
            self.history.new_flight(t)
            v_pred = NAN
        self._used = UsedSample(v_meas, v_pred, current, source)
        self._t_batt = t
        self._t_valid = t
        self._guard()
        if f.initialized:
            self.outputs.on_measured_sample(t, r.voltage_v, current, dt, source)
        out = self._outputs(t)
        self.state.maybe_save(t, self.snapshot)
        return out

    def _outputs(self, t: float, force: bool = False) -> Outputs:
        out = Outputs(self.outputs.filter_state(t, self._used))
        if self.outputs.due(t, force):
            judged = output_status(t, self._t_valid, self._notes, self._used.source,
                                   self.filter, self.inputs, self.faults)
            out.endurance = self.outputs.endurance(t, judged, self._input_bad,
                                                   self._used.current_a)
            out.battery_estimate = self.outputs.battery_estimate(t, out.endurance, self._used)
            out.plan_forecast = self.outputs.plan_forecast(t, out.endurance)
        return out

    def check_staleness(self, now_s: float) -> Outputs | None:
        """Clock-driven check (node timer): an invalid EnduranceEstimate while the battery
        input is stale (EstimatorInputs.silence, on the arrival clock); None while fresh."""
        silent = self.inputs.silence(now_s, self._t_batt)
        if silent is None:
            return None
        self._input_bad, self._notes = True, [silent[1]]
        return self._outputs(silent[0], force=True)

    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        """Input rates/staleness, EKF innovation statistics and rejections, faults, resets,
        stamps, the state file (each entry from the part it describes)."""
        f = self.filter
        out = self.inputs.input_diags(now_s)
        out.append(ekf_diag(f, FilterCounts(self.nan_guard_hits, self.filter_resets,
                                            self._used.source, self.current_fallbacks)))
        out.append(self.weak.annotate(self.faults.diag(
            self.pack_reinits, self.last_reset_reason, f.soc_floor() if f.initialized else NAN,
            f.ekf.calibration_fault)))
        out.append(self.inputs.time_diag(self.resets, self.internal_errors,
                                         self.last_reset_reason))
        out.append(self.state.diag())
        out += [self.trust.diag(self.terms), assumptions_diag(f)]
        return out

    def set_params(self, changes: dict) -> tuple[bool, str]:
        """Apply validated runtime changes (``runtime_changeable`` keys) and hand every part
        the new settings; (False, reason) to refuse."""
        try:
            checked = changed_at_runtime(NODE_NAME, PARAMS, self.p, changes)
        except ValueError as exc:
            return False, str(exc)
        self.p = checked
        for part in self._parts:
            part.p = checked
        self.filter.reconfigure(changes)
        self.outputs.reconfigure()
        return True, ""

    def on_plan(self, msg: PlanSample, t_s: float) -> None:
        """A (new) mission plan: the forecast follows it (forecast_hook.PlanForecastHook)."""
        self.forecast.on_plan(msg, t_s)

    def on_navigation(self, msg: NavigationSample, t_s: float) -> None:
        self.forecast.on_navigation(msg, t_s)
