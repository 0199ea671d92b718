"""Benchmark of the MAVLink bridge: ``python -m uav_prop_model.bench.bench_mavlink``
(``make bench-mavlink``). Prints three figures against the issue's targets:

1. **latency** -- a pymavlink sender streams VFR_HUD over loopback UDP to a live
   ``mavlink_bridge`` node; a subscriber in the same process stamps the arrival of each
   FlightCondition (matched by a sequence number carried in ``climb``). Reported: median and
   p99 of send -> subscriber callback (UDP + parse + publish + DDS delivery + executor, an
   upper bound of what the bridge adds), and the bridge's own parse -> published time.
2. **throughput** -- the sender streams VFR_HUD + BATTERY_STATUS at increasing rates for a few
   seconds each; the highest rate up to which every message arrives (>= 99.9 %) is
   "sustained". This depends on the CPU left by other processes (the load average is
   printed); the CPU time per message of the bridge's path (parse, decode, ROS message,
   serialisation; no DDS) is printed too, as a load-independent capacity.
3. **30-minute flight** -- the first 30 min of the docile mission, once through the bridge
   (pymavlink encode -> bytes -> pymavlink parse -> BridgeCore -> the ROS messages: mV/cA
   quantisation, float32, indicated -> true airspeed via SCALED_PRESSURE) and once as
   ROS messages with the exact values, both into the same propulsion + estimator processors
   (as ``bag_offline``) on the flight's own clock; the largest SOC difference [points].
   This runs on the scripted clock (30 min of flight in ~a minute), not in real time.
"""
from __future__ import annotations

import argparse
import math
import os
import socket
import statistics
import threading
import time

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

