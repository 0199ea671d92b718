"""Input gaps: the charge drawn while battery samples are missing is still counted."""

import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from sensor_msgs.msg import BatteryState  # noqa: E402

from uav_prop_model.battery.circuit import BatteryCircuit  # noqa: E402
from uav_prop_model.battery.chemistry import BatteryParams  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor  # noqa: E402


def _samples(duration_s=300.0, current_a=7.0, dt=0.1):
    c = BatteryCircuit(BatteryParams.from_yaml())
    x = c.initial_state(0.95)
    out = []
    for k in range(int(round(duration_s / dt)) + 1):
        if k:
            x = c.step(x, current_a, dt)
        out.append((k * dt, c.terminal_voltage_v(x, current_a), current_a, c.soc(x)))
    return out


def _msg(t, v, i):
    m = BatteryState()
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    m.voltage, m.current = float(v), -float(i)
    return m


def _run(samples, drop=lambda t: False):
    proc = EstimatorMsgProcessor({"initial_soc": 0.95, "adapt_parameters": False})  # vs BatteryEKF
    socs, ends = {}, {}
    for t, v, i, _ in samples:
        if drop(t):
            continue
        o = proc.on_battery(_msg(t, v, i), t)
        socs[round(t, 1)] = proc.core.ekf.soc
        if o.endurance is not None:
            ends[round(t, 1)] = o.endurance
    return proc, socs, ends


@pytest.mark.parametrize("gap_s", [20.0, 3.0])
def test_gap_in_battery_samples_loses_no_charge(gap_s):
    samples = _samples()
    truth = {round(t, 1): s for t, _, _, s in samples}
    _, ref, _ = _run(samples)
    t0 = 100.0
    proc, gap, ends = _run(samples, lambda t: t0 < t < t0 + gap_s - 1e-6)
    t_after = round(t0 + gap_s, 1)
    # right after the gap and at the end: as the run without the gap (0.3 SOC points)
    for t in (t_after, 300.0):
        assert abs(gap[t] - ref[t]) < 0.003, (t, gap[t], ref[t])
        assert abs(gap[t] - truth[t]) < 0.005
    # the charge of the gap is in the prediction itself, not recovered later by the voltage
    assert abs(gap[t_after] - ref[t_after]) < 0.001
    first = ends[t_after]
    assert "predicted in" in first.status_text
    assert first.valid == (gap_s <= proc.core.p["stale_timeout_s"])
    assert ends[300.0].valid        # valid again afterwards


def test_gap_covariance_inflated_for_the_unknown_current():
    import copy
    samples = _samples(60.0)
    proc = EstimatorMsgProcessor({"initial_soc": 0.95, "adapt_parameters": False})  # vs BatteryEKF
    for t, v, i, _ in samples:
        proc.on_battery(_msg(t, v, i), t)
    ekf0 = copy.deepcopy(proc.core.ekf)
    for _ in range(300):                       # 30 s of ordinary 0.1 s predict steps
        ekf0.predict(7.0, 0.1)
    core = proc.core
    note = core.filter.predict_over(30.0, 7.0, core.inputs.batt_in.stale_after_s)  # a 30 s gap
    extra = (0.1 * 7.0 * 30.0) ** 2            # GAP_CURRENT_REL_STD x |I| x dt, squared
    assert proc.core.ekf.charges_c[0] == pytest.approx(ekf0.charges_c[0], abs=1.0)  # same charge
    assert proc.core.ekf.covariance[0, 0] >= ekf0.covariance[0, 0] + 0.9 * extra
    assert proc.core.covariance_min_eigenvalue() > 0.0
    assert "predicted in 30 steps" in note and 30.0 > core.inputs.stale_timeout_s()  # not valid


def test_huge_forward_jump_bounded_work():
    import time
    samples = _samples(20.0)
    proc = EstimatorMsgProcessor({"initial_soc": 0.95, "adapt_parameters": False})  # vs BatteryEKF
    for t, v, i, _ in samples:
        proc.on_battery(_msg(t, v, i), t)
    t1 = time.perf_counter()
    o = proc.on_battery(_msg(1e5, samples[-1][1], 7.0), 1e5)   # clock jumped forward 28 h
    assert time.perf_counter() - t1 < 5.0   # bounded sub-steps, not 28 h of 1 s steps
    assert o.endurance is not None and not o.endurance.valid
    assert proc.core.covariance_min_eigenvalue() > 0.0 or not proc.core.ekf.initialized


@pytest.mark.parametrize("adapt", [True, False])
def test_a_gap_longer_than_the_pack_keeps_the_state_finite(adapt):
    """A forward gap of 1e6 s, predicted with the load it may have had (half the last 7 A),
    draws over a hundred packs: the SOC was carried far below 0, where R_cp(SOC) = R_cp0 + R_cp1
    exp(-15.81 SOC) overflows, and the state turned NaN (the fault case "stamp 1e6 s ahead
    once" hid it: the next, earlier stamp reset the estimator). The predicted charge is
    bounded as an update's is (SOC [-0.1, 1.1]); the gap's variance says the rest."""
    samples = _samples(20.0)
    proc = EstimatorMsgProcessor({"initial_soc": 0.95, "adapt_parameters": adapt})
    for t, v, i, _ in samples:
        proc.on_battery(_msg(t, v, i), t)
    t_end, v_end = samples[-1][0], samples[-1][1]
    outs = [proc.on_battery(_msg(t_end + 1e6 + k * 0.1, v_end, 7.0), t_end + 1e6 + k * 0.1)
            for k in range(50)]
    ekf = proc.core.ekf
    assert np.all(np.isfinite(ekf.state)) and np.all(np.isfinite(ekf.covariance))
    assert proc.core.internal_errors == 0
    ends = [o.endurance for o in outs if o.endurance is not None]
    assert ends and all(math.isfinite(e.soc) for e in ends) and not ends[0].valid


def test_the_pad_is_valid_not_flying_and_nothing_invalid_says_ok():
    """Issue 27 (the pad): before arming, at 0.00 A, every output was invalid with status
    text 'ok'. Now, once the SOC is known, the pad's outputs are valid with the SOC, the
    endurance unbounded and "not flying" said; an output that is not valid says why."""
    from uav_prop_model.estimation import BatterySample, EstimatorProcessor
    proc = EstimatorProcessor({})
    outs = []
    for k in range(600):
        o = proc.on_battery(BatterySample.discharging(100.0 + 0.1 * k, 12.55, 0.0),
                            100.0 + 0.1 * k)
        if o.endurance is not None:
            outs.append(o.endurance)
    invalid = [e for e in outs if not e.valid]
    assert all(e.status_text != "ok" for e in invalid), {e.status_text for e in invalid}
    assert len(invalid) <= 0.2 * len(outs), {e.status_text for e in invalid}
    last = outs[-1]
    assert last.valid and last.status == 0, last.status_text      # STATUS_OK
    assert "not flying" in last.status_text and last.endurance_s == math.inf
    assert 0.0 < last.soc < 1.0 and 0.0 < last.soc_std <= 0.05
