"""propulsion_node: flight condition in, every component's operating point out.

:class:`PropulsionProcessor` (no rclpy Node, no clock) turns each flight-condition input into
one ``uav_prop_msgs/PropulsionState`` by calling :meth:`Powertrain.solve`; :class:`PropulsionNode`
is the thin rclpy wrapper (subscriptions, publisher, parameters).

Battery voltage seen by the ESC:

* no measured battery (or it is older than ``battery_timeout_s``): the processor integrates its
  own battery circuit (as the paper), holding the last predicted current between inputs
  (zero-order hold, step at most ``max_step_s``); the circuit sub-message then carries its
  charges, OCV and SOC.
* measured ``sensor_msgs/BatteryState`` (``use_measured_battery``): the chain is solved for the
  *rested circuit state with the same internal voltage* V_p = V_meas + I R_i (I measured if
  finite, else the last predicted current), so the ESC input voltage is the measured one at the
  measured load; the circuit sub-message's charges/SOC are then NaN (SOC is the estimator's
  job) and ``battery_measured`` is true.

Invalid input (NaN, airspeed out of range, |climb| >= airspeed, altitude outside the ISA
troposphere, a model exception) gives a PropulsionState with ``valid: false``, NaN numbers and
the reason in ``status``; the own battery is not advanced with a made-up current (the last
valid current is held). In ``input_mode: separate`` the airspeed message triggers the output
(climb rate and altitude are the latest values; missing or older than ``separate_timeout_s``
-> invalid).
"""
from __future__ import annotations

import math

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Float64
from uav_prop_msgs.msg import FlightCondition, PropulsionState

from ..powertrain import Powertrain
from . import conversions as cv
from . import topics
from .params import Param, declare_all, run_node, validate_all

NODE_NAME = "propulsion_node"

PARAMS: dict[str, Param] = {
    "input_mode": Param("flight_condition", "input topics: one stamped FlightCondition, or "
                        "airspeed/climb rate/altitude as separate std_msgs/Float64",
                        choices=("flight_condition", "separate")),
    "use_measured_battery": Param(True, "subscribe to the measured sensor_msgs/BatteryState and "
                                  "let the ESC see its voltage"),
    "battery_timeout_s": Param(2.0, "measured battery older than this is ignored (own circuit "
                               "used)", "s", 0.01, 3600.0),
    "initial_soc": Param(1.0, "initial SOC of the node's own battery circuit", "-", 0.0, 1.0),
    "max_step_s": Param(1.0, "largest own-circuit integration step (longer input gaps are "
                        "clipped)", "s", 0.001, 60.0),
    "separate_timeout_s": Param(1.0, "separate mode: climb rate/altitude older than this are "
                                "treated as missing", "s", 0.01, 3600.0),
    "config_dir": Param("", "directory of aircraft/propeller/motor/esc/battery.yaml; empty = "
                        "the package config (UAV_PROP_CONFIG_DIR)"),
}


