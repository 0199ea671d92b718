"""Clocks (issue 12): staleness is judged on arrival with the steady clock, never on stamps
alone; stamps that disagree with the node clock are reported."""
import os
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import BatteryState  # noqa: E402
from uav_prop_msgs.msg import EnduranceEstimate  # noqa: E402

from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.ros import topics  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorNode, EstimatorMsgProcessor  # noqa: E402

DOMAIN_ID = 112 + (os.getpid() % 45) * 2   # private, apart from the other DDS tests
E = EnduranceEstimate
WALL0 = 1.7e9        # stamps of a real aircraft / a bag played without --clock


def test_processor_staleness_on_arrival_with_stamps_far_from_the_node_clock():
    est = EstimatorMsgProcessor({"initial_soc_sigma": 0.02})
    arrival = 5000.0                      # steady clock
    for k in range(100):                  # node clock 0 (use_sim_time, no /clock)
        t = WALL0 + 0.1 * k
        est.on_battery(cv.make_battery_state(t, 12.3, 6.0), 0.0, arrival + 0.1 * k)
    last = arrival + 9.9
    assert est.check_staleness(last + 0.15) is None          # within 2 x 0.1 s
    out = est.check_staleness(last + 0.21)
    assert out is not None and not out.endurance.valid
    assert out.endurance.status == E.STATUS_STALE and "silent for 0.21 s" in \
        out.endurance.status_text
    # stamped on the data's time line, not on the steady clock
    assert cv.stamp_to_s(out.endurance.header.stamp) == pytest.approx(WALL0 + 9.9 + 0.21,
                                                                      abs=1e-3)
    diag = {d.name: d for d in est.core.diagnostics(last + 0.5)}
    assert diag["battery input"].level == 3
    t = diag["time"]
    assert t.level == 1 and "stamps differ from the node clock by +1700000009.9 s" in t.message
    assert t.values["stamp_clock_mismatches"] == 100


def test_processor_1hz_stream_is_judged_by_its_arrivals():
    """A 1 Hz stream into a 10 Hz configuration, node clock at 0: judged on its arrivals
    (observed period), never 'silent for 1.7e9 s'; cut, it is STALE within 2 periods."""
    est = EstimatorMsgProcessor({"initial_soc_sigma": 0.02, "output_period_s": 0.01})
    outs = []
    for k in range(60):
        o = est.on_battery(cv.make_battery_state(WALL0 + k, 12.3, 6.0), 0.0, 100.0 + k)
        outs.append(o.endurance)
        s = est.check_staleness(100.0 + k + 0.5)
        if k >= 10:                     # the observed period (1 s) is known by now
            assert s is None
    assert outs[-1].valid and all(o.valid for o in outs[10:])
    assert est.check_staleness(159.0 + 1.9) is None
    s = est.check_staleness(159.0 + 2.05)
    assert s is not None and "silent for 2.05 s" in s.endurance.status_text


@pytest.fixture
def ctx():
    c = rclpy.context.Context()
    rclpy.init(context=c, domain_id=DOMAIN_ID)
    yield c
    rclpy.shutdown(context=c)


def test_node_on_sim_time_without_clock_flags_a_silent_input(ctx):
    """The real-aircraft recipe on use_sim_time with no /clock: when the battery input
    stops, a STALE invalid estimate is published within a few periods (steady timer and
    arrival clock), and the stamps' disagreement with the node clock is reported."""
    est = EstimatorNode(context=ctx, namespace="/clk",
                        parameter_overrides=[Parameter("use_sim_time", value=True),
                                             Parameter("initial_soc_sigma", value=0.02),
                                             Parameter("output_period_s", value=0.05)])
    tester = rclpy.create_node("tester", namespace="/clk", context=ctx)
    got = []
    tester.create_subscription(EnduranceEstimate, topics.ENDURANCE, got.append,
                               QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    pub = tester.create_publisher(BatteryState, topics.BATTERY, qos_profile_sensor_data)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(est)
    ex.add_node(tester)
    end = time.monotonic() + 10.0
    while pub.get_subscription_count() == 0 and time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
    t0 = time.time()
    for k in range(30):                   # 3 s of 10 Hz samples, stamped with wall time
        pub.publish(cv.make_battery_state(t0 + 0.1 * k, 12.3, 6.0))
        stop = time.monotonic() + 0.1
        while time.monotonic() < stop:
            ex.spin_once(timeout_sec=0.01)
    assert len(got) > 10 and got[-1].status != E.STATUS_STALE, [m.status_text for m in got]
    n = len(got)
    t_stop = time.monotonic()
    stale = None
    while stale is None and time.monotonic() < t_stop + 3.0:
        ex.spin_once(timeout_sec=0.01)
        stale = next((m for m in got[n:] if m.status == E.STATUS_STALE), None)
    assert stale is not None and not stale.valid, [m.status_text for m in got[n:]]
    assert time.monotonic() - t_stop < 1.0          # 2 x 0.1 s + the 0.1 s timer, loaded
    diag = {d.name: d for d in est.proc.diagnostics(time.monotonic())}
    assert diag["battery input"].level == 3
    assert "stamps differ from the node clock" in diag["time"].message
    est.destroy_node()
    tester.destroy_node()
