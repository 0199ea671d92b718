"""mavlink_bridge live: a scripted pymavlink autopilot over loopback UDP -> the bridge node ->
propulsion + estimator nodes over DDS -> an estimate, sent back and decoded by pymavlink.
Link drop, malformed packets, the mission through the real handshake, PX4 and ArduPilot."""
import math
import os
import socket
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from sensor_msgs.msg import BatteryState  # noqa: E402
from uav_prop_msgs.msg import (EnduranceEstimate, FlightCondition, MissionLeg,  # noqa: E402
                              MissionPlan, NavigationState)

from uav_prop_model.ros.estimator_node import EstimatorNode  # noqa: E402
from uav_prop_model.ros.graph import node_parameters  # noqa: E402
from uav_prop_model.ros.mavlink_bridge_node import PARAMS, MavlinkBridgeNode  # noqa: E402
from uav_prop_model.cli.params_files import render  # noqa: E402
from uav_prop_model.ros.propulsion_node import PropulsionNode  # noqa: E402
from uav_prop_model.bench.scripted_autopilot import (HOME, Profile, ScriptedAutopilot,  # noqa: E402
                                                     UdpAutopilot)

DOMAIN_ID = 21 + (os.getpid() % 45) * 2 + 90    # private, apart from the other DDS tests


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


class Rec(Node):
    def __init__(self, ctx):
        super().__init__("mavlink_test_rec", context=ctx)
        self.got: dict[str, list] = {}
        self.arrival: dict[str, list] = {}
        for cls, t in ((FlightCondition, "uav_prop/flight_condition"), (BatteryState, "battery"),
                       (NavigationState, "uav_prop/navigation"),
                       (EnduranceEstimate, "uav_prop/endurance"),
                       (DiagnosticArray, "/diagnostics")):
            self.create_subscription(cls, t, lambda m, t=t: self._got(t, m), 50)
        self.create_subscription(MissionPlan, "uav_prop/mission_plan",
                                 lambda m: self._got("plan", m),
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.TRANSIENT_LOCAL))

    def _got(self, topic, m):
        self.got.setdefault(topic, []).append(m)
        self.arrival.setdefault(topic, []).append(time.monotonic())

    def link_states(self, since: int) -> set:
        """Link states in the diagnostics received after the first ``since`` arrays."""
        return {kv.value for arr in self.got.get("/diagnostics", [])[since:]
                for st in arr.status if st.name.endswith("mavlink link")
                for kv in st.values if kv.key == "state"}

    def diag_values(self, name_part: str) -> dict:
        for arr in reversed(self.got.get("/diagnostics", [])):
            for st in arr.status:
                if name_part in st.name and st.hardware_id == "mavlink_bridge":
                    return {kv.key: kv.value for kv in st.values} | {"_level": st.level}
        return {}


def spin(ex, seconds, until=None):
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.02)
        if until is not None and until():
            return True
    return until is None


@pytest.fixture(scope="module", params=["px4", "ardupilot"])
def live(request):
    flavour = request.param
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    port = free_udp_port()
    nodes, ap = [], None
    try:
        bridge = MavlinkBridgeNode(context=ctx, parameter_overrides=[
            Parameter("connection", value=f"udpin:127.0.0.1:{port}"),
            Parameter("send_estimates", value=True), Parameter("send_period_s", value=0.5),
            Parameter("link_timeout_s", value=1.5)])
        prop = PropulsionNode(context=ctx, parameter_overrides=node_parameters(
            "propulsion_node", {}, use_sim_time=False))
        est = EstimatorNode(context=ctx, parameter_overrides=node_parameters(
            "estimator_node", {"initial_soc": 0.9, "initial_soc_sigma": 0.02},
            use_sim_time=False))
        rec = Rec(ctx)
        nodes = [bridge, prop, est, rec]
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        ap = UdpAutopilot(ScriptedAutopilot(flavour, Profile.from_mission("docile", 300.0)),
                          f"udpout:127.0.0.1:{port}", start_t=100.0)
        ap.start()
        spin(ex, 4.0)
        before_drop = {k: len(v) for k, v in rec.got.items()}
        ap.inject_garbage()
        n_diag = len(rec.got.get("/diagnostics", []))
        ap.drop(3.0)
        spin(ex, 3.0)
        during = rec.link_states(n_diag)
        spin(ex, 3.5)
        yield {"flavour": flavour, "rec": rec, "ap": ap, "bridge": bridge,
               "before_drop": before_drop, "during_drop": during}
    finally:
        if ap is not None:
            ap.stop()
        for n in nodes:
            n.destroy_node()
        rclpy.shutdown(context=ctx)