class PropulsionProcessor:
    """Flight condition (+ optional measured battery) -> PropulsionState. No ROS node inside."""

    def __init__(self, params: dict | None = None, powertrain: Powertrain | None = None):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.pt = powertrain or Powertrain.from_config(self.p["config_dir"] or None)
        self.circuit = self.pt.battery
        self._ri = self.circuit.params.r_i_ohm
        self.x = self.circuit.initial_state(self.p["initial_soc"])
        self._t_last: float | None = None
        self._i_last = 0.0
        self._meas: cv.BatteryReading | None = None
        self._meas_t = -math.inf
        self._sep: dict[str, tuple[float, float]] = {}
        self.inputs = 0
        self.invalid = 0

    # ------------------------------------------------------------------ inputs
    def on_battery(self, msg: BatteryState, t_s: float) -> None:
        """Store a measured battery sample (used by the next flight-condition input)."""
        r = cv.battery_reading(msg)
        if r.voltage_valid:
            self._meas, self._meas_t = r, float(t_s)

    def on_separate(self, kind: str, value: float, t_s: float) -> PropulsionState | None:
        """``kind`` in airspeed|climb_rate|altitude; the airspeed sample returns an output."""
        self._sep[kind] = (float(value), float(t_s))
        if kind != "airspeed":
            return None
        msg = cv.make_flight_condition(t_s, value, math.nan, math.nan)
        stale = []
        for key, field in (("climb_rate", "climb_rate_mps"), ("altitude", "altitude_m")):
            val, t = self._sep.get(key, (math.nan, -math.inf))
            if t_s - t <= self.p["separate_timeout_s"]:
                setattr(msg, field, val)
            else:
                stale.append(key)
        out = self.on_flight_condition(msg, t_s)
        if stale:
            out.status = f"missing/stale {', '.join(stale)}; " + out.status
        return out

    def on_flight_condition(self, msg: FlightCondition, t_s: float) -> PropulsionState:
        """One PropulsionState for one input (never raises)."""
        self.inputs += 1
        t = cv.header_time_s(msg, t_s)
        if msg.header.stamp.sec == 0 and msg.header.stamp.nanosec == 0:
            msg.header.stamp = cv.s_to_stamp(t_s)
        self._advance_own_battery(t)
        fin = cv.flight_from_msg(msg)
        if not fin.valid:
            return self._invalid(msg, fin.reason)
        measured = self._measured_ok(t_s)
        try:
            x = self._measured_equivalent_state() if measured else self.x
            op = self.pt.solve(fin.flight, x)
        except Exception as exc:  # model refused the point: report, never crash
            return self._invalid(msg, f"model error: {exc}")
        out = cv.operating_point_to_msg(op, msg, None if measured else self.x,
                                        None if measured else self.circuit, measured)
        if not out.valid:
            return self._invalid(msg, "non-finite model output")
        self._i_last = op.battery_current_a
        notes = list(op.flags)
        if not math.isnan(fin.air_density_kgpm3):
            notes.append("measured_density_ignored_isa_used")
        out.status = ",".join(notes) if notes else "ok"
        return out

    # ------------------------------------------------------------------ internals
    def _advance_own_battery(self, t: float) -> None:
        if self._t_last is not None and t > self._t_last:
            dt = min(t - self._t_last, self.p["max_step_s"])
            self.x = self.circuit.step(self.x, self._i_last, dt)
        if self._t_last is None or t > self._t_last:
            self._t_last = t

    def _measured_ok(self, t_s: float) -> bool:
        return (self.p["use_measured_battery"] and self._meas is not None
                and t_s - self._meas_t <= self.p["battery_timeout_s"])

    def _measured_equivalent_state(self):
        """Rested circuit state whose internal voltage equals V_meas + I R_i."""
        r = self._meas
        i = r.discharge_current_a if r.current_valid else self._i_last
        vp = r.voltage_v + i * self._ri
        return self.circuit.initial_state(self.circuit.soc_from_rest_voltage(vp))

    def _invalid(self, msg: FlightCondition, reason: str) -> PropulsionState:
        self.invalid += 1
        out = cv.operating_point_to_msg(None, msg)
        out.status = f"invalid: {reason}"
        return out


class PropulsionNode(Node):
    """rclpy wrapper of :class:`PropulsionProcessor`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.proc = PropulsionProcessor(params)
        self.pub = self.create_publisher(PropulsionState, topics.PROPULSION_STATE,
                                         QoSProfile(depth=50,
                                                    reliability=ReliabilityPolicy.RELIABLE))
        sensor = qos_profile_sensor_data
        if params["input_mode"] == "flight_condition":
            self.create_subscription(FlightCondition, topics.FLIGHT_CONDITION,
                                     self.on_flight_condition, sensor)
        else:
            for kind, topic in (("airspeed", topics.AIRSPEED),
                                ("climb_rate", topics.CLIMB_RATE),
                                ("altitude", topics.ALTITUDE)):
                self.create_subscription(Float64, topic,
                                         lambda m, k=kind: self.on_separate(k, m), sensor)
        if params["use_measured_battery"]:
            self.create_subscription(BatteryState, topics.BATTERY, self.on_battery, sensor)
        self.get_logger().info(f"input_mode={params['input_mode']}, measured battery "
                               f"{'on' if params['use_measured_battery'] else 'off'}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_flight_condition(self, msg: FlightCondition) -> None:
        self.pub.publish(self.proc.on_flight_condition(msg, self._now_s()))

    def on_separate(self, kind: str, msg: Float64) -> None:
        out = self.proc.on_separate(kind, msg.data, self._now_s())
        if out is not None:
            self.pub.publish(out)

    def on_battery(self, msg: BatteryState) -> None:
        self.proc.on_battery(msg, self._now_s())


def main(args=None) -> int:
    return run_node(PropulsionNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
