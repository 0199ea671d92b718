"""The estimator's "time" diagnostic tells a clock mismatch from queueing latency (issue 28).

In a healthy `uav_prop demo --speed 30` on a quiet machine the estimator said, now and then,
"stamps differ from the node clock by -1.1 ... -4.6 s (bag without --clock, use_sim_time without
/clock, or unsynchronised clocks)": the battery samples had waited 35-150 ms in the executor's
queue, which is seconds of sim time at 30x, and the diagnostic judged the one latest sample.
Latency makes single samples late (and the node's /clock can lag the stamps as much); a
clock mismatch is in every sample. Sequences shaped like the recorded ones, through the
processor (no graph).
"""
import random

from uav_prop_model.ros import conversions as cv
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor


def time_diag(est, now_s):
    return next(d for d in est.core.diagnostics(now_s) if d.name == "time")


def run(offset_of_sample, n=300, speed=30.0):
    """``n`` battery samples at 10 Hz of stamps; the node clock at stamp - offset."""
    est = EstimatorMsgProcessor({"initial_soc_sigma": 0.02})
    for k in range(n):
        t = 100.0 + 0.1 * k
        off = offset_of_sample(k)
        est.on_battery(cv.make_battery_state(t, 12.3, 6.0), t - off, 50.0 + 0.1 * k / speed)
    return est, 50.0 + 0.1 * n / speed


def test_queueing_latency_is_not_a_clock_mismatch():
    rnd = random.Random(3)

    def latency(k):              # most samples prompt, bursts of late ones, the last one late
        if k == 299 or 280 <= k < 290 or rnd.random() < 0.2:
            return -rnd.uniform(1.1, 4.6)     # stamp behind the node clock (waited)
        if rnd.random() < 0.05:
            return rnd.uniform(1.1, 1.8)      # /clock processed after the sample
        return rnd.uniform(-0.3, 0.3)
    est, now = run(latency)
    d = time_diag(est, now)
    assert d.level == 0, d.message
    assert "differ" not in d.message
    assert d.values["stamp_minus_clock_s"] < -1.0          # the latest one was late: said
    assert abs(d.values["stamp_minus_clock_closest_s"]) <= 0.3


def test_a_clock_mismatch_is_still_reported():
    for off in (3600.0, -2.5, 1.5):           # bag without --clock; a lagging clock
        est, now = run(lambda k, off=off: off * (1.0 + 0.1 * (k % 3)), speed=1.0)
        d = time_diag(est, now)
        assert d.level == 1 and "stamps differ from the node clock by" in d.message, off
        assert abs(d.values["stamp_minus_clock_closest_s"] - off) < 1e-6
    est, now = run(lambda k: 3600.0)           # at 30x too: ahead is judged as it is
    assert time_diag(est, now).level == 1


def test_a_steady_wait_at_sim_speed_is_judged_in_steady_seconds():
    """The paced demo at 10x beside another test worker: every sample 1.3-1.6 s of sim
    time late (0.13-0.16 s waited), and the time diagnostic warned. A wait is steady time:
    at 10x it is judged as 0.16 s, at 1x the same sim offset still warns."""
    late = (lambda k: -1.3 - 0.003 * (k % 100))
    est, now = run(late, speed=10.0)
    d = time_diag(est, now)
    assert d.level == 0 and "differ" not in d.message, d.message
    assert abs(est.core.inputs.node_clock_rate - 10.0) < 0.5
    est, now = run(late, speed=1.0)
    assert time_diag(est, now).level == 1


def test_a_queue_that_does_not_drain_is_said_to_deliver_late():
    """At 30x on a loaded machine every sample of 10 s came 2-5 s of steady time late: WARN,
    with that cause first."""
    est, now = run(lambda k: -7200.0)         # 4 steady minutes behind: a clock mismatch
    d = time_diag(est, now)
    assert d.level == 1 and "delivered late" not in d.message, d.message
    est, now = run(lambda k: -(2.0 + 0.01 * (k % 300)) * 30.0)
    d = time_diag(est, now)
    assert d.level == 1 and "(samples delivered late" in d.message, d.message
    est, now = run(lambda k: 3600.0)
    assert "delivered late" not in time_diag(est, now).message
