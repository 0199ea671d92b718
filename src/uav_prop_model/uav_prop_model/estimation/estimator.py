"""The estimator: battery EKF, SOC +/- sigma, remaining endurance and range with bounds.

:class:`EstimatorProcessor` (no ROS, no clock; plain samples in, plain records out:
:mod:`.samples`, :mod:`.results`) wraps :class:`~uav_prop_model.filters.fixed.BatteryEKF`.
The estimator node (``ros/estimator_node.py``), the bag runner, the benchmark and the tools run
this same class; the node only converts its messages (``ros/conversions.py``).

* every measured battery sample (the node's ``battery`` topic) is one EKF step: predict over
  the time since the previous sample (header stamps; a gap longer than ``max_dt_s`` in
  sub-steps with the last current held, covariance inflated, see ``_predict_to``) with the
  current, update with the terminal voltage. Current: the measured one when it is finite
  (``current_source: auto|measured``), otherwise the propulsion model's predicted current from
  the latest propulsion sample (``auto|model``; status DEGRADED "current from model").
  One filter state (EstimatorState) per sample.
* the first valid sample initialises the filter: SOC = ``initial_soc`` if given (not NaN),
  else from the voltage (rested pack if |I| < rest_current_threshold_a, else corrected for
  the load; see BatteryEKF.initialize), with ``initial_soc_sigma``.
* every ``output_period_s`` of sim time: the endurance (EnduranceEstimate; constant-power
  discharge of the circuit at the present battery power to ``reserve_soc`` or the cut-off
  voltage -- the quasi-steady fast path of the forward simulation,
  ``endurance.endurance_quasi_steady`` -- from SOC and SOC -/+ ``bounds_k_sigma`` sigma,
  then widened by -/+ k x the capacity sigma (the EKF's sigma covers the SOC only;
  endurance is proportional to the usable capacity, which is uncertain by a few % for a
  real pack: the adaptive filter's k_c sigma, the fixed filter's consider prior, else
  ``capacity_rel_std``; ``forecast.processor.capacity_rel_sigma_of``); range = endurance x
  ground speed, else airspeed) and the estimate as a standard battery reading
  (``battery_estimate``).

Power used for the prediction (``power_source``): ``model`` = the propulsion model's predicted
battery power (noise-free, follows the flight condition), ``measured`` = V x I of the
samples low-pass filtered with ``power_filter_tau_s``; ``auto`` = model while fresh, else
measured.

Bad input never raises: a sample with an unusable voltage is not used for the update (the
state is predicted with the current if there is one) and the outputs say why
(status_text, DEGRADED); no valid sample for ``stale_timeout_s`` -> STALE, valid false; not
initialised or sigma above ``max_valid_soc_std`` -> INITIALIZING/valid false.

Where each part lives: this module holds the processor's main loop (``on_battery``: validate,
initialise, predict, update, output); its parameters are declared in
``estimator_params``; the parts it is made of, one job each: ``estimator_pack`` (the pack
from the nameplate, cell detection, the powertrain on that pack), ``estimator_inputs`` (the
current the filter is stepped with, gap prediction, staleness, the filter guard),
``estimator_faults`` (sensor-fault reactions), ``estimator_outputs`` (endurance power and
bounds, the output messages), ``estimator_status`` (status text, ``/diagnostics``),
``estimator_persistence`` (the state file), ``forecast_hook`` (the forecast along the plan).
"""
from __future__ import annotations

import math
import time
from dataclasses import replace

from ..filters.fixed import ESTIMATOR_PARAMS, BatteryEKF, EstimatorConfig
from ..filters.adaptive import ADAPTIVE_PARAMS, AdaptiveBatteryEKF, AdaptiveConfig
from .faults import CurrentCheck, CurrentSettings
from .input_checks import (DUPLICATE, JUMP_BACK, JUMP_FORWARD, OUT_OF_ORDER, InputMonitor,
                            StampMonitor, check_battery, finite)
