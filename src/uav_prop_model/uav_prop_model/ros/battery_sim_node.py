"""battery_sim: a "true" battery for simulation, measured like a real power module.

:class:`BatterySimProcessor` (no rclpy) integrates the same equivalent circuit as the model
(:class:`~uav_prop_model.battery.circuit.BatteryCircuit`) but with its own, deliberately different
parameters: the pack of ``battery_file`` with the usable charge scaled by ``capacity_scale``
(q_max, C_max and the Cb(SOC) polynomial together, so the OCV-vs-SOC curve is unchanged) and
every resistance (Ri, Rs, Rcp0, Rcp1) scaled by ``resistance_scale``, starting at
``initial_soc``. It is driven by the propulsion model's predicted current (PropulsionState,
positive discharging; zero-order hold between messages, a non-valid message holds the last
valid current) and samples the terminal voltage and current every 1/``rate_hz`` of sim time
with seeded Gaussian noise and ADC quantisation, as ``sensor_msgs/BatteryState`` (ROS sign:
current negative discharging). The noiseless truth (voltage, current, SOC as ``percentage``,
``charge``) goes out on ``sim/battery_truth`` as a BatteryState too, for evaluation only.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import math
from dataclasses import replace

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import PropulsionState

from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from . import conversions as cv
from . import topics
from ..battery.pack_params import PACK_PARAMS, node_pack
from ..params import Param, validate_all
from .params import declare_all, run_node

NODE_NAME = "battery_sim"

PARAMS: dict[str, Param] = {
    "battery_file": Param("", "circuit parameter file (battery: section) the nameplate "
                          "(pack_*) scales; empty = config/battery.yaml, the estimator's"),
    **PACK_PARAMS,
    "capacity_scale": Param(0.97, "usable charge of the true pack relative to battery_file",
                            "-", 0.5, 1.5),
    "resistance_scale": Param(1.10, "all series resistances of the true pack relative to "
                              "battery_file", "-", 0.2, 5.0),
    "initial_soc": Param(1.0, "true initial state of charge (rested pack)", "-", 0.0, 1.0),
    "rate_hz": Param(10.0, "measurement rate in sim time", "Hz", 0.1, 1000.0),
    "voltage_noise_std_v": Param(0.01, "Gaussian voltage noise, 1 sigma", "V", 0.0, 5.0),
    "current_noise_std_a": Param(0.10, "Gaussian current noise, 1 sigma", "A", 0.0, 50.0),
    "voltage_quantum_v": Param(0.01, "voltage ADC resolution (0 = none)", "V", 0.0, 1.0),
    "current_quantum_a": Param(0.02, "current ADC resolution (0 = none)", "A", 0.0, 10.0),
    "publish_current": Param(True, "publish the measured current (false: NaN, as a "
                             "voltage-only monitor)"),
    "seed": Param(42, "noise generator seed", "-", 0, 2**31 - 1),
    "max_step_s": Param(1.0, "largest integration step (longer input gaps are clipped)",
                        "s", 0.001, 60.0),
    "max_gap_s": Param(5.0, "an input gap longer than this restarts the sample grid at the new "
                       "stamp (no flood of back-filled samples)", "s", 0.01, 3600.0),
    "max_current_a": Param(200.0, "|current| taken from PropulsionState is clipped to this",
                           "A", 1.0, 10000.0),
    "frame_id": Param("battery", "header.frame_id of the BatteryState messages"),
}


def true_battery_params(base: BatteryParams, capacity_scale: float,
                        resistance_scale: float) -> BatteryParams:
    """``base.aged(capacity_scale, resistance_scale)`` (usable charge x capacity_scale, OCV
    curve kept; resistances x resistance_scale) with ``capacity_ah`` x capacity_scale too
    (the true pack's capacity, published as BatteryState.capacity)."""
    return replace(base.aged(capacity_scale, resistance_scale),
                   capacity_ah=base.capacity_ah * capacity_scale)


class BatterySimProcessor:
    """PropulsionState in -> (measured, truth) BatteryState pairs out, on a fixed sim-time grid."""

    def __init__(self, params: dict | None = None):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.base = node_pack(self.p, self.p.battery_file)
        self.params = true_battery_params(self.base, self.p.capacity_scale,
                                          self.p.resistance_scale)
        self.circuit = BatteryCircuit(self.params)
        self.x = self.circuit.initial_state(self.p.initial_soc)
        self.rng = np.random.default_rng(self.p.seed)
        self.period_s = 1.0 / self.p.rate_hz
        self.t: float | None = None       # time of the state x
        self.next_sample_s: float | None = None
        self.current_a = 0.0
        self.held = 0                     # inputs whose current was not usable
        self.out_of_order = 0             # inputs older than the state: ignored
        self.gaps = 0                     # gaps > max_gap_s: sample grid restarted

    @property
    def soc(self) -> float:
        return self.circuit.soc(self.x)

    def on_propulsion(self, msg: PropulsionState, t_s: float) -> list[tuple[BatteryState,
                                                                          BatteryState]]:
        """Advance to the message time with the previous current, emitting due samples."""
        t_new = cv.header_time_s(msg, t_s)
        out = []
        if not math.isfinite(t_new):
            self.held += 1
            return out
        if self.t is None:
            self.t = t_new
            self.next_sample_s = t_new
        if t_new < self.t - 1e-9:         # older than the state (replay, foreign graph)
            self.out_of_order += 1
            return out
        if t_new - self.t > self.p.max_gap_s:
            self.gaps += 1
            self._advance_to(t_new)       # one clipped step, then a fresh sample grid
            self.next_sample_s = t_new
        while self.next_sample_s <= t_new + 1e-9:
            self._advance_to(self.next_sample_s)
            sample = self._sample(self.next_sample_s)
            if sample is not None:
                out.append(sample)
            self.next_sample_s += self.period_s
        self._advance_to(t_new)
        i = msg.predicted_discharge_current_a
        if msg.valid and math.isfinite(i):
            lim = self.p.max_current_a
            self.current_a = min(max(float(i), -lim), lim)
        else:
            self.held += 1
        return out

    def _advance_to(self, t: float) -> None:
        if t > self.t:
            dt = min(t - self.t, self.p.max_step_s)
            i = self.current_a if self.soc > 0.0 else min(self.current_a, 0.0)  # empty pack
            x = self.circuit.step(self.x, i, dt)
            if all(math.isfinite(v) for v in x):
                self.x = x
            self.t = t

    def _sample(self, t: float) -> tuple[BatteryState, BatteryState] | None:
        v_true = self.circuit.terminal_voltage_v(self.x, self.current_a)
        if not math.isfinite(v_true):
            return None
        v = _quantise(v_true + self.rng.normal(0.0, self.p.voltage_noise_std_v),
                      self.p.voltage_quantum_v)
        i = _quantise(self.current_a + self.rng.normal(0.0, self.p.current_noise_std_a),
                      self.p.current_quantum_a)
        cells = self.params.cells_series
        cap = self.params.capacity_ah
        meas = cv.make_battery_state(t, v, i if self.p.publish_current else math.nan,
                                     design_capacity_ah=self.base.capacity_ah, cells=cells,
                                     frame_id=self.p.frame_id)
        truth = cv.make_battery_state(t, v_true, self.current_a, self.soc, cap,
                                      self.base.capacity_ah, cells, frame_id=self.p.frame_id,
                                      location="simulated truth")
        return meas, truth


def _quantise(v: float, q: float) -> float:
    return round(v / q) * q if q > 0.0 else v


class BatterySimNode(Node):
    """rclpy wrapper of :class:`BatterySimProcessor`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.proc = BatterySimProcessor(params)
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(BatteryState, topics.BATTERY, qos)
        self.truth_pub = self.create_publisher(BatteryState, topics.BATTERY_TRUTH, qos)
        self.create_subscription(PropulsionState, topics.PROPULSION_STATE, self.on_propulsion,
                                 qos)
        self.get_logger().info(
            f"true pack: capacity x{params.capacity_scale:g}, resistance "
            f"x{params.resistance_scale:g}, initial SOC {params.initial_soc:g}")

    def on_propulsion(self, msg: PropulsionState) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        try:
            samples = self.proc.on_propulsion(msg, now)
        except Exception as exc:  # a simulator bug must not take the graph down
            self.get_logger().error(f"battery_sim step failed: {exc}", throttle_duration_sec=5.0)
            return
        for meas, truth in samples:
            self.pub.publish(meas)
            self.truth_pub.publish(truth)


def main(args=None) -> int:
    return run_node(BatterySimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