def test_topics_published_with_the_right_values(live):
    rec, ap = live["rec"], live["ap"]
    fc = rec.got["uav_prop/flight_condition"]
    assert len(fc) >= 100                        # ~20 Hz for ~7 s of link
    last = fc[-1]
    truth = ap.ap.profile.at(ap.flight_time())
    assert last.airspeed_mps == pytest.approx(truth["tas_mps"], rel=0.01)   # TAS, not IAS
    assert math.isfinite(last.air_density_kgpm3)
    b = rec.got["battery"][-1]
    assert b.voltage == pytest.approx(truth["voltage_v"], abs=0.05)
    assert b.current < 0 and -b.current == pytest.approx(truth["current_a"], rel=0.05)
    nav = rec.got["uav_prop/navigation"][-1]
    assert nav.home_altitude_m == pytest.approx(HOME[2])
    assert nav.landed_state == NavigationState.LANDED_IN_AIR
    assert (nav.wind_north_mps, nav.wind_east_mps) == pytest.approx((1.0, -2.0), abs=1e-3)


def test_mission_plan_through_the_handshake(live):
    plan = live["rec"].got["plan"][-1]
    assert plan.name == "autopilot"
    kinds = [leg.kind for leg in plan.legs]
    assert kinds == [MissionLeg.KIND_CLIMB, MissionLeg.KIND_CRUISE, MissionLeg.KIND_CRUISE,
                     MissionLeg.KIND_CRUISE, MissionLeg.KIND_LOITER, MissionLeg.KIND_CRUISE,
                     MissionLeg.KIND_LAND]
    assert plan.legs[1].airspeed_mps == 14.0 and plan.legs[2].airspeed_mps == 16.0
    reqs = live["ap"].ap.requests
    assert reqs.count("MISSION_REQUEST_LIST") >= 2          # again after the link drop
    assert "MISSION_REQUEST_INT" in reqs and "MISSION_ACK" in reqs
    assert "PARAM_REQUEST_READ" in reqs and "COMMAND_LONG" in reqs


def test_link_drop_detected_and_recovered(live):
    rec = live["rec"]
    assert "lost" in live["during_drop"]
    link = rec.diag_values("mavlink link")
    assert link["state"] == "connected" and int(link["reconnects"]) >= 1
    assert int(link["bad_packets"]) >= 1                     # the garbage, counted
    # the stream resumed after the drop
    n_before = live["before_drop"]["uav_prop/flight_condition"]
    assert len(rec.got["uav_prop/flight_condition"]) - n_before >= 40


def test_estimate_made_and_sent_back(live):
    rec, ap = live["rec"], live["ap"]
    ends = [e for e in rec.got.get("uav_prop/endurance", []) if e.valid]
    assert ends, "the estimator never produced a valid estimate from the bridged inputs"
    back = [m for m in ap.received if m.get_type() == "BATTERY_STATUS"]
    assert back and all(m.id == 9 for m in back)
    socs = {round(e.soc * 100) for e in ends}
    assert any(m.battery_remaining in socs for m in back)
    assert any(m.time_remaining > 0 for m in back)
    names = {m.name for m in ap.received if m.get_type() == "NAMED_VALUE_FLOAT"}
    assert {"UP_SOC", "UP_END_S", "UP_RANGE_M"} <= names
    # the bridge's own heartbeat, from the autopilot's system id (0 = follow it)
    hb = [m for m in ap.received if m.get_type() == "HEARTBEAT"]
    assert hb and hb[-1].get_srcSystem() == 1 and hb[-1].get_srcComponent() == 191


def test_params_file_matches_the_declarations():
    from uav_prop_model.config import config_dir
    assert (config_dir() / "mavlink_bridge.yaml").read_text() == render("mavlink_bridge",
                                                                         PARAMS)


def test_stale_estimate_goes_back_as_not_valid():
    """The estimator went silent: the last estimate is not repeated as if it were current."""
    from pymavlink import mavutil
    from uav_prop_model.autopilot import gcs_report as G
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID + 1)
    port = free_udp_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="ardupilotmega")
    node = MavlinkBridgeNode(context=ctx, parameter_overrides=[
        Parameter("connection", value=f"udpin:127.0.0.1:{free_udp_port()}"),
        Parameter("send_estimates", value=True),
        Parameter("gcs_url", value=f"udpout:127.0.0.1:{port}")])
    try:
        node._estimate = G.Estimate(True, 0.5, 600.0, 9000.0, 0.2)
        got = {}
        for age in (0.0, 10.0):
            node._estimate_t = time.monotonic() - age
            node._send_back()
            t_end = time.monotonic() + 2.0
            while time.monotonic() < t_end:
                m = gcs.recv_match(type="BATTERY_STATUS", blocking=True, timeout=0.2)
                if m is not None:
                    got[age] = m
                    break
        assert got[0.0].battery_remaining == 50 and got[0.0].time_remaining == 600
        assert got[10.0].battery_remaining == -1 and got[10.0].time_remaining == 0
    finally:
        node.destroy_node()
        gcs.close()
        rclpy.shutdown(context=ctx)