from ..battery.pack import cells_mismatch
from ..params import read_only_at_runtime, validate_all
from .estimator_params import NODE_NAME, PARAMS
from .estimator_faults import FaultHooks
from .estimator_inputs import EstimatorInputs
from .estimator_pack import EstimatorPack
from .estimator_outputs import EstimatorOutputs, Outputs
from .estimator_persistence import EstimatorPersistence
from .estimator_status import EstimatorStatus
from .forecast_hook import PlanForecastHook
from .samples import BatterySample, NavigationSample, PlanSample, PropulsionSample, stamp_or

__all__ = ["EstimatorProcessor", "NODE_NAME", "PARAMS", "Outputs"]

NAN = math.nan
MODEL_CURRENT_REL_STD = 0.1  # 1-sigma of the model's predicted current, relative, and its
MODEL_CURRENT_CORR_S = 60.0  # correlation time (q_b variance grows as a random walk)


class EstimatorProcessor(FaultHooks, EstimatorPack, EstimatorInputs, EstimatorOutputs,
                         EstimatorStatus, EstimatorPersistence):
    """Battery (+ propulsion) samples in -> filter state / endurance / battery estimate."""

    def __init__(self, params: dict | None = None, wall_clock=time.time):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.forecast = PlanForecastHook(self.p)
        self.cfg = EstimatorConfig.from_dict({k: self.p[k] for k in ESTIMATOR_PARAMS})
        self.adaptive = bool(self.p["adapt_parameters"])
        self.acfg = AdaptiveConfig.from_mapping({k: self.p[k] for k in ADAPTIVE_PARAMS},
                                                NODE_NAME)
        self._cells_pending = self.p["pack_cells_series"] == 0   # detect at the first rest
        self._configure_pack(None)
        self.wall_clock = wall_clock
        self.batt_in = InputMonitor("battery", self.p["battery_period_s"])
        self.prop_in = InputMonitor("propulsion", self.p["propulsion_period_s"])
        self.batt_stamps = StampMonitor(self.p["loop_jump_s"], max_gap_s=self.p["max_dt_s"])
        self.prop_stamps = StampMonitor(self.p["loop_jump_s"], max_gap_s=1e9)
        self.resets = 0
        self.internal_errors = 0
        self.filter_resets = 0
        self.last_reset_reason = ""
        self.current_fallbacks = 0
        self.samples = 0
        self.bad_samples = 0
        self.nan_guard_hits = 0
        self.state_saves = 0
        self.state_save_failures = 0
        self.state_message = ""
        self.resumed = False
        self.pack_message = ""
        self._resume_pending: tuple[float, float] | None = None   # (stamp_s, wall age s)
        self.current_check = CurrentCheck(CurrentSettings(
            abs_tol_a=self.p["current_check_abs_tol_a"], rel_tol=self.p["current_check_rel_tol"],
            window_s=self.p["current_check_window_s"]))
        self.pack_reinits = 0
        self.stamp_offset_s = NAN           # last header stamp - node clock [s]
        self.stamp_offset_reports = 0
        self._arrival = -math.inf           # arrival-clock time of the sample in hand
        self._t_saved = -math.inf
        self._fresh_state()
        if self.p["state_file"]:
            try:
                self._resume()
            except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
                self._fresh_state()     # a malformed state file never stops a start
                self._resume_pending, self.resumed = None, False
                self.state_message = (f"state file {self.p['state_file']} is malformed "
                                      f"({type(exc).__name__}: {exc}): ignored")


    def _make_filter(self, soc0: float | None, in_flight: bool = False):
        """The battery filter; ``in_flight``: a re-initialisation after the load has been
        seen (the adaptive filter's RC pairs then start settled under load)."""
        if self.adaptive:
            return AdaptiveBatteryEKF(self.circuit, self.cfg, self.acfg, soc0,
                                      load_settled=in_flight)
        return BatteryEKF(self.circuit, self.cfg, soc0)

    @property
    def capacity_ah(self) -> float:
        """Usable capacity in use [Ah]: adapted (k_c C_max) when adapt_parameters."""
        if self.adaptive and self.ekf.initialized:
            return self.ekf.usable_capacity_c / 3600.0
        return self._capacity_nominal_ah

    @property
    def resistance_scale(self) -> float:
        return self.ekf.resistance_scale if self.adaptive and self.ekf.initialized else 1.0

    def _fresh_state(self) -> None:
        soc0 = self.p["initial_soc"]
        self.ekf = self._make_filter(None if math.isnan(soc0) else soc0)
        self._t_batt: float | None = None        # stamp of the last sample used
        self._t_valid = -math.inf                # stamp of the last valid voltage
        self._t_out = -math.inf
        self._model: tuple[float, float, float, float] | None = None  # t, I, P, speed
        self._flight: tuple[float, float, float] | None = None        # t, airspeed, altitude
        self._p_meas: float | None = None
        self._v_meas = NAN
        self._v_pred = NAN
        self._i_used = NAN
        self._i_hold = NAN                       # current of the last predict step
        self._source = ""
        self._notes: list[str] = []
        self._current_note = ""
        self._input_bad = False
        self._pack_fault = ""                    # cell-count mismatch of this pack (latched)
        self._v_offset = 0.0                     # voltage offset found at rest (subtracted)
        self.current_check.reset()
        self.power.reset()
        self.forecast.reset()

    def reset(self, reason: str) -> None:
        """Start over (time jumped back, or the filter became unusable); counted, said."""
        self.resets += 1
        self.last_reset_reason = reason
        self._t_saved = -math.inf       # stamps restart: save on the new time line
        self._fresh_state()
        self.batt_in.restart()
        self.prop_in.restart()
        self.batt_stamps.reset()
        self.prop_stamps.reset()

    # ------------------------------------------------------------------ inputs
    def on_propulsion(self, msg: PropulsionSample, t_s: float,
                      arrival_s: float | None = None) -> None:
        """Remember the model's predicted current, power and speed. ``t_s`` = receive time on
        the node clock; ``arrival_s`` = receive time on the steady clock (rates and
        staleness; default ``t_s``, as offline)."""
        t = stamp_or(msg.stamp_s, t_s)
        arr = t_s if arrival_s is None else arrival_s
        self.prop_in.arrived(arr)
        kind = self.prop_stamps.classify(t)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.prop_in.reject(f"{kind} stamp")
            return
        if kind == JUMP_BACK:   # only the model inputs restart; the battery input decides resets
            self._model = self._flight = None
            self.prop_in.restart()
            self.prop_in.arrived(arr)
        if not msg.valid:
            self.prop_in.reject(f"invalid: {msg.status}"[:80])
            return
        i, p = msg.predicted_discharge_current_a, msg.predicted_battery_power_w
        gs, v = msg.flight.ground_speed_mps, msg.flight.airspeed_mps
        speed = gs if finite(gs) and gs >= 0.0 else v
        if finite(i, p, speed) and abs(i) <= self.p["max_abs_current_a"]:
            self._model = (t, float(i), float(p), float(speed))
            if finite(v, msg.flight.altitude_m):
                self._flight = (t, float(v), float(msg.flight.altitude_m))
            self.power.update_actual(float(p), t)
            self.forecast.on_flight(float(v), float(msg.flight.climb_rate_mps),
                                    float(msg.flight.altitude_m))
            self.prop_in.accept(arr)
        else:
            self.prop_in.reject("non-finite or absurd model current/power")

    def on_battery(self, msg: BatterySample, t_s: float,
                   arrival_s: float | None = None) -> Outputs:
        """One EKF step per measured sample; never raises. ``t_s`` = receive time on the
        node clock (the stamp when the sample has none; compared with the stamps),
        ``arrival_s`` = receive time on the steady clock, which rates and staleness are
        judged on (default ``t_s``: offline, the bag's receive time)."""
        self._arrival = t_s if arrival_s is None else arrival_s
        try:
            return self._on_battery(msg, t_s)
        except Exception as exc:  # last line of defence: reset, say so, publish invalid
            self.internal_errors += 1     # a bug: counted, ERROR diagnostic, soak/fuzz need 0
            self.reset(f"internal error {type(exc).__name__}: {exc}")
            self._notes = [f"estimator reset after internal error: {exc}"]
            t = stamp_or(msg.stamp_s, t_s)
            return self._outputs(t if math.isfinite(t) else t_s, force=True)

    def _on_battery(self, msg: BatterySample, t_s: float) -> Outputs:
        self.samples += 1
        t = stamp_or(msg.stamp_s, t_s)
        self._notes = []
        self._input_bad = False
        self.batt_in.arrived(self._arrival)
        self._check_stamp_clock(t, t_s)
        kind = self.batt_stamps.classify(t)
        if kind in (DUPLICATE, OUT_OF_ORDER):
            self.batt_in.reject(f"{kind} stamp")
            self._notes.append(f"{kind.replace('_', '-')} stamp {t:.3f} s: sample ignored")
            return Outputs(self._estimator_state(t))
        if kind == JUMP_BACK:
            back = (self._t_batt or t) - t
            self.reset(f"time jumped back {back:.1f} s (bag loop / clock reset)")
            self.batt_stamps.classify(t)
            self.batt_in.arrived(self._arrival)
            self._notes.append(f"time jumped back {back:.1f} s: estimator reset")
        elif kind == JUMP_FORWARD:
            self._notes.append(f"time jumped forward {t - (self._t_batt or t):.1f} s")
        if self._cells_pending and not self._detect_cells(msg):
            self.batt_in.reject("cell count not yet detected")
            return self._outputs(t, force=True)
        r = check_battery(msg.voltage_v, msg.current_a, self.limits)
        if self._v_offset and r.voltage_ok:
            r = replace(r, voltage_v=r.voltage_v - self._v_offset)
        current, source = self._current(r, t)
        swap = self._swap_check(msg, r, current)
        if swap == "absent":
            r = replace(r, voltage_reason="battery not present (BatteryState.present false)")
        elif swap:
            self._reinit_pack(f"battery swap / hot plug: {swap}")
        if not r.voltage_ok:
            self.bad_samples += 1
            self.batt_in.reject(r.voltage_reason)
            v = float(msg.voltage_v)
            wrong_pack = cells_mismatch(v, self.params.cells_series) if finite(v) and \
                v > 0.0 else ""
            self._notes.append(f"rejected battery sample: {wrong_pack or r.voltage_reason}")
            self._input_bad = True
            if self.ekf.initialized and current is not None and self._t_batt is not None:
                self._predict_to(t, current)
                self._t_batt = t
                self._guard(t)
            return self._outputs(t, force=True)
        if current is None:
            self.bad_samples += 1
            self.batt_in.reject("no usable current")
            self._notes.append(f"no usable current ({r.current_reason or 'measured NaN'}, "
                               "model stale)")
            self._input_bad = True
            return self._outputs(t, force=True)
        self.batt_in.accept(self._arrival)
        if source == "model":
            self.current_fallbacks += 1
            self._current_note = r.current_reason or self._current_note or \
                self.current_check.last_note
        self._v_meas, self._i_used, self._source = r.voltage_v, current, source
        dt = 0.0
        after_resume = self._resume_pending is not None and self.ekf.initialized
        if after_resume:   # predict over the time the node was down (inflates P)
            self._t_batt = t - self._resume_gap_s(t)
            self._resume_pending = None
        if self.ekf.initialized and self._t_batt is not None:
            dt = self._predict_to(t, current)
            if source == "model":   # the model current's own error: sigma grows with it
                self._inflate_qb((MODEL_CURRENT_REL_STD * current) ** 2 * dt *
                                 MODEL_CURRENT_CORR_S)
            self._v_pred = self._predicted_voltage(current)
            if not self.ekf.update(r.voltage_v, current):
                if after_resume:
                    self._reinit_pack(f"first sample after the resume ({r.voltage_v:.2f} V vs "
                                      f"{self._v_pred:.2f} V predicted) rejected by the gate: "
                                      "pack swapped while down?")
                else:
                    self._notes.append(f"voltage {r.voltage_v:.2f} V rejected by the "
                                       f"Mahalanobis gate (NIS {self.ekf.nis:.3g})")
                    self._input_bad = True
        if not self.ekf.initialized:
            r = self._pack_checks(msg, r, current)
            self.ekf.initialize(r.voltage_v, current)
            self._v_pred = NAN
        self._t_batt = t
        self._t_valid = t
        self._guard(t)
        if self.ekf.initialized:
            self._filter_power(r.voltage_v * current, dt)
            if self.p["power_source"] == "measured" or not self._model_fresh(t):
                self.power.update_actual(r.voltage_v * current, t)
            # measured power counts whenever the current sensor is healthy
            self.forecast.on_power(t, r.voltage_v * current if source == "measured" else NAN,
                                   self._model[2] if self._model_fresh(t) else NAN)
        out = self._outputs(t)
        self._maybe_save(t)
        return out

    def check_staleness(self, now_s: float) -> Outputs | None:
        """Clock-driven check (node timer): an invalid EnduranceEstimate when the battery
        input has been silent for more than 2x its period; None while it is fresh.
        ``now_s`` is on the arrival clock (the node: steady time), so a stopped or absent
        /clock or a bag played without --clock cannot hide a silent input; the output is
        stamped on the data's time line (last stamp + the silence)."""
        if not math.isfinite(now_s) or not self.batt_in.is_stale(now_s):
            return None
        if self._t_batt is None and not self.batt_in.received:
            return None   # nothing received yet: no data time line to stamp on (diagnostics say it)
        self._arrival = now_s
        silence = self.batt_in.silence_s(now_s)
        t = self._t_batt + silence if self._t_batt is not None and math.isfinite(silence) \
            else now_s
        self._input_bad = True
        self._notes = [f"battery input silent for {silence:.2f} s "
                       f"(> {self.batt_in.stale_factor:g} x {self.batt_in.period_s:.3g} s)"]
        return self._outputs(t, force=True)

    def _check_stamp_clock(self, t: float, t_s: float) -> None:
        """Header stamps that disagree with the node clock (a bag without --clock, sim time
        without /clock, an unsynchronised autopilot clock) are counted and reported."""
        off = t - t_s
        self.stamp_offset_s = off
        if math.isfinite(off) and abs(off) > self.p["stamp_clock_tolerance_s"]:
            self.stamp_offset_reports += 1

    # ------------------------------------------------------------------ robustness


    # ------------------------------------------------------------------ diagnostics

    # ------------------------------------------------------------------ parameters
    def set_params(self, changes: dict) -> tuple[bool, str]:
        """Apply validated runtime changes (``runtime_changeable`` keys); (False, reason) to
        refuse."""
        new = dict(self.p)
        new.update(changes)
        bad = read_only_at_runtime(PARAMS, changes)
        if bad:
            return False, f"{NODE_NAME}: {bad} read-only at runtime; restart the node"
        try:
            checked = validate_all(NODE_NAME, PARAMS, new)
        except ValueError as exc:
            return False, str(exc)
        self.p = checked
        self.cfg = replace(self.cfg, **{k: checked[k] for k in ESTIMATOR_PARAMS
                                        if k in changes})
        self.ekf.reconfigure(self.cfg)
        self.power.set_tau(checked["endurance_power_tau_s"])
        return True, ""

    # ------------------------------------------------------------------ persistence


    # ------------------------------------------------------------------ internals


    # ------------------------------------------------------------------ forecast
    def on_plan(self, msg: PlanSample, t_s: float) -> None:
        """A (new) mission plan: the forecast follows it (forecast_hook.PlanForecastHook)."""
        self.forecast.on_plan(msg, t_s)

    def on_navigation(self, msg: NavigationSample, t_s: float) -> None:
        self.forecast.on_navigation(msg, t_s)
