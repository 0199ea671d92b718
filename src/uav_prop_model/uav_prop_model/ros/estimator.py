"""estimator_node: battery EKF, SOC +/- sigma, remaining endurance and range with bounds.

:class:`EstimatorProcessor` (no rclpy Node, no clock) wraps
:class:`~uav_prop_model.battery.ekf.BatteryEKF`:

* every measured ``sensor_msgs/BatteryState`` (``battery``) is one EKF step: predict over
  the time since the previous sample (header stamps; a gap longer than ``max_dt_s`` in
  sub-steps with the last current held, covariance inflated, see ``_predict_to``) with the
  current, update with the terminal voltage. Current: the measured one when it is finite
  (``current_source: auto|measured``), otherwise the propulsion model's predicted current from
  the latest ``PropulsionState`` (``auto|model``; status DEGRADED "current from model").
  One ``EstimatorState`` per sample.
* the first valid sample initialises the filter: SOC = ``initial_soc`` if given (not NaN),
  else from the voltage (rested pack if |I| < rest_current_threshold_a, else corrected for
  the load; see BatteryEKF.initialize), with ``initial_soc_sigma``.
* every ``output_period_s`` of sim time: ``EnduranceEstimate`` (constant-power discharge of the
  circuit at the present battery power to ``reserve_soc`` or the cut-off voltage -- the
  quasi-steady fast path of the forward simulation, ``endurance.endurance_quasi_steady`` -- from SOC and
  SOC -/+ ``bounds_k_sigma`` sigma, then widened by -/+ k x ``capacity_rel_std``
  (the EKF's sigma covers the SOC only; endurance is proportional to the usable capacity,
  which is uncertain by a few % for a real pack); range = endurance x ground speed, else airspeed) and a
  standard ``sensor_msgs/BatteryState`` estimate (``battery_estimate``).

Power used for the prediction (``power_source``): ``model`` = the PropulsionState predicted
battery power (noise-free, follows the flight condition), ``measured`` = V x I of the
samples low-pass filtered with ``power_filter_tau_s``; ``auto`` = model while fresh, else
measured.

Bad input never raises: a sample with an unusable voltage is not used for the update (the
state is predicted with the current if there is one) and the outputs say why
(status_text, DEGRADED); no valid sample for ``stale_timeout_s`` -> STALE, valid false; not
initialised or sigma above ``max_valid_soc_std`` -> INITIALIZING/valid false.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Header
from uav_prop_msgs.msg import (EnduranceEstimate, EstimatorState, MissionPlan, NavigationState,
                               PlanForecast, PropulsionState)

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.ekf import ESTIMATOR_SPECS, BatteryEKF, EstimatorConfig
from ..battery.ekf_adaptive import ADAPTIVE_SPECS, AdaptiveBatteryEKF, AdaptiveConfig
from ..config import ConfigError, config_dir
from ..battery.endurance import endurance_quasi_steady, range_m
from ..endurance_power import EndurancePower
from ..forecast.processor import battery_estimate_of
from ..faults import IMPLAUSIBLE, SIGN_FLIP, CurrentCheck, CurrentSettings, SwapDetector
from ..input_checks import (DUPLICATE, JUMP_BACK, JUMP_FORWARD, LEVEL_ERROR, LEVEL_OK,
                            LEVEL_STALE, LEVEL_WARN, OUT_OF_ORDER, DiagEntry, InputMonitor,
                            Limits, StampMonitor, check_battery)
from ..battery.pack import PackError, cells_mismatch, detect_cells
from ..propulsion.powertrain import Powertrain
from ..state_store import Snapshot, config_hash, load_state, save_state
from . import conversions as cv
from . import topics
from .diagnostics import DiagnosticsPublisher
from .estimator_params import DYNAMIC, NODE_NAME, PARAMS
from .estimator_faults import FaultHooks
from .forecast_io import PlanForecastHook
from .pack_params import node_pack
from .params import declare_all, run_node, validate_all
from .validation import attach_parameter_validation

NAN = math.nan
MAX_GAP_SUBSTEPS = 200       # an input gap is predicted in at most this many sub-steps
GAP_CURRENT_REL_STD = 0.1    # 1-sigma of the held current during a gap, relative
POWERTRAIN_FILES = ("aircraft.yaml", "propeller.yaml", "motor.yaml", "esc.yaml")
LONG_GAP_S = 60.0            # a gap this long may hide a landing: its load is unknown
RC_SETTLE_S = 60.0           # its last minute predicted with the current after it (RC states)
MODEL_CURRENT_REL_STD = 0.1  # 1-sigma of the model's predicted current, relative, and its
MODEL_CURRENT_CORR_S = 60.0  # correlation time (q_b variance grows as a random walk)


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


@dataclass
class Outputs:
    """What the processor asks the node to publish for one input (None = nothing)."""

    estimator_state: EstimatorState | None = None
    endurance: EnduranceEstimate | None = None
    battery_estimate: BatteryState | None = None
    plan_forecast: PlanForecast | None = None


class EstimatorProcessor(FaultHooks):
    """BatteryState (+ PropulsionState) in -> EstimatorState / EnduranceEstimate / BatteryState."""

    def __init__(self, params: dict | None = None, wall_clock=time.time):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.forecast = PlanForecastHook(self.p)
        self.cfg = EstimatorConfig.from_dict({k: self.p[k] for k in ESTIMATOR_SPECS})
        self.adaptive = bool(self.p["adapt_parameters"])
        self.acfg = AdaptiveConfig.from_mapping({k: self.p[k] for k in ADAPTIVE_SPECS},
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

    def _configure_pack(self, cells_series: int | None) -> None:
        """Everything that depends on the pack: the nameplate's circuit (``cells_series``
        overrides a nameplate count of 0, once detected), the plausibility limits, the swap
        detector, the level-flight powertrain on the same pack, the state-file hash."""
        self.params = node_pack(self.p, self.p["battery_file"], cells_series)
        self.circuit = BatteryCircuit(self.params)
        self._capacity_nominal_ah = self.params.c_max_c / 3600.0
        self.limits = Limits(self.params.cells_series, self.p["min_cell_voltage_v"],
                             self.p["max_cell_voltage_v"], self.p["max_abs_current_a"])
        self.swap = SwapDetector(self.params.cells_series, self.cfg.rest_current_threshold_a,
                                 self.p["swap_step_v_per_cell"])
        self.power = EndurancePower(self._powertrain(), self.p["endurance_power_tau_s"])
        self._cfg_hash = config_hash(self.params.as_dict(),
                                     {k: self.p[k] for k in ESTIMATOR_SPECS
                                      if k not in DYNAMIC},
                                     {"adapt_parameters": self.adaptive,
                                      **(self.acfg.as_dict() if self.adaptive else {})})

    def _powertrain(self) -> Powertrain | None:
        """The level-flight powertrain on this pack; None (endurance from the filtered
        measured power, said in powertrain_message) only when the aircraft files are not
        there at all. A file that is there but broken refuses the start (ConfigError with
        the file and key): a typo must not silently turn the model off."""
        try:
            d = Path(self.p["config_dir"]) if self.p["config_dir"] else config_dir()
        except ConfigError as exc:
            self.powertrain_message = f"no aircraft configuration ({exc})"
            return None
        missing = [f for f in POWERTRAIN_FILES if not (d / f).is_file()]
        if missing:
            self.powertrain_message = (f"no {', '.join(missing)} in {d}: endurance from the "
                                       "filtered measured power")
            return None
        self.powertrain_message = ""
        return Powertrain.from_config(d, battery=self.params)

    def _detect_cells(self, msg: BatteryState) -> bool:
        """pack_cells_series 0: the cell count from the first voltage, at rest (|current| below
        rest_current_threshold_a, or not measured) as it is, under load compensated by
        |I| R_DC of the nameplate pack of that count; True once known. Until then every
        sample is held back with the reason."""
        v, i = float(msg.voltage), float(msg.current)
        if not cv.finite(v):
            self._notes.append("waiting for a voltage to detect the cell count "
                               "(pack_cells_series 0)")
            return False
        measured = cv.finite(i) and i != self.limits.ros_current_sentinel_a
        try:
            cells = detect_cells(v, self.p["pack_chemistry"])
            if measured and abs(i) >= self.cfg.rest_current_threshold_a:
                r_dc = BatteryCircuit(node_pack(self.p, self.p["battery_file"],
                                                cells)).dc_resistance_ohm()
                cells = detect_cells(v + abs(i) * r_dc, self.p["pack_chemistry"])
        except PackError as exc:
            self._notes.append(f"pack misconfigured: {exc}")
            return False
        self._cells_pending = False
        self.pack_message = f"detected {cells}S from a rest voltage of {v:.2f} V"
        if self.resumed and self._resume_pending is not None and \
                cells == self.params.cells_series:
            return True     # the resumed state's pack: keep it (the gate checks the sample)
        if self.resumed:
            self.resumed, self._resume_pending = False, None
            self.state_message += f"; dropped: the pack is {cells}S"
        self._configure_pack(cells)
        self._fresh_state()
        return True

    def _make_filter(self, soc0: float | None):
        if self.adaptive:
            return AdaptiveBatteryEKF(self.circuit, self.cfg, self.acfg, soc0)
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
    def on_propulsion(self, msg: PropulsionState, t_s: float,
                      arrival_s: float | None = None) -> None:
        """Remember the model's predicted current, power and speed. ``t_s`` = receive time on
        the node clock; ``arrival_s`` = receive time on the steady clock (rates and
        staleness; default ``t_s``, as offline)."""
        t = cv.header_time_s(msg, t_s)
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
        speed = gs if cv.finite(gs) and gs >= 0.0 else v
        if cv.finite(i, p, speed) and abs(i) <= self.p["max_abs_current_a"]:
            self._model = (t, float(i), float(p), float(speed))
            if cv.finite(v, msg.flight.altitude_m):
                self._flight = (t, float(v), float(msg.flight.altitude_m))
            self.power.update_actual(float(p), t)
            self.forecast.on_flight(float(v), float(msg.flight.climb_rate_mps),
                                    float(msg.flight.altitude_m))
            self.prop_in.accept(arr)
        else:
            self.prop_in.reject("non-finite or absurd model current/power")

    def on_battery(self, msg: BatteryState, t_s: float,
                   arrival_s: float | None = None) -> Outputs:
        """One EKF step per measured sample; never raises. ``t_s`` = receive time on the
        node clock (the stamp when the header has none; compared with the stamps),
        ``arrival_s`` = receive time on the steady clock, which rates and staleness are
        judged on (default ``t_s``: offline, the bag's receive time)."""
        self._arrival = t_s if arrival_s is None else arrival_s
        try:
            return self._on_battery(msg, t_s)
        except Exception as exc:  # last line of defence: reset, say so, publish invalid
            self.internal_errors += 1     # a bug: counted, ERROR diagnostic, soak/fuzz need 0
            self.reset(f"internal error {type(exc).__name__}: {exc}")
            self._notes = [f"estimator reset after internal error: {exc}"]
            t = cv.header_time_s(msg, t_s)
            return self._outputs(t if math.isfinite(t) else t_s, force=True)

    def _on_battery(self, msg: BatteryState, t_s: float) -> Outputs:
        self.samples += 1
        t = cv.header_time_s(msg, t_s)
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
        r = check_battery(msg.voltage, msg.current, self.limits)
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
            v = float(msg.voltage)
            wrong_pack = cells_mismatch(v, self.params.cells_series) if cv.finite(v) and \
                v > 0.0 else ""
            self._notes.append(f"rejected battery sample: {wrong_pack or r.voltage_reason}")
            self._input_bad = True
            if self.ekf.initialized and current is not None and self._t_batt is not None:
                self._predict_to(t, current)
                self.ekf._publish()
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
    def _guard(self, t: float) -> None:
        """State finite, SOC sane and P symmetric positive definite, else reset the filter."""
        e = self.ekf
        if not e.initialized:
            return
        why = ""
        P = e._P
        vals = list(e._xs) + [v for row in P for v in row]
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
            self.ekf = self._make_filter(None)
            self._t_batt = None
            self._notes.append(f"EKF re-initialised ({why})")

    def covariance_min_eigenvalue(self) -> float:
        return min_eigenvalue(self.ekf._P) if self.ekf.initialized else NAN

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        """Input rates/staleness, EKF innovation statistics and rejections, resets, state."""
        out = []
        for mon, what in ((self.batt_in, "battery input"), (self.prop_in, "propulsion input")):
            if mon is self.prop_in and not mon.received:   # battery-only: nothing is missing
                out.append(DiagEntry(what, LEVEL_OK, "none received: battery-only, power from "
                                     "the measured V x I", mon.summary(now_s)))
                continue
            stale = mon.is_stale(now_s)
            lvl = LEVEL_STALE if stale else (LEVEL_WARN if mon.last_reason and
                                             mon.rejected > 0 and not mon.accepted
                                             else LEVEL_OK)
            msg = (f"silent {mon.silence_s(now_s):.2f} s (> {mon.stale_factor:g} x "
                   f"{mon.period_s:.3g} s)" if stale else f"{mon.rate_hz():.1f} Hz")
            out.append(DiagEntry(what, lvl, msg, mon.summary(now_s)))
        e = self.ekf
        st = self.batt_stamps.counts
        emin = self.covariance_min_eigenvalue()
        ekf_lvl = LEVEL_OK if e.initialized else LEVEL_WARN
        held = e.initialized and e.mismatch_held and \
            self._soc_sigma() > self.p["max_valid_soc_std"]   # what makes outputs not valid
        if self.nan_guard_hits or e.model_mismatch or held:
            ekf_lvl = max(ekf_lvl, LEVEL_WARN)
        ekf_msg = f"SOC {e.soc:.3f} +/- {e.soc_sigma:.3f}" if e.initialized else "not initialised"
        if e.model_mismatch:
            ekf_msg += f"; model mismatch: NIS={e.nis_mean:.1f}"
        elif held:
            ekf_msg += (f"; model mismatch seen (peak NIS {e.monitor.peak_nis_mean:.1f}): "
                        "SOC sigma held")
        out.append(DiagEntry("ekf", ekf_lvl, ekf_msg, {
                                 "soc": e.soc if e.initialized else NAN,
                                 "soc_std": e.soc_sigma if e.initialized else NAN,
                                 "innovation_v": e.innovation_v,
                                 "innovation_std_v": math.sqrt(e.innovation_var_v2)
                                 if e.innovation_var_v2 > 0 else NAN,
                                 "nis": e.nis, "gate_sigma": self.cfg.gate_sigma,
                                 "updates": e.n_updates, "gate_rejected": e.n_rejected,
                                 "gate_forced_accepts": e.n_forced,
                                 "covariance_min_eigenvalue_c2": emin,
                                 "filter_resets": self.filter_resets,
                                 "current_source": self._source or "none",
                                 "current_from_model_samples": self.current_fallbacks,
                                 "nis_mean": e.nis_mean, "model_mismatch": e.model_mismatch,
                                 "mismatch_soc_sigma": e.mismatch_soc_sigma,
                                 "mismatch_moved_soc": e.monitor.moved_soc,
                                 "consider_scale": NAN if self.adaptive else e.consider.scale,
                                 "adapt_parameters": self.adaptive,
                                 "capacity_ah": self.capacity_ah,
                                 "resistance_scale": self.resistance_scale,
                                 "voltage_bias_v": e.voltage_bias_v if self.adaptive and
                                 e.initialized else NAN,
                                 "measurement_noise_v": e.measurement_noise_v if self.adaptive
                                 else self.cfg.measurement_noise_v,
                                 "pack": f"{self.params.cells_series}S "
                                         f"{self.params.capacity_ah:g} Ah "
                                         f"{self.p['pack_chemistry']}"
                                         + (f" ({self.pack_message})" if self.pack_message
                                            else ""),
                             }))
        out.append(self._faults_diag())
        t_lvl = LEVEL_WARN if self.resets or st[OUT_OF_ORDER] or st[DUPLICATE] else LEVEL_OK
        t_msg = f"{self.resets} resets" + (f" (last: {self.last_reset_reason})"
                                           if self.last_reset_reason else "")
        if self.internal_errors:
            t_lvl = LEVEL_ERROR
            t_msg = f"{self.internal_errors} internal error(s) (a bug: please report); " + t_msg
        off = self.stamp_offset_s
        if math.isfinite(off) and abs(off) > self.p["stamp_clock_tolerance_s"]:
            t_lvl = LEVEL_WARN
            t_msg = (f"stamps differ from the node clock by {off:+.1f} s (bag without --clock, "
                     "use_sim_time without /clock, or unsynchronised clocks); staleness is "
                     "judged on arrival; " + t_msg)
        out.append(DiagEntry("time", t_lvl, t_msg, {
                                 "duplicate_stamps": st[DUPLICATE],
                                 "out_of_order_stamps": st[OUT_OF_ORDER],
                                 "time_jumps_back": st[JUMP_BACK],
                                 "time_jumps_forward": st[JUMP_FORWARD],
                                 "resets": self.resets,
                                 "internal_errors": self.internal_errors,
                                 "stamp_minus_clock_s": off,
                                 "stamp_clock_mismatches": self.stamp_offset_reports,
                             }))
        s_lvl = LEVEL_ERROR if self.state_save_failures else LEVEL_OK
        out.append(DiagEntry("state_file", s_lvl, self.state_message or
                             (self.p["state_file"] or "persistence off"), {
                                 "state_file": self.p["state_file"], "resumed": self.resumed,
                                 "saves": self.state_saves,
                                 "save_failures": self.state_save_failures}))
        return out

    # ------------------------------------------------------------------ parameters
    def set_params(self, changes: dict) -> tuple[bool, str]:
        """Apply validated runtime changes (keys of DYNAMIC); (False, reason) to refuse."""
        new = dict(self.p)
        new.update(changes)
        bad = [k for k in changes if k not in DYNAMIC]
        if bad:
            return False, f"{NODE_NAME}: {bad} read-only at runtime; restart the node"
        try:
            checked = validate_all(NODE_NAME, PARAMS, new)
        except ValueError as exc:
            return False, str(exc)
        self.p = checked
        self.cfg = replace(self.cfg, **{k: checked[k] for k in ESTIMATOR_SPECS
                                        if k in changes})
        e = self.ekf
        e.config = self.cfg
        e._gate2 = self.cfg.gate_sigma ** 2
        e.monitor.cap = 4.0 * self.cfg.gate_sigma ** 2   # the NIS clip follows the gate
        self.power.set_tau(checked["endurance_power_tau_s"])
        return True, ""

    # ------------------------------------------------------------------ persistence
    def snapshot(self) -> Snapshot | None:
        e = self.ekf
        if not e.initialized:
            return None
        if self.adaptive:   # AdaptiveBatteryEKF.N_STATES states (STATE_NAMES) and its P
            x, P = [float(v) for v in e.x], [[float(v) for v in r] for r in e.P]
        else:
            x, P = [float(v) for v in e._xs], [[float(v) for v in r] for r in e._P]
        return Snapshot(self._cfg_hash, self._t_batt if self._t_batt is not None else NAN,
                        e.soc, x, P,
                        adapted={"capacity_ah": self.capacity_ah,
                                 "capacity_scale": self.capacity_ah / self._capacity_nominal_ah,
                                 "resistance_scale": self.resistance_scale},
                        extra={"power": self.power.state(), "updates": e.n_updates,
                               "rejected": e.n_rejected,
                               **({} if self.adaptive else
                                  {"uncertainty": e.uncertainty_state()})})

    def _maybe_save(self, t: float) -> None:
        if not self.p["state_file"] or t - self._t_saved < self.p["state_save_period_s"]:
            return
        self._t_saved = t
        snap = self.snapshot()
        if snap is None:
            return
        try:
            save_state(self.p["state_file"], snap, self.wall_clock())
            self.state_saves += 1
        except OSError as exc:
            self.state_save_failures += 1
            self.state_message = f"saving {self.p['state_file']} failed: {exc}"

    def _resume(self) -> None:
        snap, why = load_state(self.p["state_file"], self._cfg_hash,
                               self.p["state_max_age_s"], self.wall_clock())
        if snap is None:
            self.state_message = why
            return
        n = AdaptiveBatteryEKF.N_STATES if self.adaptive else 3
        if len(snap.x) != n:
            self.state_message = (f"state file {self.p['state_file']} holds {len(snap.x)} "
                                  f"states, this filter has {n} (adapt_parameters "
                                  f"{self.adaptive}): ignored")
            return
        if self.adaptive:
            ad = snap.adapted
            x = list(snap.x)
            x[3] = float(ad.get("capacity_scale", x[3]))
            x[4] = float(ad.get("resistance_scale", x[4]))
            self.ekf.set_state(x, snap.P)
        else:
            self.ekf.set_state(snap.x, snap.P)
            why = self.ekf.restore_uncertainty(snap.extra.get("uncertainty"))
        self.power.restore(snap.extra.get("power", {}), 0.0)
        self._resume_pending = (float(snap.stamp_s), self.wall_clock() - snap.saved_wall_s)
        self.resumed = True
        self.state_message = (f"resumed from {self.p['state_file']}: SOC {snap.soc:.3f}, "
                              f"saved {self.wall_clock() - snap.saved_wall_s:.0f} s ago")
        if not self.adaptive and why:
            self.state_message += f"; {why}: SOC sigma from the filter covariance only"

    # ------------------------------------------------------------------ internals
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
            e.predict(current, dt, publish=False)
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
            e.predict(i_hold if k < k_now else current, h, publish=False)
        var += (GAP_CURRENT_REL_STD * abs(i_hold) * dt) ** 2
        P = e._P
        e._P = ((P[0][0] + var, P[0][1], P[0][2]), P[1], P[2])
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
                    self._reinit_pack("current sign flip detected")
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
                self.power.update_flight(self._flight[1], self._flight[2], self.ekf._xs,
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
            qb, qcp, qcs = e._xs
            sig_q = e.qb_sigma_c
        lo_q, hi_q = c._qb_of_soc(0.0), c._qb_of_soc(1.0)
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

    # ------------------------------------------------------------------ forecast
    def on_plan(self, msg: MissionPlan, t_s: float) -> None:
        """A (new) mission plan: the forecast follows it (forecast_io.PlanForecastHook)."""
        self.forecast.on_plan(msg, t_s)

    def on_navigation(self, msg: NavigationState, t_s: float) -> None:
        self.forecast.on_navigation(msg, t_s)

    def _plan_forecast(self, t: float, end: EnduranceEstimate) -> PlanForecast | None:
        """Every forecast_period_s a PlanForecast; the endurance message says which forecast
        it carries (plan / learnt_load: endurance and bounds from it; present_power: as
        computed above)."""
        bat = None
        if self.ekf.initialized and end is not None and end.valid:
            bat = battery_estimate_of(self.ekf, self.circuit, self.p["capacity_rel_std"],
                                      self.p["resistance_rel_std"])
        return self.forecast.step(t, self.power.powertrain, bat, self.cfg.reserve_soc,
                                  end.power_draw_w if end is not None else NAN, end)

    def _status(self, t: float) -> tuple[int, bool, list[str]]:
        E = EnduranceEstimate
        notes = list(self._notes)
        if not self.ekf.initialized:
            return E.STATUS_INITIALIZING, False, notes + ["waiting for a first valid sample"]
        if t - self._t_valid > self._stale_timeout_s():
            return E.STATUS_STALE, False, notes + [
                f"no valid battery sample for {t - self._t_valid:.1f} s"]
        if self.batt_in.is_stale(self._arrival):
            return E.STATUS_STALE, False, notes + [
                f"battery input stale ({self.batt_in.silence_s(self._arrival):.2f} s > "
                f"{self.batt_in.stale_factor:g} x {self.batt_in.period_s:.3g} s)"]
        if self._pack_fault:
            return E.STATUS_DEGRADED, False, notes + [f"pack fault: {self._pack_fault}"]
        sigma = self._soc_sigma()
        if sigma > self.p["max_valid_soc_std"]:
            if self.ekf.mismatch_held:   # widened by a model mismatch, not converging
                return E.STATUS_DEGRADED, False, notes + [
                    f"model mismatch: NIS={self.ekf.nis_mean:.1f} (peak "
                    f"{self.ekf.monitor.peak_nis_mean:.1f} > "
                    f"{self.cfg.nis_mismatch_threshold:g}): SOC sigma {sigma:.3f} > "
                    f"{self.p['max_valid_soc_std']:g}, not valid"]
            return E.STATUS_INITIALIZING, False, notes + [
                f"converging (SOC sigma {sigma:.3f})"]
        status = E.STATUS_OK
        if self._v_offset:
            notes.append(f"voltage offset +{self._v_offset:.2f} V found (above the full-charge "
                         "OCV): subtracted, pack assumed full at that sample")
            status = E.STATUS_DEGRADED
        if self.ekf.model_mismatch:
            notes.append(f"model mismatch: NIS={self.ekf.nis_mean:.1f} (> "
                         f"{self.cfg.nis_mismatch_threshold:g}); SOC sigma inflated")
            status = E.STATUS_DEGRADED
        if self._source == "model":
            notes.append(f"current from model ({self._current_note or 'not measured'})")
            status = E.STATUS_DEGRADED
        if self._notes:
            status = E.STATUS_DEGRADED
        return status, True, notes

    def _estimator_state(self, t: float) -> EstimatorState:
        """One per battery sample: built directly (cv.new_message), NaN where not known."""
        e = self.ekf
        if e.initialized:
            (qb, qcp, qcs), P = e._xs, e._P
            xs = (float(qb), float(qcp), float(qcs))
            cov = [float(v) for row in P for v in row]
            inn, nis = e.innovation_v, e.nis
            inn_std = math.sqrt(e.innovation_var_v2) if e.innovation_var_v2 > 0 else NAN
        else:
            xs, cov, inn, inn_std, nis = (NAN, NAN, NAN), [NAN] * 9, NAN, NAN, NAN
        return cv.new_message(
            EstimatorState, header=Header(stamp=cv.s_to_stamp(t), frame_id=self.p["frame_id"]),
            qb_c=xs[0], qcp_c=xs[1], qcs_c=xs[2], covariance=cov,
            capacity_ah=self.capacity_ah, resistance_scale=self.resistance_scale,
            measured_voltage_v=self._v_meas, predicted_voltage_v=self._v_pred,
            innovation_v=inn, innovation_std_v=inn_std, nis=nis,
            discharge_current_a=self._i_used, current_source=self._source,
            updates=e.n_updates, rejected=e.n_rejected)

    def _endurance(self, t: float) -> EnduranceEstimate:
        m = cv.nan_fill(EnduranceEstimate())
        m.header.stamp = cv.s_to_stamp(t)
        m.header.frame_id = self.p["frame_id"]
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
                    widen = self.cfg.bounds_k_sigma * self.p["capacity_rel_std"]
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
        if not m.valid and status in (EnduranceEstimate.STATUS_OK,
                                      EnduranceEstimate.STATUS_DEGRADED):
            status = EnduranceEstimate.STATUS_INVALID
        m.status = status
        m.status_text = "; ".join(notes) if notes else "ok"
        return m

    def _battery_estimate(self, t: float, end: EnduranceEstimate) -> BatteryState:
        soc = end.soc if self.ekf.initialized else NAN
        m = cv.make_battery_state(t, self._v_meas, self._i_used, soc, self.capacity_ah,
                                  self.params.capacity_ah, self.params.cells_series,
                                  frame_id=self.p["frame_id"], location="uav_prop estimate")
        m.present = True
        return m


class EstimatorNode(Node):
    """rclpy wrapper of :class:`EstimatorProcessor`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.proc = EstimatorProcessor(params)
        rel = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_state = self.create_publisher(EstimatorState, topics.ESTIMATOR_STATE, rel)
        self.pub_end = self.create_publisher(EnduranceEstimate, topics.ENDURANCE, rel)
        self.pub_batt = self.create_publisher(BatteryState, topics.BATTERY_ESTIMATE, rel)
        self.pub_forecast = self.create_publisher(PlanForecast, topics.PLAN_FORECAST, rel)
        self.create_subscription(MissionPlan, topics.MISSION_PLAN, self.on_plan,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_subscription(NavigationState, topics.NAVIGATION, self.on_navigation,
                                 topics.sensor_qos())
        self.create_subscription(BatteryState, topics.BATTERY, self.on_battery,
                                 topics.sensor_qos())
        self.create_subscription(PropulsionState, topics.PROPULSION_STATE, self.on_propulsion,
                                 rel)
        self.diag = DiagnosticsPublisher(self, self.proc.diagnostics, self.check_staleness,
                                         monitor_clock=time.monotonic)
        self.create_timer(min(self.proc.p["battery_period_s"], 0.5), self._stale_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        attach_parameter_validation(self, NODE_NAME, PARAMS, self.proc.set_params)
        if params["state_file"]:
            log = self.get_logger().info if self.proc.resumed else self.get_logger().warning
            log(self.proc.state_message)
        if self.proc.powertrain_message:
            self.get_logger().warning(self.proc.powertrain_message)
        init = params["initial_soc"]
        self.get_logger().info(
            f"initial SOC {'from voltage' if math.isnan(init) else f'{init:g}'}, current "
            f"{params['current_source']}, reserve {params['reserve_soc']:g}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_propulsion(self, msg: PropulsionState) -> None:
        self.proc.on_propulsion(msg, self._now_s(), time.monotonic())

    def on_plan(self, msg: MissionPlan) -> None:
        self.proc.on_plan(msg, self._now_s())

    def on_navigation(self, msg: NavigationState) -> None:
        self.proc.on_navigation(msg, self._now_s())

    def _stale_timer(self) -> None:
        self.check_staleness(time.monotonic())   # arrival clock: steady, never sim time

    def check_staleness(self, now_s: float) -> None:
        """Silent battery input: publish invalid outputs (not a frozen last value)."""
        out = self.proc.check_staleness(now_s)
        if out is not None:
            self._publish(out)

    def on_battery(self, msg: BatteryState) -> None:
        self._publish(self.proc.on_battery(msg, self._now_s(), time.monotonic()))

    def _publish(self, out: Outputs) -> None:
        if out.estimator_state is not None:
            self.pub_state.publish(out.estimator_state)
        if out.endurance is not None:
            self.pub_end.publish(out.endurance)
        if out.battery_estimate is not None:
            self.pub_batt.publish(out.battery_estimate)
        if out.plan_forecast is not None:
            self.pub_forecast.publish(out.plan_forecast)


def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
