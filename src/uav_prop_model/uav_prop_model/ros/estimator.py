"""estimator_node: battery EKF, SOC +/- sigma, remaining endurance and range with bounds.

:class:`EstimatorProcessor` (no rclpy Node, no clock) wraps
:class:`~uav_prop_model.battery_ekf.BatteryEKF`:

* every measured ``sensor_msgs/BatteryState`` (``battery``) is one EKF step: predict over
  the time since the previous sample (header stamps; clipped to ``max_dt_s``) with the
  current, update with the terminal voltage. Current: the measured one when it is finite
  (``current_source: auto|measured``), otherwise the propulsion model's predicted current from
  the latest ``PropulsionState`` (``auto|model``; status DEGRADED "current from model").
  One ``EstimatorState`` per sample.
* the first valid sample initialises the filter: SOC = ``initial_soc`` if given (not NaN),
  else from the voltage (rested pack if |I| < rest_current_threshold_a, else corrected for
  the load; see BatteryEKF.initialize), with ``initial_soc_sigma``.
* every ``output_period_s`` of sim time: ``EnduranceEstimate`` (forward simulation of the
  circuit at the present battery power to ``reserve_soc`` or the cut-off voltage, from SOC and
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
from dataclasses import dataclass, fields, replace
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState, PropulsionState

from ..battery import BatteryCircuit, BatteryParams
from ..battery_ekf import ESTIMATOR_SPECS, BatteryEKF, EstimatorConfig
from ..config import config_dir
from ..endurance import forward_endurance, range_m
from ..endurance_power import EndurancePower
from ..input_checks import (DUPLICATE, JUMP_BACK, JUMP_FORWARD, LEVEL_ERROR, LEVEL_OK,
                            LEVEL_STALE, LEVEL_WARN, OUT_OF_ORDER, DiagEntry, InputMonitor,
                            Limits, StampMonitor, check_battery)
from ..powertrain import Powertrain
from ..state_store import Snapshot, config_hash, load_state, save_state
from . import conversions as cv
from . import topics
from .params import Param, declare_all, run_node, validate_all

NODE_NAME = "estimator_node"
NAN = math.nan


def _ekf_params() -> dict[str, Param]:
    """EKF tuning parameters: ranges from battery_ekf.ESTIMATOR_SPECS, defaults from
    EstimatorConfig (= config/estimator.yaml)."""
    defaults = {f.name: f.default for f in fields(EstimatorConfig)}
    out = {}
    for key, spec in ESTIMATOR_SPECS.items():
        d = defaults[key]
        d = int(d) if isinstance(d, int) else float(d)
        out[key] = Param(d, spec.description, spec.unit, spec.min, spec.max)
    return out


PARAMS: dict[str, Param] = {
    "initial_soc": Param(NAN, "initial SOC; NaN = from the first voltage sample", "-",
                         0.0, 1.0, allow_nan=True),
    "current_source": Param("auto", "EKF input current: measured if finite else model (auto), "
                            "measured only, or the propulsion model's prediction only",
                            choices=("auto", "measured", "model")),
    "power_source": Param("auto", "battery power for the endurance prediction: the model's "
                          "prediction while fresh else measured V*I (auto), model, measured",
                          choices=("auto", "model", "measured")),
    "power_filter_tau_s": Param(10.0, "low-pass time constant of the measured power", "s",
                                0.0, 3600.0),
    "output_period_s": Param(0.5, "EnduranceEstimate/BatteryState estimate period (sim time)",
                             "s", 0.01, 3600.0),
    "max_dt_s": Param(1.0, "largest EKF predict step (longer gaps are clipped and flagged)",
                      "s", 0.001, 60.0),
    "model_timeout_s": Param(1.0, "PropulsionState older than this is not used", "s",
                             0.01, 3600.0),
    "stale_timeout_s": Param(2.0, "no valid battery sample for this long -> STALE", "s",
                             0.01, 3600.0),
    "max_valid_soc_std": Param(0.05, "estimates with a larger SOC sigma are flagged not valid",
                               "-", 1e-4, 1.0),
    "capacity_rel_std": Param(0.03, "1-sigma relative uncertainty of the usable capacity "
                              "(ageing, temperature, pack-to-pack); widens the endurance "
                              "bounds by -/+ bounds_k_sigma x this", "-", 0.0, 0.5),
    "battery_file": Param("", "circuit parameter file of the pack; empty = config/battery.yaml"),
    "frame_id": Param("battery", "header.frame_id of the outputs"),
    # ---- hardening (docs/hardening.md)
    "battery_period_s": Param(0.1, "expected period of the measured BatteryState; silent for "
                              "more than 2x -> outputs invalid (STALE)", "s", 0.001, 60.0),
    "propulsion_period_s": Param(0.05, "expected period of PropulsionState; silent for more "
                                 "than 2x -> model current/power not used", "s", 0.001, 60.0),
    "loop_jump_s": Param(1.0, "a stamp this much older than the previous one is a time jump "
                         "back (bag loop, clock reset): the estimator resets", "s", 0.001, 1e6),
    "min_cell_voltage_v": Param(2.0, "battery voltage below cells x this is a sensor fault "
                                "(0 V = PX4 'no reading')", "V", 0.0, 5.0),
    "max_cell_voltage_v": Param(4.5, "battery voltage above cells x this is a sensor fault",
                                "V", 1.0, 10.0),
    "max_abs_current_a": Param(200.0, "|current| beyond this is a sensor fault (current then "
                               "from the model)", "A", 1.0, 10000.0),
    "endurance_power_tau_s": Param(30.0, "low-pass time constant of the level-flight and "
                                   "actual powers used for endurance (climb transients)", "s",
                                   0.0, 3600.0, dynamic=True),
    "config_dir": Param("", "aircraft/propeller/motor/esc/battery.yaml for the level-flight "
                        "power of the endurance prediction; empty = UAV_PROP_CONFIG_DIR"),
    "state_file": Param("", "estimator state file (saved periodically and atomically, resumed "
                        "at start-up); empty = no persistence"),
    "state_max_age_s": Param(600.0, "a state file older than this (wall time) is ignored", "s",
                             0.0, 1e9),
    "state_save_period_s": Param(1.0, "save the state every this much (stamp time)", "s",
                                 0.01, 3600.0),
    **_ekf_params(),
}
DYNAMIC = ("gate_sigma", "reserve_soc", "bounds_k_sigma", "capacity_rel_std",
           "max_valid_soc_std", "endurance_power_tau_s", "output_period_s", "stale_timeout_s",
           "model_timeout_s", "power_filter_tau_s")
for _k in DYNAMIC:
    PARAMS[_k] = replace(PARAMS[_k], dynamic=True)
_NODE_ONLY = [k for k in PARAMS if k not in ESTIMATOR_SPECS]


@dataclass
class Outputs:
    """What the processor asks the node to publish for one input (None = nothing)."""

    estimator_state: EstimatorState | None = None
    endurance: EnduranceEstimate | None = None
    battery_estimate: BatteryState | None = None


class EstimatorProcessor:
    """BatteryState (+ PropulsionState) in -> EstimatorState / EnduranceEstimate / BatteryState."""

    def __init__(self, params: dict | None = None):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        path = Path(self.p["battery_file"]) if self.p["battery_file"] else \
            config_dir() / "battery.yaml"
        self.params = BatteryParams.from_yaml(path)
        self.circuit = BatteryCircuit(self.params)
        self.cfg = EstimatorConfig.from_dict({k: self.p[k] for k in ESTIMATOR_SPECS})
        soc0 = self.p["initial_soc"]
        self.ekf = BatteryEKF(self.circuit, self.cfg, None if math.isnan(soc0) else soc0)
        self.capacity_ah = self.params.c_max_c / 3600.0
        self._t_batt: float | None = None        # stamp of the last sample used
        self._t_valid = -math.inf                # stamp of the last valid voltage
        self._t_out = -math.inf
        self._model: tuple[float, float, float, float] | None = None  # t, I, P, speed
        self._p_meas: float | None = None
        self._v_meas = NAN
        self._v_pred = NAN
        self._i_used = NAN
        self._source = ""
        self._notes: list[str] = []
        self.samples = 0
        self.bad_samples = 0

    # ------------------------------------------------------------------ inputs
    def on_propulsion(self, msg: PropulsionState, t_s: float) -> None:
        """Remember the model's predicted current, power and speed."""
        if not msg.valid:
            return
        i, p = msg.predicted_discharge_current_a, msg.predicted_battery_power_w
        gs, v = msg.flight.ground_speed_mps, msg.flight.airspeed_mps
        speed = gs if cv.finite(gs) and gs >= 0.0 else v
        if cv.finite(i, p):
            self._model = (cv.header_time_s(msg, t_s), float(i), float(p), float(speed))

    def on_battery(self, msg: BatteryState, t_s: float) -> Outputs:
        """One EKF step per measured sample; never raises."""
        self.samples += 1
        t = cv.header_time_s(msg, t_s)
        r = cv.battery_reading(msg)
        self._notes = []
        current, source = self._current(r, t)
        if self._t_batt is not None and t <= self._t_batt:
            self._notes.append("sample not newer than the previous one: ignored")
            return Outputs(self._estimator_state(t))
        if not r.voltage_valid:
            self.bad_samples += 1
            self._notes.append(f"rejected battery sample: {r.reason}")
            if self.ekf.initialized and current is not None:
                self.ekf.predict(current, self._dt(t))
                self._t_batt = t
            return self._outputs(t, force=True)
        if current is None:
            self.bad_samples += 1
            self._notes.append("no usable current (measured NaN, model stale)")
            return self._outputs(t, force=True)
        self._v_meas, self._i_used, self._source = r.voltage_v, current, source
        dt = 0.0
        if self.ekf.initialized:
            dt = self._dt(t)
            self.ekf.predict(current, dt, publish=False)
            c = self.circuit
            self._v_pred = c.internal_voltage_v(self.ekf._xs) - current * c._ri
            self.ekf.update(r.voltage_v, current)
        else:
            self.ekf.initialize(r.voltage_v, current)
            self._v_pred = NAN
        self._t_batt = t
        self._t_valid = t
        self._filter_power(r.voltage_v * current, dt)
        return self._outputs(t)

    # ------------------------------------------------------------------ internals
    def _filter_power(self, p_now: float, dt: float) -> None:
        """First-order low-pass of the measured V*I (time constant power_filter_tau_s)."""
        tau = self.p["power_filter_tau_s"]
        if self._p_meas is None or tau <= 0.0:
            self._p_meas = p_now
        else:
            self._p_meas += min(1.0, dt / tau) * (p_now - self._p_meas)

    def _dt(self, t: float) -> float:
        if self._t_batt is None:
            return 0.0
        dt = t - self._t_batt
        if dt > self.p["max_dt_s"]:
            self._notes.append(f"gap {dt:.2f} s clipped to {self.p['max_dt_s']:g} s")
            dt = self.p["max_dt_s"]
        return dt

    def _model_fresh(self, t: float) -> bool:
        return self._model is not None and abs(t - self._model[0]) <= self.p["model_timeout_s"]

    def _current(self, r: cv.BatteryReading, t: float) -> tuple[float | None, str]:
        mode = self.p["current_source"]
        if mode != "model" and r.current_valid:
            return r.discharge_current_a, "measured"
        if mode != "measured" and self._model_fresh(t):
            return self._model[1], "model"
        return None, ""

    def _power(self, t: float) -> tuple[float, str]:
        mode = self.p["power_source"]
        if mode != "measured" and self._model_fresh(t):
            return self._model[2], "model"
        if mode != "model" and self._p_meas is not None:
            return self._p_meas, "measured"
        return NAN, ""

    def _outputs(self, t: float, force: bool = False) -> Outputs:
        out = Outputs(self._estimator_state(t))
        if force or t - self._t_out >= self.p["output_period_s"] - 1e-9:
            self._t_out = t
            out.endurance = self._endurance(t)
            out.battery_estimate = self._battery_estimate(t, out.endurance)
        return out

    def _status(self, t: float) -> tuple[int, bool, list[str]]:
        E = EnduranceEstimate
        notes = list(self._notes)
        if not self.ekf.initialized:
            return E.STATUS_INITIALIZING, False, notes + ["waiting for a first valid sample"]
        if t - self._t_valid > self.p["stale_timeout_s"]:
            return E.STATUS_STALE, False, notes + [
                f"no valid battery sample for {t - self._t_valid:.1f} s"]
        if self.ekf.soc_sigma > self.p["max_valid_soc_std"]:
            return E.STATUS_INITIALIZING, False, notes + [
                f"converging (SOC sigma {self.ekf.soc_sigma:.3f})"]
        status = E.STATUS_OK
        if self._source == "model":
            notes.append("current from model (not measured)")
            status = E.STATUS_DEGRADED
        if self._notes:
            status = E.STATUS_DEGRADED
        return status, True, notes

    def _estimator_state(self, t: float) -> EstimatorState:
        m = cv.nan_fill(EstimatorState())
        m.header.stamp = cv.s_to_stamp(t)
        m.header.frame_id = self.p["frame_id"]
        e = self.ekf
        if e.initialized:
            m.qb_c, m.qcp_c, m.qcs_c = (float(v) for v in e._xs)
            m.covariance = [float(v) for row in e._P for v in row]
            m.innovation_v = e.innovation_v
            m.innovation_std_v = math.sqrt(e.innovation_var_v2) if e.innovation_var_v2 > 0 \
                else NAN
            m.nis = e.nis
        m.capacity_ah = self.capacity_ah
        m.resistance_scale = 1.0
        m.measured_voltage_v = self._v_meas
        m.predicted_voltage_v = self._v_pred
        m.discharge_current_a = self._i_used
        m.current_source = self._source
        m.updates = e.n_updates
        m.rejected = e.n_rejected
        return m

    def _endurance(self, t: float) -> EnduranceEstimate:
        m = cv.nan_fill(EnduranceEstimate())
        m.header.stamp = cv.s_to_stamp(t)
        m.header.frame_id = self.p["frame_id"]
        m.reserve_soc = self.cfg.reserve_soc
        m.bound_sigma = self.cfg.bounds_k_sigma
        status, valid, notes = self._status(t)
        e = self.ekf
        if e.initialized:
            m.soc, m.soc_std = e.soc, e.soc_sigma
            power, psrc = self._power(t)
            m.power_draw_w = power
            if math.isfinite(power):
                try:
                    res = forward_endurance(self.circuit, e._xs, power, self.cfg.reserve_soc)
                    _, lo, hi = e.endurance_bounds(power)
                    widen = self.cfg.bounds_k_sigma * self.p["capacity_rel_std"]
                    lo, hi = lo * max(0.0, 1.0 - widen), hi * (1.0 + widen)
                    m.endurance_s, m.endurance_lower_s, m.endurance_upper_s = \
                        res.endurance_s, min(lo, res.endurance_s), max(hi, res.endurance_s)
                    m.limit = res.limit
                except Exception as exc:  # keep publishing, say why
                    valid = False
                    notes.append(f"endurance failed: {exc}")
                if psrc == "measured" and self.p["power_source"] == "auto":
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
        m.valid = bool(valid and math.isfinite(m.endurance_s))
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
        self.create_subscription(BatteryState, topics.BATTERY, self.on_battery,
                                 qos_profile_sensor_data)
        self.create_subscription(PropulsionState, topics.PROPULSION_STATE, self.on_propulsion,
                                 rel)
        init = params["initial_soc"]
        self.get_logger().info(
            f"initial SOC {'from voltage' if math.isnan(init) else f'{init:g}'}, current "
            f"{params['current_source']}, reserve {params['reserve_soc']:g}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_propulsion(self, msg: PropulsionState) -> None:
        self.proc.on_propulsion(msg, self._now_s())

    def on_battery(self, msg: BatteryState) -> None:
        out = self.proc.on_battery(msg, self._now_s())
        if out.estimator_state is not None:
            self.pub_state.publish(out.estimator_state)
        if out.endurance is not None:
            self.pub_end.publish(out.endurance)
        if out.battery_estimate is not None:
            self.pub_batt.publish(out.battery_estimate)


def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
