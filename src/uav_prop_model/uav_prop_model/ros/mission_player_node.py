"""mission_player: a mission YAML as a FlightCondition stream, plus the simulation /clock.

:class:`MissionPlayerProcessor` (no rclpy) samples
:class:`~uav_prop_model.forecast.mission.Mission` on a fixed grid t_k = start_time_s +
k / rate_hz and decides when the next tick may go out;
:class:`MissionPlayerNode` publishes ``/clock`` (rosgraph_msgs/Clock) and then the
FlightCondition of each tick, so the rest of the graph can run with ``use_sim_time: true``.
The player itself always runs on the wall clock (it is the clock source).

Pacing (``speed``):

* ``speed > 0``: ``speed`` x real time. A wall timer (period <= 10 ms) publishes every tick
  whose wall deadline has passed, so the average rate is exact even when the timer cannot
  fire at ``rate_hz * speed``. Nobody is waited for (like a real autopilot).
* ``speed = 0``: as fast as possible, **bounded-lead lockstep**. Tick k+1 goes out only when
  (a) the PropulsionState stamped with tick k has arrived (``propulsion_state`` topic), and
  (b) the latest EstimatorState stamp is no more than ``lockstep_max_lead_s`` of sim time
  behind the next tick (only once an estimator has been heard from, so the player also
  works without one). (a) keeps the fast link in step one tick at a time; (b) lets the slower
  10 Hz battery/estimator chain lag by a bounded amount instead of dropping best-effort
  samples. If nothing arrives for ``lockstep_timeout_s`` of wall time the tick goes out
  anyway (counted in ``timeouts``), so a dead node cannot stall the graph. Acks are processed
  in callbacks, a 5 ms wall timer is only the watchdog.

The player stops at the mission end (or ``end_time_s``); ``done`` becomes true.

The plan: the mission as ``uav_prop_msgs/MissionPlan`` (``forecast.plan.plan_from_mission``,
up to ``end_time_s`` -- what will be flown; waypoints from the segments' tracks as
latitude/longitude around ``home_*``), published latched
(transient local) before the first tick and again whenever the active segment changes (with
its index and the time already flown on it). A mission with tracks also gives
``uav_prop_msgs/NavigationState`` (position, home, the mission's wind) at
``navigation_rate_hz``.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header
from uav_prop_msgs.msg import (EstimatorState, FlightCondition, MissionPlan, NavigationState,
                               PropulsionState)

from ..forecast.plan import plan_from_mission
from ..forecast.mission import Mission
from . import conversions as cv
from ..estimation.forecast_hook import latlon_from_local
from .forecast_io import plan_to_msg
from . import topics
from ..params import Param, validate_all
from .params import declare_all, run_node

NODE_NAME = "mission_player"

PARAMS: dict[str, Param] = {
    "mission": Param("docile", "mission to play: a name in config/missions (docile, dynamic) "
                     "or a path to a mission YAML"),
    "rate_hz": Param(20.0, "FlightCondition (and /clock) rate in simulation time", "Hz",
                     0.1, 1000.0),
    "speed": Param(0.0, "simulation speed as a multiple of real time; 0 = as fast as the "
                   "graph keeps up (bounded-lead lockstep)", "x", 0.0, 10000.0),
    "start_time_s": Param(0.0, "mission time of the first tick", "s", 0.0, 1e6),
    "end_time_s": Param(math.nan, "stop at this mission time; NaN = mission end", "s",
                        0.0, 1e6, allow_nan=True),
    "lockstep_max_lead_s": Param(0.5, "speed 0: how far (sim time) the player may run ahead "
                                 "of the latest EstimatorState", "s", 0.0, 60.0),
    "lockstep_timeout_s": Param(2.0, "speed 0: wall time without an ack after which the next "
                                "tick goes out anyway", "s", 0.01, 600.0),
    "autostart": Param(True, "start playing by itself (after waiting up to "
                       "wait_for_subscribers_s for a FlightCondition subscriber)"),
    "wait_for_subscribers_s": Param(5.0, "autostart: wall time to wait for a subscriber",
                                    "s", 0.0, 600.0),
    "frame_id": Param("base_link", "header.frame_id of the FlightCondition messages"),
    "home_latitude_deg": Param(47.397742, "home (mission start) latitude for the plan's "
                               "waypoints and the navigation", "deg", -90.0, 90.0),
    "home_longitude_deg": Param(8.545594, "home (mission start) longitude", "deg",
                                -180.0, 180.0),
    "plan_reserve_soc": Param(math.nan, "reserve SOC the plan must land with; NaN = the "
                              "estimator's", "-", 0.0, 0.9, allow_nan=True),
    "navigation_rate_hz": Param(2.0, "NavigationState rate (missions with tracks)", "Hz",
                                0.1, 100.0),
}


class MissionPlayerProcessor:
    """Tick grid, FlightCondition samples and the lockstep decision. Wall time is passed in."""

    def __init__(self, params: dict | None = None, mission: Mission | None = None):
        self.p = validate_all(NODE_NAME, PARAMS, params)
        self.mission = mission or Mission.from_yaml(self.p.mission)
        end = self.p.end_time_s
        self.end_s = self.mission.duration_s if math.isnan(end) else min(end,
                                                                         self.mission.duration_s)
        self.dt_s = 1.0 / self.p.rate_hz
        self.k = 0
        self.last_tick_s: float | None = None
        self.last_pub_wall_s = -math.inf
        self.ack_propulsion_s = -math.inf
        self.ack_estimator_s: float | None = None
        self.timeouts = 0
        self.plan = plan_from_mission(self.mission, self.p.plan_reserve_soc, self.end_s)
        self.home = (self.p.home_latitude_deg, self.p.home_longitude_deg)
        self.has_position = any(math.isfinite(s.track_rad) for s in self.mission.segments)
        self._plan_seg = -1
        self._t_nav = -math.inf

    def plan_message(self, t_s: float) -> MissionPlan | None:
        """The plan when the active segment at ``t_s`` changed (first call: always)."""
        seg = self.mission.segment_index(min(t_s, self.mission.duration_s))
        if seg == self._plan_seg:
            return None
        self._plan_seg = seg
        el = max(0.0, t_s - self.mission.segments[seg].start_time_s)
        return plan_to_msg(self.plan, t_s, seg, el, self.home)

    def navigation_message(self, t_s: float) -> NavigationState | None:
        """Position/home/wind every 1/navigation_rate_hz (missions with tracks only)."""
        if not self.has_position or t_s - self._t_nav < 1.0 / self.p.navigation_rate_hz - 1e-9:
            return None
        self._t_nav = t_s
        m = self.mission
        n, e = m.position_m(t_s)
        lat, lon = latlon_from_local(self.home, n, e)
        h0 = m.segments[0].start_altitude_m
        return NavigationState(
            header=Header(stamp=cv.s_to_stamp(t_s), frame_id="map"), latitude_deg=lat,
            longitude_deg=lon, altitude_m=m.sample(min(t_s, m.duration_s)).altitude_m,
            home_latitude_deg=self.home[0], home_longitude_deg=self.home[1],
            home_altitude_m=h0, wind_north_mps=m.wind_north_mps, wind_east_mps=m.wind_east_mps,
            wind_std_mps=0.5, landed_state=NavigationState.LANDED_IN_AIR,
            mission_current_item=-1)

    @property
    def n_ticks(self) -> int:
        return int(math.floor((self.end_s - self.p.start_time_s) / self.dt_s + 1e-9)) + 1

    @property
    def done(self) -> bool:
        return self.k >= self.n_ticks

    def tick_time_s(self, k: int) -> float:
        return self.p.start_time_s + k * self.dt_s

    def next_tick(self, wall_s: float) -> FlightCondition | None:
        """The FlightCondition of the next tick (and advance), None when the mission is over."""
        if self.done:
            return None
        t = min(self.tick_time_s(self.k), self.end_s)
        f = self.mission.sample(t)
        self.k += 1
        self.last_tick_s = t
        self.last_pub_wall_s = wall_s
        return cv.make_flight_condition(t, f.airspeed_mps, f.climb_rate_mps, f.altitude_m,
                                        frame_id=self.p.frame_id)

    # ---- lockstep --------------------------------------------------------------
    def _plausible(self, stamp_s: float) -> bool:
        """An ack can only be for a tick already sent (others: a foreign graph, ignored)."""
        return self.last_tick_s is not None and stamp_s <= self.last_tick_s + 1e-6

    def on_propulsion_ack(self, stamp_s: float) -> None:
        if self._plausible(stamp_s):
            self.ack_propulsion_s = max(self.ack_propulsion_s, stamp_s)

    def on_estimator_ack(self, stamp_s: float) -> None:
        if not self._plausible(stamp_s):
            return
        self.ack_estimator_s = stamp_s if self.ack_estimator_s is None else max(
            self.ack_estimator_s, stamp_s)

    def lockstep_ready(self, wall_s: float) -> bool:
        """speed 0: may the next tick go out now?"""
        if self.done:
            return False
        if self.last_tick_s is None:
            return True
        eps = 0.25 * self.dt_s
        ok = self.ack_propulsion_s >= self.last_tick_s - eps
        if ok and self.ack_estimator_s is not None:
            ok = self.tick_time_s(self.k) - self.ack_estimator_s <= \
                self.p.lockstep_max_lead_s + eps
        if ok:
            return True
        if wall_s - self.last_pub_wall_s > self.p.lockstep_timeout_s:
            self.timeouts += 1
            return True
        return False

    def ticks_due(self, wall_elapsed_s: float) -> int:
        """speed > 0: how many ticks should have been published after this wall time."""
        return min(self.n_ticks, int(math.floor(wall_elapsed_s * self.p.speed / self.dt_s
                                                + 1e-9)) + 1)


class MissionPlayerNode(Node):
    """rclpy wrapper: publishes /clock and FlightCondition (never uses sim time itself)."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        params = declare_all(self, PARAMS)
        self.proc = MissionPlayerProcessor(params)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.clock_pub = self.create_publisher(ClockMsg, topics.CLOCK,
                                               QoSProfile(depth=10,
                                                          reliability=ReliabilityPolicy.RELIABLE))
        self.pub = self.create_publisher(FlightCondition, topics.FLIGHT_CONDITION,
                                         qos_profile_sensor_data)
        self.plan_pub = self.create_publisher(
            MissionPlan, topics.MISSION_PLAN,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.nav_pub = self.create_publisher(NavigationState, topics.NAVIGATION,
                                             qos_profile_sensor_data)
        self.published = 0
        self.started = False
        self._t0_wall = None
        self._created_wall = self._wall_s()
        if params.speed == 0.0:
            rel = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
            self.create_subscription(PropulsionState, topics.PROPULSION_STATE,
                                     self.on_propulsion, rel)
            self.create_subscription(EstimatorState, topics.ESTIMATOR_STATE,
                                     self.on_estimator, rel)
        period = 0.005 if params.speed == 0.0 else min(0.01, self.proc.dt_s / params.speed)
        self.timer = self.create_timer(period, self.on_timer, clock=self.wall)
        self.get_logger().info(
            f"mission '{self.proc.mission.name}' {self.proc.end_s:.0f} s at "
            f"{params.rate_hz:g} Hz, speed "
            f"{'lockstep (as fast as possible)' if params.speed == 0 else params.speed}")

    def _wall_s(self) -> float:
        return time.monotonic()

    @property
    def done(self) -> bool:
        return self.proc.done

    def start(self) -> None:
        self.started = True
        self._t0_wall = self._wall_s()

    def stop(self) -> None:
        """Publish nothing more (a run stopped early: Ctrl-C)."""
        self.started = False
        self.timer.cancel()

    def on_propulsion(self, msg: PropulsionState) -> None:
        self.proc.on_propulsion_ack(cv.stamp_to_s(msg.header.stamp))
        self._lockstep()

    def on_estimator(self, msg: EstimatorState) -> None:
        self.proc.on_estimator_ack(cv.stamp_to_s(msg.header.stamp))
        self._lockstep()

    def on_timer(self) -> None:
        if not self.started:
            waited = self._wall_s() - self._created_wall
            if self.proc.p.autostart and (self.pub.get_subscription_count() > 0 or
                                             waited >= self.proc.p.wait_for_subscribers_s):
                self.start()
            else:
                return
        if self.proc.done:
            self.timer.cancel()
            self.get_logger().info(f"mission complete: {self.published} ticks, "
                                   f"{self.proc.timeouts} lockstep timeouts")
            return
        if self.proc.p.speed == 0.0:
            self._lockstep()
        else:
            due = self.proc.ticks_due(self._wall_s() - self._t0_wall)
            while self.proc.k < due:
                self._publish_tick()

    def _lockstep(self) -> None:
        if self.started and self.proc.lockstep_ready(self._wall_s()):
            self._publish_tick()

    def _publish_tick(self) -> None:
        msg = self.proc.next_tick(self._wall_s())
        if msg is None:
            return
        self.clock_pub.publish(ClockMsg(clock=msg.header.stamp))
        t = cv.stamp_to_s(msg.header.stamp)
        plan = self.proc.plan_message(t)
        if plan is not None:
            self.plan_pub.publish(plan)
        self.pub.publish(msg)
        nav = self.proc.navigation_message(t)
        if nav is not None:
            self.nav_pub.publish(nav)
        self.published += 1


def main(args=None) -> int:
    return run_node(MissionPlayerNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
