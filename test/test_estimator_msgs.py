"""The estimator node's messages are the ROS-free processor's records, field for field: the
same samples fed as messages (ros.estimator.EstimatorMsgProcessor) and as plain samples
(estimation.EstimatorProcessor) give the same numbers, texts and codes (issue 10)."""
import math
from dataclasses import fields

import pytest

pytest.importorskip("rclpy")

from uav_prop_msgs.msg import EnduranceEstimate, PropulsionState  # noqa: E402

from uav_prop_model import estimation as es  # noqa: E402
from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor  # noqa: E402

DT_S = 0.125      # binary-exact stamps: a stamp survives the Time message unchanged


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_status_codes_are_the_messages():
    assert (es.STATUS_OK, es.STATUS_INITIALIZING, es.STATUS_DEGRADED, es.STATUS_STALE,
            es.STATUS_INVALID) == (EnduranceEstimate.STATUS_OK,
                                   EnduranceEstimate.STATUS_INITIALIZING,
                                   EnduranceEstimate.STATUS_DEGRADED,
                                   EnduranceEstimate.STATUS_STALE,
                                   EnduranceEstimate.STATUS_INVALID)


def _propulsion_msg(t: float) -> PropulsionState:
    m = cv.nan_fill(PropulsionState())
    m.header.stamp = cv.s_to_stamp(t)
    m.valid, m.status = True, "ok"
    m.predicted_discharge_current_a, m.predicted_battery_power_w = 8.0, 95.0
    m.flight.airspeed_mps, m.flight.climb_rate_mps, m.flight.altitude_m = 14.0, 0.0, 100.0
    m.flight.ground_speed_mps = 15.0
    return m


def test_messages_carry_the_records_field_for_field():
    params = {"initial_soc": 0.9, "current_source": "auto"}
    msgs, core = EstimatorMsgProcessor(params), es.EstimatorProcessor(params)
    compared = {"endurance": 0, "state": 0, "battery": 0, "forecast": 0}
    statuses = set()
    for k in range(1, 800):
        t = k * DT_S
        if k % 2:
            pm = _propulsion_msg(t)
            msgs.on_propulsion(pm, t)
            core.on_propulsion(cv.propulsion_sample(pm), t)
        # a measured current, then a stretch without one (current from the model), and a
        # few unusable voltages: the records and messages must agree in every case
        i = 8.0 if k < 400 else math.nan
        v = 0.0 if k % 97 == 0 else 12.1 - 0.0004 * k
        mo = msgs.on_battery(cv.make_battery_state(t, v, i), t)
        ro = core.on_battery(es.BatterySample.discharging(t, v, i), t)
        for name in ("endurance", "estimator_state", "battery_estimate", "plan_forecast"):
            assert (getattr(mo, name) is None) == (getattr(ro, name) is None), (k, name)
        s, r = mo.estimator_state, ro.estimator_state
        assert cv.stamp_to_s(s.header.stamp) == r.stamp_s == t
        for f in fields(r):
            if f.name not in ("stamp_s", "frame_id", "covariance"):
                assert _same(getattr(s, f.name), getattr(r, f.name)), (k, f.name)
        assert all(_same(a, b) for a, b in zip(s.covariance, r.covariance))
        compared["state"] += 1
        if ro.endurance is not None:
            m, r = mo.endurance, ro.endurance
            assert cv.stamp_to_s(m.header.stamp) == t and m.header.frame_id == r.frame_id
            for f in fields(r):
                if f.name not in ("stamp_s", "frame_id"):
                    assert _same(getattr(m, f.name), getattr(r, f.name)), (k, f.name)
            statuses.add(r.status)
            compared["endurance"] += 1
            b, rb = mo.battery_estimate, ro.battery_estimate
            assert _same(b.voltage, rb.voltage_v) and b.location == rb.location
            assert _same(b.percentage, rb.soc) and len(b.cell_voltage) == rb.cells_series
            assert _same(b.current, -rb.discharge_current_a)     # ROS sign
            compared["battery"] += 1
        if ro.plan_forecast is not None:
            f, rf = mo.plan_forecast, ro.plan_forecast
            assert cv.stamp_to_s(f.header.stamp) == rf.stamp_s
            assert f.valid == rf.output.valid and _same(f.time_to_reserve_s,
                                                       rf.output.time_to_reserve_s)
            compared["forecast"] += 1
    assert min(compared.values()) > 10, compared
    # the run went through converging, OK, degraded (current from the model) and invalid
    # (rejected voltages): the comparison covered each path
    assert {es.STATUS_OK, es.STATUS_INITIALIZING, es.STATUS_DEGRADED,
            es.STATUS_INVALID} <= statuses, statuses


def test_unstamped_message_uses_the_receive_time():
    msgs = EstimatorMsgProcessor({"initial_soc": 0.9})
    m = cv.make_battery_state(0.0, 12.0, 5.0)                # stamp 0 = not filled
    assert math.isnan(cv.battery_sample(m).stamp_s)
    out = msgs.on_battery(m, 42.5)
    assert cv.stamp_to_s(out.estimator_state.header.stamp) == 42.5


def test_propulsion_message_is_the_prediction():
    """PropulsionState = the ROS-free PropulsionProcessor's prediction, valid or not."""
    from uav_prop_model.estimation.propulsion_processor import PropulsionProcessor
    from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor
    msgs, core = PropulsionMsgProcessor(), PropulsionProcessor()
    seen = set()
    for k, (v, c, h) in enumerate([(14.0, 0.0, 300.0), (18.0, 2.0, 320.0), (math.nan, 0, 0),
                                   (14.0, 15.0, 300.0), (16.0, -1.0, 310.0)]):
        t = 1.0 + k * DT_S
        fc = cv.make_flight_condition(t, v, c, h, ground_speed_mps=12.0)
        m = msgs.on_flight_condition(fc, t)
        r = core.on_flight_condition(cv.flight_sample(fc), t)
        assert m.valid == r.valid and m.status == r.status and cv.stamp_to_s(m.header.stamp) \
            == r.stamp_s == t
        assert m.flight.ground_speed_mps == 12.0 and not m.battery_measured
        if r.valid:
            assert m.predicted_discharge_current_a == r.op.battery_current_a
            assert m.predicted_battery_power_w == r.op.battery_power_w
            assert m.esc.input_power_w == r.op.esc.input_power_w
            assert m.battery.soc == core.circuit.soc(r.battery_state)   # own circuit
        else:
            assert math.isnan(m.predicted_battery_power_w)
        seen.add(r.valid)
    assert seen == {True, False}
