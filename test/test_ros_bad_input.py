"""Bad input on a topic (NaN, negative airspeed, zero voltage) never kills a node: it keeps
publishing, and the outputs for the bad input are flagged invalid (isolated context/domain)."""
import math
import os
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import BatteryState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from uav_prop_msgs.msg import EnduranceEstimate, FlightCondition, PropulsionState  # noqa: E402

from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.ros import topics  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorNode  # noqa: E402
from uav_prop_model.ros.propulsion_node import PropulsionNode  # noqa: E402

DOMAIN_ID = 21 + (os.getpid() % 45) * 2   # private per run (integration test: the even one)
REL = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture
def ctx():
    c = rclpy.context.Context()
    rclpy.init(context=c, domain_id=DOMAIN_ID)
    yield c
    rclpy.shutdown(context=c)


def _spin_until(ex, pred, timeout=10.0):
    end = time.monotonic() + timeout
    while not pred() and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
    return pred()


def _setup(ctx, prop_params=()):
    prop = PropulsionNode(context=ctx, namespace="/bad",
                          parameter_overrides=[Parameter(k, value=v) for k, v in prop_params])
    est = EstimatorNode(context=ctx, namespace="/bad",
                        parameter_overrides=[Parameter("output_period_s", value=0.01)])
    tester = rclpy.create_node("tester", namespace="/bad", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (prop, est, tester):
        ex.add_node(n)
    return prop, est, tester, ex


def test_bad_flight_conditions_flagged_node_keeps_publishing(ctx):
    prop, est, tester, ex = _setup(ctx)
    got = []
    tester.create_subscription(PropulsionState, topics.PROPULSION_STATE, got.append, REL)
    pub = tester.create_publisher(FlightCondition, topics.FLIGHT_CONDITION,
                                  qos_profile_sensor_data)
    assert _spin_until(ex, lambda: pub.get_subscription_count() > 0)
    inputs = [(14.0, 0.0, 300.0), (math.nan, 0.0, 300.0), (-5.0, 0.0, 300.0),
              (14.0, math.inf, 300.0), (14.0, 20.0, 300.0), (14.0, 0.0, 1e6), (14.0, 0.0, 300.0)]
    for k, (v, c, h) in enumerate(inputs):
        n = len(got)
        for _ in range(50):  # best effort: resend until one arrives
            pub.publish(cv.make_flight_condition(1.0 + k, v, c, h))
            if _spin_until(ex, lambda: len(got) > n, 0.2):
                break
    by_t = {}   # first output per stamp: a resent duplicate is rightly flagged, later
    for m in got:
        by_t.setdefault(cv.stamp_to_s(m.header.stamp), m)
    assert by_t[1.0].valid and by_t[7.0].valid          # alive after the bad ones
    for t in (2.0, 3.0, 4.0, 5.0, 6.0):
        m = by_t[t]
        assert not m.valid and m.status.startswith("invalid:"), (t, m.status)
        assert math.isnan(m.predicted_discharge_current_a)  # no silent wrong number
    assert "airspeed -5" in by_t[3.0].status


def test_bad_battery_samples_flagged_estimator_alive(ctx):
    prop, est, tester, ex = _setup(ctx)
    ends = []
    tester.create_subscription(EnduranceEstimate, topics.ENDURANCE, ends.append, REL)
    fc_pub = tester.create_publisher(FlightCondition, topics.FLIGHT_CONDITION,
                                     qos_profile_sensor_data)
    b_pub = tester.create_publisher(BatteryState, topics.BATTERY, qos_profile_sensor_data)
    assert _spin_until(ex, lambda: b_pub.get_subscription_count() >= 2 and
                       fc_pub.get_subscription_count() > 0)
    samples = [(1.0, 12.2, 6.0), (1.1, 0.0, 6.0), (1.2, math.nan, 6.0), (1.3, -12.0, 6.0),
               (1.4, 12.2, math.nan), (1.5, 12.2, 6.0)]
    for t, v, i in samples:
        n = len(ends)
        for _ in range(50):
            fc_pub.publish(cv.make_flight_condition(t, 14.0, 0.0, 300.0))
            b_pub.publish(cv.make_battery_state(t, v, i))
            if _spin_until(ex, lambda: len(ends) > n, 0.2):
                break
    by_t = {}   # first output per stamp (see above)
    for m in ends:
        by_t.setdefault(round(cv.stamp_to_s(m.header.stamp), 3), m)
    for t in (1.1, 1.2, 1.3):
        m = by_t[t]
        assert "rejected battery sample" in m.status_text, m.status_text
        assert m.status != EnduranceEstimate.STATUS_OK
    # NaN current: falls back to the model's predicted current, says so
    assert "current from model" in by_t[1.4].status_text
    assert 1.5 in by_t and math.isfinite(by_t[1.5].soc)   # still alive and estimating


def test_separate_input_mode(ctx):
    prop, est, tester, ex = _setup(ctx, [("input_mode", "separate"),
                                         ("use_measured_battery", False)])
    got = []
    tester.create_subscription(PropulsionState, topics.PROPULSION_STATE, got.append, REL)
    pubs = {k: tester.create_publisher(Float64, t, qos_profile_sensor_data)
            for k, t in (("a", topics.AIRSPEED), ("c", topics.CLIMB_RATE),
                         ("h", topics.ALTITUDE))}
    assert _spin_until(ex, lambda: all(p.get_subscription_count() for p in pubs.values()))
    for _ in range(100):
        pubs["c"].publish(Float64(data=0.0))
        pubs["h"].publish(Float64(data=300.0))
        ex.spin_once(timeout_sec=0.01)
        pubs["a"].publish(Float64(data=14.0))
        if _spin_until(ex, lambda: any(m.valid for m in got), 0.1):
            break
    m = [m for m in got if m.valid][0]
    assert m.flight.airspeed_mps == 14.0 and m.flight.altitude_m == 300.0
    assert not m.battery_measured and 0.99 < m.battery.soc <= 1.0
