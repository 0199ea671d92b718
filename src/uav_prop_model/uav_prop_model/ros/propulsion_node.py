"""propulsion_node: the ROS wrapper of the propulsion model (flight condition -> every
component's operating point, the predicted battery current and power).

The model run is ROS-free:
:class:`~uav_prop_model.estimation.propulsion_processor.PropulsionProcessor` (see its module
docstring for the battery voltage the ESC sees, invalid inputs, the separate input mode).
Here:

* :class:`PropulsionMsgProcessor` -- that processor fed and read in ROS messages
  (``conversions.py``): what the node, the bag runner and the message-level tests run;
* :class:`PropulsionNode` -- parameters declared up front, the subscriptions, one publisher,
  the steady-clock staleness timer and ``/diagnostics``.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Float64
from uav_prop_msgs.msg import FlightCondition, PropulsionState

from ..estimation.propulsion_processor import NODE_NAME, PARAMS, PropulsionProcessor
from ..estimation.results import PropulsionPrediction
from ..propulsion.powertrain import Powertrain
from . import conversions as cv
from . import topics
from .diagnostics import DiagnosticsPublisher, ScheduledClock
from .params import declare_all, run_node
from .validation import attach_parameter_validation

__all__ = ["PropulsionMsgProcessor", "PropulsionNode", "NODE_NAME", "PARAMS", "main"]


class PropulsionMsgProcessor:
    """:class:`PropulsionProcessor` (``core``) with ROS messages in and out."""

    def __init__(self, params: dict | None = None, powertrain: Powertrain | None = None):
        self.core = PropulsionProcessor(params, powertrain)

    def _msg(self, out: PropulsionPrediction, flight_msg: FlightCondition) -> PropulsionState:
        return cv.propulsion_msg(out, flight_msg, self.core.circuit)

    def on_flight_condition(self, msg: FlightCondition, t_s: float,
                            arrival_s: float | None = None) -> PropulsionState:
        sample = cv.flight_sample(msg)
        if math.isnan(sample.stamp_s):      # unstamped: the output carries the receive time
            msg.header.stamp = cv.s_to_stamp(t_s)
        return self._msg(self.core.on_flight_condition(sample, t_s, arrival_s), msg)

    def on_separate(self, kind: str, value: float, t_s: float,
                    arrival_s: float | None = None) -> PropulsionState | None:
        out = self.core.on_separate(kind, value, t_s, arrival_s)
        return None if out is None else self._msg(out, cv.flight_msg(out.flight))

    def on_battery(self, msg: BatteryState, t_s: float, arrival_s: float | None = None
                   ) -> None:
        self.core.on_battery(cv.battery_sample(msg), t_s, arrival_s)

    def check_staleness(self, now_s: float) -> PropulsionState | None:
        out = self.core.check_staleness(now_s)
        return None if out is None else self._msg(out, cv.flight_msg(out.flight))


class PropulsionNode(Node):
    """rclpy wrapper of :class:`PropulsionMsgProcessor`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.prop = PropulsionMsgProcessor(params)
        self.proc = self.prop.core
        self.pub = self.create_publisher(PropulsionState, topics.PROPULSION_STATE,
                                         QoSProfile(depth=50,
                                                    reliability=ReliabilityPolicy.RELIABLE))
        self._subscribe(params)
        # inputs judged on the steady clock as far as this node was seen to run
        self.arrival_clock = ScheduledClock(min(self.proc.p.flight_period_s, 0.5),
                                            self.proc.p.flight_period_s)
        self.diag = DiagnosticsPublisher(self, self.proc.diagnostics, self.check_staleness,
                                         monitor_clock=self.arrival_clock.check)
        self.create_timer(self.arrival_clock.period_s, self._stale_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        attach_parameter_validation(self, NODE_NAME, PARAMS, self.proc.set_params)
        self.get_logger().info(f"input_mode={params.input_mode}, measured battery "
                               f"{'on' if params.use_measured_battery else 'off'}")

    def _subscribe(self, params: dict) -> None:
        sensor = topics.sensor_qos()
        if params.input_mode == "flight_condition":
            self.create_subscription(FlightCondition, topics.FLIGHT_CONDITION,
                                     self.on_flight_condition, sensor)
        else:
            for kind, topic in (("airspeed", topics.AIRSPEED),
                                ("climb_rate", topics.CLIMB_RATE),
                                ("altitude", topics.ALTITUDE)):
                self.create_subscription(Float64, topic,
                                         lambda m, k=kind: self.on_separate(k, m), sensor)
        if params.use_measured_battery:
            self.create_subscription(BatteryState, topics.BATTERY, self.on_battery, sensor)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_flight_condition(self, msg: FlightCondition) -> None:
        self.arrival_clock.seen()
        self.pub.publish(self.prop.on_flight_condition(msg, self._now_s(), time.monotonic()))

    def _stale_timer(self) -> None:
        self.check_staleness(self.arrival_clock.check())   # steady, never sim time

    def check_staleness(self, now_s: float) -> None:
        """Silent flight condition: publish an invalid PropulsionState (once per tick)."""
        out = self.prop.check_staleness(now_s)
        if out is not None:
            self.pub.publish(out)

    def on_separate(self, kind: str, msg: Float64) -> None:
        self.arrival_clock.seen()
        out = self.prop.on_separate(kind, msg.data, self._now_s(), time.monotonic())
        if out is not None:
            self.pub.publish(out)

    def on_battery(self, msg: BatteryState) -> None:
        self.arrival_clock.seen()
        self.prop.on_battery(msg, self._now_s(), time.monotonic())


def main(args=None) -> int:
    return run_node(PropulsionNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