TARGETS = {"latency_median_ms": 2.0, "sustained_msgs_per_s": 200.0, "soc_diff_points": 0.5}


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class _Live:
    """A bridge node + a FlightCondition/BatteryState counter in one process."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.parameter import Parameter
        from sensor_msgs.msg import BatteryState
        from uav_prop_msgs.msg import FlightCondition

        from ..ros import topics
        from ..ros.graph import make_executor
        from ..ros.mavlink_bridge_node import MavlinkBridgeNode

        self.rclpy = rclpy
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.port = _free_port()
        self.bridge = MavlinkBridgeNode(context=self.ctx, parameter_overrides=[
            Parameter("connection", value=f"udpin:127.0.0.1:{self.port}"),
            Parameter("request_rates", value=False)])
        self.sub = rclpy.create_node("bench_mavlink_sub", context=self.ctx)
        self.arrivals: dict[int, float] = {}
        self.n_batt = 0
        self.sub.create_subscription(FlightCondition, topics.FLIGHT_CONDITION, self._fc, 1000)
        self.sub.create_subscription(BatteryState, topics.BATTERY, self._batt, 1000)
        self.ex = make_executor("events", self.ctx)     # the graph's default executor
        self.ex.add_node(self.bridge)
        self.ex.add_node(self.sub)
        self._spin = True
        self._thread = threading.Thread(target=self._spinner, daemon=True)
        self._thread.start()
        self.tx = mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}", source_system=1,
                                             source_component=1, dialect="ardupilotmega")
        self.enc = mav.MAVLink(None, srcSystem=1, srcComponent=1)

    def _spinner(self) -> None:
        while self._spin:
            self.ex.spin_once(timeout_sec=0.01)

    def _fc(self, m) -> None:
        self.arrivals[int(round(m.climb_rate_mps * 1000))] = time.perf_counter()

    def _batt(self, m) -> None:
        self.n_batt += 1

    def send(self, msg) -> None:
        self.tx.write(msg.pack(self.enc))

    def heartbeat(self) -> None:
        self.send(self.enc.heartbeat_encode(1, 12, 128, 0, 4))

    def close(self) -> None:
        self._spin = False
        self._thread.join(timeout=2.0)
        self.bridge.destroy_node()
        self.sub.destroy_node()
        self.rclpy.shutdown(context=self.ctx)
        self.tx.close()


def _hud(live: _Live, seq: int):
    return live.enc.vfr_hud_encode(15.0, 15.0, 0, 50, 100.0, seq / 1000.0)


def _batt(live: _Live, seq: int):
    return live.enc.battery_status_encode(0, 1, 1, 2500, [12000] + [65535] * 9, 1500, -1, -1,
                                          -1, 0, 1, [0, 0, 0, 0], 0, 0)


def measure_latency(live: _Live, n: int = 1000, rate_hz: float = 100.0) -> dict:
    live.heartbeat()
    time.sleep(0.5)
    live.arrivals.clear()
    live.bridge.proc_times_s.clear()
    sent: dict[int, float] = {}
    for k in range(1, n + 1):
        msg = _hud(live, k)
        sent[k] = time.perf_counter()
        live.send(msg)
        if k % int(rate_hz) == 0:
            live.heartbeat()
        time.sleep(1.0 / rate_hz)
    time.sleep(0.5)
    lat = sorted(1e3 * (live.arrivals[k] - sent[k]) for k in sent if k in live.arrivals)
    proc = sorted(1e3 * x for x in live.bridge.proc_times_s)
    return {"sent": n, "received": len(lat),
            "latency_median_ms": statistics.median(lat) if lat else math.nan,
            "latency_p99_ms": lat[int(0.99 * (len(lat) - 1))] if lat else math.nan,
            "bridge_processing_median_ms": statistics.median(proc) if proc else math.nan,
            "bridge_processing_p99_ms": proc[int(0.99 * (len(proc) - 1))] if proc else math.nan}


def measure_throughput(live: _Live, rates=(200, 500, 1000, 2000, 4000),
                       seconds: float = 3.0) -> dict:
    out, pub = {}, {}
    seq = 100_000
    for rate in rates:
        live.heartbeat()
        time.sleep(0.3)
        live.arrivals.clear()
        b0 = live.n_batt
        p0 = _published(live)
        n = int(rate * seconds)
        t0 = time.perf_counter()
        for k in range(n):
            seq += 1
            live.send(_hud(live, seq) if k % 2 == 0 else _batt(live, seq))
            if k % max(int(rate), 1) == 0:
                live.heartbeat()
            t_next = t0 + (k + 1) / rate
            while time.perf_counter() < t_next:
                pass
        time.sleep(1.0)
        got = len(live.arrivals) + live.n_batt - b0
        out[rate] = got / n
        pub[rate] = (_published(live) - p0) / n
    sustained = 0.0
    for rate in rates:          # every rate up to it delivered
        if out[rate] < 0.999:
            break
        sustained = rate
    return {"delivered_fraction": out, "published_fraction": pub,
            "sustained_msgs_per_s": sustained}


def _published(live: _Live) -> int:
    return live.bridge.published["flight_condition"] + live.bridge.published["battery"]


def cpu_cost(n_seconds: float = 60.0) -> dict:
    """Single-thread CPU time per message of the bridge's data path without DDS delivery:
    pymavlink parse + BridgeCore + ROS message + CDR serialisation (what publish() costs
    before the middleware), over a scripted PX4 stream. Independent of the machine's load
    (process CPU time), unlike the live figures."""
    from rclpy.serialization import serialize_message

    from ..autopilot.bridge_core import BridgeConfig, BridgeCore
    from ..ros.mavlink_bridge_node import output_to_msg
    from .scripted_autopilot import Profile, ScriptedAutopilot

    ap = ScriptedAutopilot("px4", Profile.from_mission("docile", n_seconds + 1.0))
    packets = []
    for k in range(int(n_seconds * 100)):
        packets += [m.pack(ap.mav) for m in ap.stream(k / 100.0)]
    core = BridgeCore(BridgeConfig(request_rates=False), own_system=1, own_component=191)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    c0 = time.process_time()
    for k, buf in enumerate(packets):
        for m in parser.parse_buffer(buf) or []:
            for o in core.on_message(m, k * 1e-3):
                serialize_message(output_to_msg(o)[1])
        core.drain()
    cpu = time.process_time() - c0
    return {"messages": len(packets), "cpu_us_per_message": 1e6 * cpu / len(packets),
            "capacity_msgs_per_s": len(packets) / cpu if cpu > 0 else math.inf}


def flight_comparison(duration_s: float = 1800.0) -> dict:
    """See the module docstring (3.)."""
    from ..autopilot.bridge_core import BridgeConfig, BridgeCore
    from ..ros import conversions as cv
    from ..bags.io import node_params
    from ..ros.estimator_node import EstimatorMsgProcessor
    from ..ros.mavlink_bridge_node import output_to_msg
    from ..ros.propulsion_node import PropulsionMsgProcessor
    from ..ros import topics
    from .scripted_autopilot import Profile, ScriptedAutopilot

    prof = Profile.from_mission("docile", duration_s)
    rates = {"VFR_HUD": 20.0, "BATTERY_STATUS": 10.0, "SCALED_PRESSURE": 2.0,
             "HEARTBEAT": 1.0}
    rates |= {k: 0.0 for k in ("SYS_STATUS", "GLOBAL_POSITION_INT", "HOME_POSITION", "WIND",
                               "EXTENDED_SYS_STATE", "MISSION_CURRENT")}

    def pipeline():
        prop = PropulsionMsgProcessor(node_params("propulsion_node"))
        est = EstimatorMsgProcessor(node_params("estimator_node", {"initial_soc": 1.0}))
        socs: dict[int, float] = {}

        def feed(topic, msg, t):
            if topic == topics.FLIGHT_CONDITION:
                est.on_propulsion(prop.on_flight_condition(msg, t), t)
            elif topic == topics.BATTERY:
                prop.on_battery(msg, t)
                o = est.on_battery(msg, t)
                if o.endurance is not None and math.isfinite(o.endurance.soc):
                    socs[int(round(t * 1000))] = o.endurance.soc
        return feed, socs

    # through the bridge: bytes on the wire, parsed by pymavlink, decoded by BridgeCore
    ap = ScriptedAutopilot("px4", prof, rates_hz=rates)
    core = BridgeCore(BridgeConfig(request_rates=False), own_system=1, own_component=191)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    feed_b, soc_b = pipeline()
    feed_r, soc_r = pipeline()
    wall = time.perf_counter()
    n_msgs = 0
    for k in range(int(duration_s * 100) + 1):
        t = k / 100.0
        for msg in ap.stream(t):
            for rx in parser.parse_buffer(msg.pack(ap.mav)) or []:
                n_msgs += 1
                for o in core.on_message(rx, t):
                    topic, ros = output_to_msg(o)
                    feed_b(topic, ros, t)
            # the same sample as exact ROS messages
            kind = msg.get_type()
            if kind in ("VFR_HUD", "BATTERY_STATUS"):
                p = prof.at(t)
                if kind == "VFR_HUD":
                    feed_r(topics.FLIGHT_CONDITION, cv.make_flight_condition(
                        t, p["tas_mps"], p["climb_mps"], p["alt_m"], p["tas_mps"]), t)
                else:
                    feed_r(topics.BATTERY, cv.make_battery_state(t, p["voltage_v"],
                                                                 p["current_a"]), t)
        core.drain()
    common = sorted(set(soc_b) & set(soc_r))
    diffs = [abs(soc_b[k] - soc_r[k]) * 100.0 for k in common]
    return {"flight_s": duration_s, "mavlink_messages": n_msgs, "estimates": len(common),
            "soc_diff_points_max": max(diffs) if diffs else math.nan,
            "soc_diff_points_final": diffs[-1] if diffs else math.nan,
            "soc_final_bridge": soc_b[common[-1]] if common else math.nan,
            "soc_final_ros": soc_r[common[-1]] if common else math.nan,
            "wall_s": time.perf_counter() - wall}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.bench_mavlink",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--flight", type=float, default=1800.0, metavar="S",
                    help="flight length of the comparison (default 1800 s = 30 min)")
    ap.add_argument("--latency-n", type=int, default=1000, help="messages for the latency")
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 50,
                    help="private ROS_DOMAIN_ID of the live part")
    a = ap.parse_args(argv)
    ok = True
    live = _Live(a.domain_id)
    try:
        lat = measure_latency(live, a.latency_n)
        thr = measure_throughput(live)
    finally:
        live.close()
    print(f"latency (UDP -> bridge -> DDS subscriber), {lat['received']}/{lat['sent']} "
          f"received: median {lat['latency_median_ms']:.3f} ms, p99 "
          f"{lat['latency_p99_ms']:.3f} ms (target <= {TARGETS['latency_median_ms']} ms median)")
    print(f"  bridge parse -> published: median {lat['bridge_processing_median_ms']:.3f} ms, "
          f"p99 {lat['bridge_processing_p99_ms']:.3f} ms")
    ok &= lat["latency_median_ms"] <= TARGETS["latency_median_ms"]
    print("throughput, published by the bridge / delivered to the subscriber: " + ", ".join(
        f"{r} msg/s {thr['published_fraction'][r] * 100:.1f} / {f * 100:.1f} %"
        for r, f in thr["delivered_fraction"].items()))
    print(f"  sustained: {thr['sustained_msgs_per_s']:.0f} msg/s (target >= "
          f"{TARGETS['sustained_msgs_per_s']:.0f})")
    ok &= thr["sustained_msgs_per_s"] >= TARGETS["sustained_msgs_per_s"]
    cpu = cpu_cost()
    print(f"  CPU per message (parse + decode + ROS message + serialise, one thread, no DDS): "
          f"{cpu['cpu_us_per_message']:.1f} us = {cpu['capacity_msgs_per_s']:,.0f} msg/s of "
          f"one core ({cpu['messages']} messages); load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores during this run")
    fl = flight_comparison(a.flight)
    print(f"{fl['flight_s'] / 60:.0f}-minute flight, {fl['mavlink_messages']} MAVLink messages "
          f"through the bridge vs the same flight as ROS messages ({fl['estimates']} estimates, "
          f"{fl['wall_s']:.0f} s wall): SOC difference max {fl['soc_diff_points_max']:.3f} "
          f"points, final {fl['soc_diff_points_final']:.3f} (SOC {fl['soc_final_bridge']:.4f} "
          f"vs {fl['soc_final_ros']:.4f}); target <= {TARGETS['soc_diff_points']} points")
    ok &= fl["soc_diff_points_max"] <= TARGETS["soc_diff_points"]
    print("all targets met" if ok else "TARGET MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
