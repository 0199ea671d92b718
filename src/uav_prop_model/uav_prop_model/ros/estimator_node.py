"""estimator_node: the ROS wrapper of the estimator (battery EKF, SOC, endurance, range).

The estimation itself is ROS-free: :class:`~uav_prop_model.estimation.estimator.
EstimatorProcessor` (plain samples in, plain records out; see its module docstring for what
it does). Here:

* :class:`EstimatorMsgProcessor` -- that processor fed and read in ROS messages (the
  conversions of ``conversions.py`` / ``forecast_io.py``, nothing else): what the node, the
  bag runner, the soak test and the message-level tests run;
* :class:`EstimatorNode` -- parameters declared up front, one subscription per input, one
  publisher per output, the steady-clock staleness timer and ``/diagnostics``.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import math
import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import (EnduranceEstimate, EstimatorState, MissionPlan, NavigationState,
                               PlanForecast, PropulsionState)

from ..estimation.estimator import NODE_NAME, PARAMS, EstimatorProcessor, Outputs
from ..params import Settings
from . import conversions as cv
from . import topics
from .diagnostics import DiagnosticsPublisher, ScheduledClock
from .forecast_io import forecast_to_msg, navigation_sample, plan_sample
from .params import declare_all, run_node
from .validation import attach_parameter_validation

__all__ = ["EstimatorMsgProcessor", "EstimatorNode", "MsgOutputs", "NODE_NAME", "PARAMS",
           "main"]


@dataclass
class MsgOutputs:
    """The messages to publish for one input (None = nothing)."""

    estimator_state: EstimatorState | None = None
    endurance: EnduranceEstimate | None = None
    battery_estimate: BatteryState | None = None
    plan_forecast: PlanForecast | None = None


def outputs_to_msgs(out: Outputs) -> MsgOutputs:
    """The processor's records as the node's messages."""
    f = out.plan_forecast
    return MsgOutputs(
        None if out.estimator_state is None else cv.estimator_state_msg(out.estimator_state),
        None if out.endurance is None else cv.endurance_msg(out.endurance),
        None if out.battery_estimate is None else cv.battery_estimate_msg(out.battery_estimate),
        None if f is None else forecast_to_msg(f.output, f.stamp_s))


class EstimatorMsgProcessor:
    """:class:`EstimatorProcessor` (``core``) with ROS messages in and out."""

    def __init__(self, params: dict | None = None, wall_clock=time.time):
        self.core = EstimatorProcessor(params, wall_clock)

    def on_battery(self, msg: BatteryState, t_s: float,
                   arrival_s: float | None = None) -> MsgOutputs:
        return outputs_to_msgs(self.core.on_battery(cv.battery_sample(msg), t_s, arrival_s))

    def on_propulsion(self, msg: PropulsionState, t_s: float,
                      arrival_s: float | None = None) -> None:
        self.core.on_propulsion(cv.propulsion_sample(msg), t_s, arrival_s)

    def on_plan(self, msg: MissionPlan, t_s: float) -> None:
        self.core.on_plan(plan_sample(msg), t_s)

    def on_navigation(self, msg: NavigationState, t_s: float) -> None:
        self.core.on_navigation(navigation_sample(msg), t_s)

    def check_staleness(self, now_s: float) -> MsgOutputs | None:
        out = self.core.check_staleness(now_s)
        return None if out is None else outputs_to_msgs(out)


class EstimatorNode(Node):
    """rclpy wrapper of :class:`EstimatorMsgProcessor`."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.est = EstimatorMsgProcessor(params)
        self.proc = self.est.core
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
        # inputs judged on the steady clock as far as this node was seen to run
        self.arrival_clock = ScheduledClock(min(self.proc.p.battery_period_s, 0.5),
                                            min(self.proc.p.battery_period_s, self.proc.p.propulsion_period_s))
        self.diag = DiagnosticsPublisher(self, self.proc.diagnostics, self.check_staleness,
                                         monitor_clock=self.arrival_clock.check)
        self.create_timer(self.arrival_clock.period_s, self._stale_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        attach_parameter_validation(self, NODE_NAME, PARAMS, self.proc.set_params)
        self._log_start(params)

    def _log_start(self, params: Settings) -> None:
        if params.state_file:
            log = self.get_logger().info if self.proc.resumed else self.get_logger().warning
            log(self.proc.state_message)
        if self.proc.powertrain_message:
            self.get_logger().warning(self.proc.powertrain_message)
        init = params.initial_soc
        self.get_logger().info(
            f"initial SOC {'from voltage' if math.isnan(init) else f'{init:g}'}, current "
            f"{params.current_source}, reserve {params.reserve_soc:g}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_propulsion(self, msg: PropulsionState) -> None:
        self.arrival_clock.seen()
        self.est.on_propulsion(msg, self._now_s(), time.monotonic())

    def on_plan(self, msg: MissionPlan) -> None:
        self.est.on_plan(msg, self._now_s())

    def on_navigation(self, msg: NavigationState) -> None:
        self.est.on_navigation(msg, self._now_s())

    def on_battery(self, msg: BatteryState) -> None:
        self.arrival_clock.seen()
        self._publish(self.est.on_battery(msg, self._now_s(), time.monotonic()))

    def _stale_timer(self) -> None:
        self.check_staleness(self.arrival_clock.check())   # steady, never sim time

    def check_staleness(self, now_s: float) -> None:
        """Silent battery input: publish invalid outputs (not a frozen last value)."""
        out = self.est.check_staleness(now_s)
        if out is not None:
            self._publish(out)

    def _publish(self, out: MsgOutputs) -> None:
        for msg, pub in ((out.estimator_state, self.pub_state), (out.endurance, self.pub_end),
                         (out.battery_estimate, self.pub_batt),
                         (out.plan_forecast, self.pub_forecast)):
            if msg is not None:
                pub.publish(msg)


def main(args=None) -> int:
    return run_node(EstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
