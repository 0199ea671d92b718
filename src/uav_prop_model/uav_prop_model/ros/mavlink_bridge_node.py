"""mavlink_bridge: a PX4 / ArduPilot MAVLink link in, the uav_prop inputs out (docs/autopilot.md).

The node wraps :class:`~uav_prop_model.autopilot.bridge_core.BridgeCore` (the ROS-free state:
decoding, battery selection, mission download, cruise parameter, link state) and a
:class:`~uav_prop_model.autopilot.link.MavlinkLink` (pymavlink connection). A reader thread
blocks on the link and publishes every output as soon as its packet is parsed:

* ``VFR_HUD`` -> ``uav_prop/flight_condition`` (FlightCondition; true airspeed from the
  indicated one with the measured density (SCALED_PRESSURE) or ISA, see ``airspeed_is_true``)
* the selected battery -> ``battery`` (sensor_msgs/BatteryState, current negative while
  discharging: the MAVROS convention the propulsion and estimator nodes read)
* ``GLOBAL_POSITION_INT`` (+ home, wind, landed state, current item) -> ``uav_prop/navigation``
* a downloaded mission -> ``uav_prop/mission_plan`` (MissionPlan, transient local: a late
  subscriber gets the plan), again when the active leg changes
* ``/diagnostics`` at 1 Hz: link state, message rates, bad packets, mission download.

A 10 Hz steady timer drives timeouts (mission/parameter resends, link loss) and sends the
bridge's own HEARTBEAT at 1 Hz. With ``send_estimates`` the latest ``uav_prop/endurance``
(and ``uav_prop/plan_forecast``) go back every ``send_period_s`` as BATTERY_STATUS (battery
id ``send_battery_id``) and NAMED_VALUE_FLOAT (:mod:`uav_prop_model.autopilot.gcs_report`),
over the autopilot link or ``gcs_url``; an estimate older than 5 s is sent as not valid.
Stamps are the node clock at reception.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import collections
import dataclasses
import math
import statistics
import sys
import threading
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import (EnduranceEstimate, FlightCondition, MissionLeg, MissionPlan,
                              NavigationState, PlanForecast)

from ..autopilot import gcs_report as G
from ..autopilot.bridge_core import (BatteryOut, BridgeConfig, BridgeCore, FlightOut, NavOut,
                                     PlanOut)
from ..aircraft_file import AIRCRAFT_PARAM, load_aircraft
from ..autopilot.link import MavlinkLink
from ..estimation.input_checks import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, DiagEntry
from . import conversions as cv
from . import topics
from .diagnostics import DiagnosticsPublisher
from ..params import Param, ParameterError
from .param_overrides import node_aircraft_args
from .params import declare_all, run_node

NODE_NAME = "mavlink_bridge"
NAN = math.nan
ESTIMATE_MAX_AGE_S = 5.0     # an endurance estimate older than this is sent back as invalid

PARAMS: dict[str, Param] = {
    "aircraft": AIRCRAFT_PARAM,
    "connection": Param("udpin:0.0.0.0:14550", "pymavlink connection string: udpin:HOST:PORT "
                        "(listen), udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT, or a "
                        "serial device such as /dev/ttyACM0 (with baud)"),
    "baud": Param(57600, "serial baud rate (serial devices only)", "baud", 1200, 4000000),
    "source_system": Param(0, "MAVLink system id of the bridge; 0 = the autopilot's own (so "
                           "ground stations show the sent battery on that vehicle)", "-",
                           0, 255),
    "source_component": Param(191, "MAVLink component id of the bridge (191 = "
                              "MAV_COMP_ID_ONBOARD_COMPUTER)", "-", 1, 255),
    "target_system": Param(0, "system id of the autopilot to follow; 0 = the first autopilot "
                           "heartbeat heard", "-", 0, 255),
    "battery_source": Param("auto", "battery input: BATTERY_STATUS of battery_id, SYS_STATUS, "
                            "or auto (BATTERY_STATUS, else SYS_STATUS)",
                            choices=("auto", "battery_status", "sys_status")),
    "battery_id": Param(0, "BATTERY_STATUS id of the propulsion pack", "-", 0, 254),
    "battery_timeout_s": Param(2.0, "auto: no BATTERY_STATUS of battery_id for this long -> "
                               "SYS_STATUS is used", "s", 0.1, 60.0),
    "airspeed_is_true": Param(False, "VFR_HUD.airspeed is already true airspeed (else it is "
                              "taken as indicated and converted with the air density)"),
    "link_timeout_s": Param(3.0, "no autopilot heartbeat for this long -> link lost", "s",
                            0.5, 60.0),
    "reopen_period_s": Param(1.0, "after a read/write error the connection is reopened after "
                             "this", "s", 0.05, 60.0),
    "request_rates": Param(True, "ask the autopilot for the message rates below "
                           "(MAV_CMD_SET_MESSAGE_INTERVAL)"),
    "flight_rate_hz": Param(20.0, "requested VFR_HUD rate (set propulsion_node "
                            "flight_period_s to 1/this)", "Hz", 0.2, 100.0),
    "battery_rate_hz": Param(10.0, "requested BATTERY_STATUS/SYS_STATUS rate (set "
                             "estimator_node battery_period_s to 1/this)", "Hz", 0.2, 100.0),
    "position_rate_hz": Param(5.0, "requested GLOBAL_POSITION_INT rate", "Hz", 0.1, 50.0),
    "mission_timeout_s": Param(1.5, "mission download: resend a request unanswered for this "
                               "long", "s", 0.05, 30.0),
    "mission_retries": Param(5, "mission download: resends per request before giving up", "-",
                             0, 100),
    "cruise_airspeed_mps": Param(NAN, "cruise airspeed of mission legs without a speed item; "
                                 "NaN = the autopilot's parameter (FW_AIRSPD_TRIM, "
                                 "AIRSPEED_CRUISE, ...)", "m/s", 1.0, 100.0, allow_nan=True),
    "frame_id": Param("battery", "header.frame_id of the published BatteryState"),
    "send_estimates": Param(False, "send the endurance estimate back to the ground station "
                            "(BATTERY_STATUS + NAMED_VALUE_FLOAT)"),
    "send_period_s": Param(1.0, "period of the estimates sent back", "s", 0.1, 60.0),
    "send_battery_id": Param(9, "BATTERY_STATUS id of the estimate sent back (must differ "
                             "from battery_id)", "-", 0, 254),
    "gcs_url": Param("", "separate connection for the estimates sent back (e.g. "
                     "udpout:192.168.1.10:14550); empty = over the autopilot link"),
}


def battery_msg(o: BatteryOut, frame_id: str) -> BatteryState:
    s = o.sample
    m = cv.make_battery_state(o.t_s, s.voltage_v, s.current_a, soc=s.remaining,
                              cells=len(s.cell_voltages_v), frame_id=frame_id,
                              location=("SYS_STATUS" if s.battery_id < 0
                                        else f"BATTERY_STATUS id {s.battery_id}"))
    m.temperature = s.temperature_c
    if s.cell_voltages_v:
        m.cell_voltage = list(s.cell_voltages_v)
    if not math.isfinite(s.voltage_v):
        m.present = False
    return m


def flight_msg(o: FlightOut) -> FlightCondition:
    return cv.make_flight_condition(o.t_s, o.airspeed_mps, o.climb_rate_mps, o.altitude_m,
                                    o.ground_speed_mps, o.air_density_kgpm3)


def nav_msg(o: NavOut) -> NavigationState:
    m = cv.nan_fill(NavigationState())
    m.header.stamp = cv.s_to_stamp(o.t_s)
    m.header.frame_id = "map"
    if o.position is not None:
        m.latitude_deg, m.longitude_deg = o.position.latitude_deg, o.position.longitude_deg
        m.altitude_m = o.position.altitude_m
    if o.home is not None:
        m.home_latitude_deg, m.home_longitude_deg = o.home.latitude_deg, o.home.longitude_deg
        m.home_altitude_m = o.home.altitude_m
    if o.wind is not None:
        m.wind_north_mps, m.wind_east_mps = o.wind.north_mps, o.wind.east_mps
        m.wind_std_mps = o.wind.std_mps
    m.landed_state = int(o.landed_state)
    m.mission_current_item = int(o.mission_current_item)
    return m


def plan_msg(o: PlanOut) -> MissionPlan:
    m = MissionPlan()
    m.header.stamp = cv.s_to_stamp(o.t_s)
    m.name = o.name
    m.legs = [MissionLeg(kind=leg.kind, airspeed_mps=leg.airspeed_mps,
                         target_altitude_m=leg.target_altitude_m,
                         climb_rate_mps=leg.climb_rate_mps, length_m=leg.length_m,
                         duration_s=leg.duration_s, wind_north_mps=leg.wind_north_mps,
                         wind_east_mps=leg.wind_east_mps, payload_power_w=leg.payload_power_w,
                         latitude_deg=leg.latitude_deg, longitude_deg=leg.longitude_deg,
                         autopilot_item_index=leg.autopilot_item_index,
                         turn_radius_m=leg.turn_radius_m) for leg in o.legs]
    m.active_leg = int(o.active_leg)
    m.active_leg_elapsed_s = float(o.active_leg_elapsed_s)
    m.reserve_soc = NAN
    return m


def output_to_msg(o, frame_id: str = "battery") -> tuple[str, object]:
    """(relative topic name, ROS message) of one BridgeCore output."""
    if isinstance(o, FlightOut):
        return topics.FLIGHT_CONDITION, flight_msg(o)
    if isinstance(o, BatteryOut):
        return topics.BATTERY, battery_msg(o, frame_id)
    if isinstance(o, NavOut):
        return topics.NAVIGATION, nav_msg(o)
    if isinstance(o, PlanOut):
        return topics.MISSION_PLAN, plan_msg(o)
    raise TypeError(f"not a bridge output: {o!r}")


def estimate_from_msg(m: EnduranceEstimate) -> G.Estimate:
    return G.Estimate(bool(m.valid), m.soc, m.endurance_s, m.range_m, m.reserve_soc)


def forecast_from_msg(m: PlanForecast) -> G.Forecast:
    return G.Forecast(bool(m.valid), m.point_of_no_return_s, m.landing_soc, m.return_time_s)


class MavlinkBridgeNode(Node):
    """rclpy wrapper of BridgeCore + MavlinkLink; see the module docstring."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        p = self.p = declare_all(self, PARAMS)
        if p.send_estimates and p.send_battery_id == p.battery_id:
            raise ParameterError(f"{NODE_NAME}: send_battery_id {p.send_battery_id} must "
                                 f"differ from battery_id (the measured pack)")
        cfg = BridgeConfig(**{k: p[k] for k in (
            "target_system", "battery_source", "battery_id", "battery_timeout_s",
            "send_battery_id", "airspeed_is_true", "link_timeout_s", "request_rates",
            "flight_rate_hz", "battery_rate_hz", "position_rate_hz", "mission_timeout_s",
            "mission_retries", "cruise_airspeed_mps")},
                           aircraft=p.aircraft, vehicle_type=load_aircraft(p.aircraft).vehicle_type)
        self.core = BridgeCore(cfg, own_system=p.source_system,
                               own_component=p.source_component)
        self.link = MavlinkLink(p.connection, p.source_system or 1,
                                p.source_component, p.baud, p.reopen_period_s)
        self.gcs = MavlinkLink(p.gcs_url, p.source_system or 1, p.source_component,
                               p.baud, p.reopen_period_s) if p.gcs_url else None
        self._lock = threading.Lock()
        self.published: dict[str, int] = {"flight_condition": 0, "battery": 0,
                                          "navigation": 0, "mission_plan": 0}
        self.sent_back = 0
        self.publish_errors = 0
        self.proc_times_s: collections.deque = collections.deque(maxlen=2000)   # parse->published
        sensor = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)   # as battery_sim
        self.pubs = {
            topics.FLIGHT_CONDITION: self.create_publisher(FlightCondition,
                                                           topics.FLIGHT_CONDITION, sensor),
            topics.BATTERY: self.create_publisher(BatteryState, topics.BATTERY, sensor),
            topics.NAVIGATION: self.create_publisher(NavigationState, topics.NAVIGATION, sensor)}
        self.pubs[topics.MISSION_PLAN] = self.create_publisher(
            MissionPlan, topics.MISSION_PLAN,
            QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self._estimate: G.Estimate | None = None
        self._estimate_t = -math.inf
        self._forecast: G.Forecast | None = None
        self._limiter = G.RateLimiter(p.send_period_s)
        self._t_start = time.monotonic()
        if p.send_estimates:
            self.create_subscription(EnduranceEstimate, topics.ENDURANCE, self._on_estimate,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            self.create_subscription(PlanForecast, topics.PLAN_FORECAST, self._on_forecast,
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.diag = DiagnosticsPublisher(self, self.diagnostics)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._next_hb = 0.0
        self._io_errors_logged = 0
        self.create_timer(0.1, self._tick, clock=steady)
        try:
            self.link.open()
        except Exception as exc:   # kept retrying by the reader (a serial device may appear)
            self.get_logger().error(f"{exc}; retrying every {p.reopen_period_s:g} s")
        self._running = True
        self._reader = threading.Thread(target=self._read_loop, name="mavlink_reader",
                                        daemon=True)
        self._reader.start()
        self.get_logger().info(f"MAVLink on {p.connection}; send-back "
                               f"{'on' if p.send_estimates else 'off'}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # ------------------------------------------------------------------ link -> ROS
    def _read_loop(self) -> None:
        while self._running:
            m = self.link.recv(0.1)
            if m is None:
                continue
            t_rx = time.perf_counter()
            try:
                with self._lock:
                    outs = self.core.on_message(m, self._now_s())
                    reqs = self.core.drain()
            except Exception as exc:   # a message the decoder cannot read: count, go on
                self.core.bad_packets += 1
                self.get_logger().warning(f"undecodable {m.get_type()}: {exc}",
                                          throttle_duration_sec=5.0)
                continue
            for o in outs:
                try:
                    self._publish(o)
                except Exception as exc:   # never let the reader thread die
                    self.publish_errors += 1
                    self.get_logger().error(f"cannot publish {type(o).__name__}: {exc}",
                                            throttle_duration_sec=5.0)
            if outs:
                self.proc_times_s.append(time.perf_counter() - t_rx)
            for r in reqs:
                self.link.send(r)

    def _publish(self, o) -> None:
        topic, msg = output_to_msg(o, self.p.frame_id)
        self.pubs[topic].publish(msg)
        self.published[topic.rsplit("/", 1)[-1]] += 1

    def _tick(self) -> None:
        now = self._now_s()
        with self._lock:
            self.core.tick(now)
            reqs = self.core.drain()
            ap = self.core.autopilot
        if self.link.io_errors != self._io_errors_logged:
            self._io_errors_logged = self.link.io_errors
            self.get_logger().warning(f"MAVLink connection {self.p.connection!r}: "
                                      f"{self.link.last_error}; reopening every "
                                      f"{self.p.reopen_period_s:g} s",
                                      throttle_duration_sec=10.0)
        for r in reqs:
            self.link.send(r)
        if ap is not None and self.p.source_system == 0 and \
                self.link.source_system != ap.system_id:
            self.link.set_source_system(ap.system_id)
            with self._lock:
                self.core.own = (ap.system_id, self.p.source_component)
            if self.gcs is not None:
                self.gcs.set_source_system(ap.system_id)
        mono = time.monotonic()
        if mono >= self._next_hb:
            self._next_hb = mono + 1.0
            self.link.heartbeat()
        if self.p.send_estimates and self._estimate is not None and \
                self._limiter.ready(mono):
            self._send_back()

    # ------------------------------------------------------------------ ROS -> GCS
    def _on_estimate(self, msg: EnduranceEstimate) -> None:
        self._estimate = estimate_from_msg(msg)
        self._estimate_t = time.monotonic()

    def _on_forecast(self, msg: PlanForecast) -> None:
        self._forecast = forecast_from_msg(msg)

    def _send_back(self) -> None:
        out = self.gcs or self.link
        if self.gcs is not None and self.gcs.conn is None:
            try:
                self.gcs.open()
            except Exception as exc:
                self.get_logger().warning(str(exc), throttle_duration_sec=10.0)
                return
        batt = self.core.last_battery
        volt = batt.voltage_v if batt is not None else NAN
        est = self._estimate
        if time.monotonic() - self._estimate_t > ESTIMATE_MAX_AGE_S:   # estimator silent
            est = dataclasses.replace(est, valid=False)
        reqs = [G.battery_status(est, self.p.send_battery_id, volt)]
        reqs += G.named_values(est, self._forecast,
                               int((time.monotonic() - self._t_start) * 1000))
        for r in reqs:
            self.sent_back += bool(out.send(r))

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        with self._lock:
            entries = self.core.diagnostics(now_s)
        link = self.link
        lvl = LEVEL_ERROR if link.conn is None else (LEVEL_WARN if link.io_errors else LEVEL_OK)
        entries.append(DiagEntry("mavlink connection", lvl,
                                 "open" if link.conn is not None else
                                 f"closed: {link.last_error}", {
                                     "connection": self.p.connection,
                                     "io_errors": link.io_errors, "reopens": link.reopens,
                                     "sent": link.sent, "last_error": link.last_error,
                                     "processing_ms_median": self._proc_ms(0.5),
                                     "processing_ms_max": self._proc_ms(1.0),
                                     **{f"published_{k}": v for k, v in self.published.items()},
                                     "sent_back": self.sent_back,
                                     "publish_errors": self.publish_errors}))
        return entries

    def _proc_ms(self, q: float) -> float:
        """Time from a parsed packet to its messages published (last 2000), quantile q."""
        xs = list(self.proc_times_s)
        if not xs:
            return NAN
        return 1e3 * (max(xs) if q >= 1.0 else statistics.median(xs))

    def destroy_node(self):
        self._running = False
        if self._reader.is_alive():
            self._reader.join(timeout=1.0)
        self.link.close()
        if self.gcs is not None:
            self.gcs.close()
        return super().destroy_node()


def main(args=None) -> int:
    """``aircraft:=NAME`` / ``--aircraft NAME`` on the command line: ``-p aircraft:=NAME``."""
    try:
        argv = node_aircraft_args(list(sys.argv if args is None else args))
    except ParameterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return run_node(MavlinkBridgeNode, argv)

if __name__ == "__main__":
    raise SystemExit(main())
