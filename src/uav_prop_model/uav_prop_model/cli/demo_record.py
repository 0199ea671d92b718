"""The numbers the demo keeps of a run: truth, measurements and the estimator's outputs.

:class:`RunData` holds them as :class:`Series` and has one handler per topic
(:meth:`RunData.handlers`). The demo feeds it from the publishers themselves
(:meth:`~uav_prop_model.ros.traffic.Traffic.tap`): its metrics are computed on every message
that was published, whatever a subscriber lagging behind a paced run missed (the float32
fields of BatteryState rounded as on the wire).
:class:`Recorder` is the same fed by DDS subscriptions, a node like any other (as
``ros2 bag record`` would be), for the tests that watch the graph from outside.
"""
from __future__ import annotations

from array import array
from typing import Callable

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState, PlanForecast, PropulsionState

from ..ros import conversions as cv
from ..ros import topics
from . import demo_forecast

_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


class Series:
    """Fixed-width rows of floats in one flat ``array('d')``: not tracked by the garbage
    collector (a list of 10^5 tuples made every gen-2 collection slower: the demo lost a third
    of its speed over a mission), cheap to turn into a numpy array."""

    def __init__(self, ncol: int):
        self.ncol = ncol
        self.buf = array("d")

    def append(self, row) -> None:
        self.buf.extend(row)

    def __len__(self) -> int:
        return len(self.buf) // self.ncol

    def __bool__(self) -> bool:
        return len(self.buf) > 0

    def last(self) -> tuple:
        return tuple(self.buf[-self.ncol:])

    def numpy(self) -> np.ndarray:
        return np.frombuffer(self.buf, dtype=float).reshape(-1, self.ncol).copy()


class RunData:
    """The series of one run and the handler of each topic that fills them."""

    TYPES = {topics.BATTERY_TRUTH: BatteryState, topics.BATTERY: BatteryState,
             topics.ENDURANCE: EnduranceEstimate, topics.ESTIMATOR_STATE: EstimatorState,
             topics.PROPULSION_STATE: PropulsionState, topics.BATTERY_ESTIMATE: BatteryState,
             topics.PLAN_FORECAST: PlanForecast}

    def __init__(self):
        self.counts: dict[str, int] = {}
        self.truth, self.meas, self.end = Series(4), Series(3), Series(11)
        self.est, self.prop, self.bat_est = Series(4), Series(8), Series(2)
        self.fc = Series(demo_forecast.COLS)

    def handlers(self) -> dict[str, Callable]:
        """topic (as in :mod:`~..ros.topics`) -> handler(msg), each counting into ``counts``."""
        fns = {topics.BATTERY_TRUTH: self.on_truth, topics.BATTERY: self.on_meas,
               topics.ENDURANCE: self.on_end, topics.ESTIMATOR_STATE: self.on_est,
               topics.PROPULSION_STATE: self.on_prop, topics.BATTERY_ESTIMATE: self.on_bat_est,
               topics.PLAN_FORECAST: lambda m: self.fc.append(demo_forecast.row(m))}
        return {t: self._counted(t, fn) for t, fn in fns.items()}

    def _counted(self, topic, fn):
        def cb(msg):
            self.counts[topic] = self.counts.get(topic, 0) + 1
            fn(msg)
        return cb

    @staticmethod
    def _t(msg) -> float:
        return cv.stamp_to_s(msg.header.stamp)

    def on_truth(self, m):
        self.truth.append((self._t(m), _f32(m.percentage), _f32(m.voltage), -_f32(m.current)))

    def on_meas(self, m):
        self.meas.append((self._t(m), _f32(m.voltage), -_f32(m.current)))

    def on_end(self, m):
        self.end.append((self._t(m), m.soc, m.soc_std, m.endurance_s, m.endurance_lower_s,
                         m.endurance_upper_s, m.range_m, m.power_draw_w, float(m.valid),
                         m.reserve_soc, m.bound_sigma))

    def on_est(self, m):
        self.est.append((self._t(m), m.measured_voltage_v, m.predicted_voltage_v,
                         m.innovation_v))

    def on_prop(self, m):
        self.prop.append((self._t(m), m.propeller.efficiency, m.motor.efficiency,
                          m.esc.efficiency, m.overall_efficiency, m.esc.input_voltage_v,
                          m.predicted_battery_power_w, float(m.valid)))

    def on_bat_est(self, m):
        self.bat_est.append((self._t(m), _f32(m.percentage)))


def _f32(x: float) -> float:
    """A BatteryState field as it goes over the wire (float32): a message tapped from its
    publisher gives the numbers a subscriber would get."""
    return float(np.float32(x))


class Recorder(RunData, Node):
    """:class:`RunData` filled by subscriptions to the graph's outputs."""

    def __init__(self, **kwargs):
        RunData.__init__(self)
        Node.__init__(self, "demo_recorder", **kwargs)
        for topic, fn in self.handlers().items():
            self.create_subscription(self.TYPES[topic], topic, fn, _QOS)
