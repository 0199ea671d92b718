"""Sensor faults, swaps, restarts and gaps (issue 12): each case is detected and said, the
published sigma covers the error, and the estimate comes back (docs/hardening.md).

Truth = the simulated pack (battery_sim, its own resistance/capacity); the faults are
injected into the measured BatteryState between the simulator and the estimator."""
import json
import math

import pytest

from test_fault_injection import Flight
from uav_prop_model.estimation.fault_checks import (SIGN_FLIP, CurrentCheck, SwapDetector, cell_count_check,
                                   full_charge_excess_v, soc_sigma_floor)
from uav_prop_model.ros import conversions as cv
from uav_prop_model.ros.battery_sim_node import BatterySimProcessor
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
from uav_prop_msgs.msg import EnduranceEstimate

E = EnduranceEstimate


def _after(fl, t0):
    return [(t, e, soc) for t, e, soc, _ in fl.endurance if t >= t0]


def _within_2_sigma(rows):
    bad = [(t, e.soc, soc, e.soc_std) for t, e, soc in rows
           if e.valid and abs(e.soc - soc) > 2.0 * e.soc_std]
    return bad


def _faults(est, t):
    return {d.name: d for d in est.core.diagnostics(t)}["faults"]


# ----------------------------------------------------------------------------- current
def test_current_stuck_at_zero_detected_model_used_sigma_covers():
    def stuck(meas, t):
        if t >= 60.0:
            meas.current = 0.0
        return meas

    fl = Flight().run(200.0, stuck)
    cc = fl.est.core.faults.current_check
    assert 60.0 <= cc.first_detected_s <= 63.0          # within seconds
    rows = _after(fl, 63.0)
    assert all(e.status != E.STATUS_OK for _, e, _ in rows)
    valid = [r for r in rows if r[1].valid]
    assert len(valid) > 0.9 * len(rows)                 # the model current keeps it going
    assert all("current sensor implausible" in e.status_text for _, e, _ in valid)
    assert not _within_2_sigma(rows)
    d = _faults(fl.est, fl.t)
    assert d.level == 1 and "implausible" in d.message
    assert fl.last.estimator_state.current_source == "model"


def test_current_sign_flip_detected_within_seconds_and_corrected():
    def flip(meas, t):
        if t >= 100.0:
            meas.current = -meas.current       # PX4 positive-discharge into a ROS topic
        return meas

    fl = Flight().run(200.0, flip)
    cc = fl.est.core.faults.current_check
    assert cc.fault == SIGN_FLIP and 100.0 <= cc.first_detected_s <= 103.0
    rows = _after(fl, 103.0)
    assert all(e.status != E.STATUS_OK for _, e, _ in rows)
    assert sum(e.valid for _, e, _ in rows) > 0.9 * len(rows)
    assert not _within_2_sigma(rows)
    assert "sign flipped" in rows[-1][1].status_text
    assert fl.last.estimator_state.current_source == "measured_sign_corrected"


def test_current_sign_flip_without_model_found_from_the_voltage():
    fl = Flight()
    fl.est.on_propulsion = lambda msg, t: None          # no model prediction at all

    def flip(meas, t):
        meas.current = -meas.current
        return meas

    fl.run(150.0, flip)
    cc = fl.est.core.faults.current_check
    assert cc.fault == SIGN_FLIP and cc.first_detected_s <= 70.0
    assert not _within_2_sigma(_after(fl, 90.0))
    assert sum(e.valid for _, e, _ in _after(fl, 90.0)) > 100


def test_current_check_unit_cases():
    cc = CurrentCheck()
    for k in range(30):                                 # agreeing: never a fault
        assert cc.observe(k * 0.1, 11.5, 6.2, 6.0, 70.0).fault == "ok"
    # a transient disagreement shorter than the window is not declared
    assert cc.observe(3.0, 11.5, 0.0, 6.0, 70.0).fault == "ok"
    assert cc.observe(3.1, 11.5, 6.0, 6.0, 70.0).fault == "ok"
    # disagreeing with the model, the voltage not asked (no filter yet): never a fault
    # (issue 23: the voltage decides, not the model)
    for k in range(40):
        assert cc.observe(4.0 + k * 0.1, 11.5, 0.0, 6.0, 70.0).fault == "ok"
    # the voltage fits the model's current (the filter's prediction, R = 10 mOhm, sag
    # 60 mV under 6 A): implausible
    arbiter = (lambda i: 11.5 - (11.56 - 0.01 * i), 0.02 ** 2)
    v = None
    for k in range(40):
        v = cc.observe(8.0 + k * 0.1, 11.5, 0.0, 6.0, 70.0, arbiter)
    assert v.fault == "current sensor implausible" and math.isnan(v.current_a)
    # no model: a charger (voltage held or rising) is not a sign flip
    cc = CurrentCheck()
    for k in range(1500):
        assert cc.observe(k * 0.1, 12.6 + 1e-5 * k, -3.0).fault == "ok"


# ----------------------------------------------------------------------------- voltage
def test_voltage_offset_plus_0p3_v_found_and_covered():
    def offset(meas, t):
        meas.voltage += 0.3
        return meas

    fl = Flight().run(300.0, offset)
    rows = _after(fl, 0.0)
    assert not _within_2_sigma(rows)
    assert all(e.status != E.STATUS_OK for _, e, _ in rows)
    assert "voltage offset +0.30 V" in rows[-1][1].status_text
    assert abs(fl.est.core.faults.voltage_offset_v - 0.3) < 0.05
    assert _faults(fl.est, fl.t).values["voltage_offset_v"] > 0.25


def test_soc_sigma_floor_from_the_calibration_uncertainty():
    est = EstimatorMsgProcessor()
    ocv = est.core.filter.circuit.ocv_at_soc_v
    mid = soc_sigma_floor(ocv, 0.5, 0.02)
    assert 0.01 < mid < 0.03            # 0.02 V over ~1.2 V per unit SOC at mid charge
    assert soc_sigma_floor(ocv, 0.5, 0.0) == 0.0
    assert soc_sigma_floor(ocv, 0.5, 0.04) == pytest.approx(2 * mid)
    assert full_charge_excess_v(12.9, 12.607) == pytest.approx(0.293)
    assert full_charge_excess_v(12.63, 12.607) == 0.0


# ----------------------------------------------------------------------------- cells
def test_fewer_cells_than_configured_never_valid():
    fl = Flight(est_params={"pack_cells_series": 4}).run(120.0)   # a 3S pack, 4S configured
    assert fl.endurance and not any(e.valid for _, e, _, _ in fl.endurance)
    assert all(e.status != E.STATUS_OK for _, e, _, _ in fl.endurance)
    assert "fewer cells than configured" in fl.endurance[-1][1].status_text
    d = _faults(fl.est, fl.t)
    assert d.level == 2 and "3 cells" in d.message
    # the cell_voltage array of BatteryState, when present, is direct evidence
    assert "3 cell voltages" in cell_count_check(12.0, 4, lambda s: 4.0, [4.0, 4.0, 4.0])
    ocv = fl.est.core.filter.circuit.ocv_at_soc_v
    assert cell_count_check(15.0, 4, lambda s: ocv(s) / 4) == ""       # a 4S pack, 3.75 V/cell


# ----------------------------------------------------------------------------- swaps
def _rest_samples(est, t0, seconds, voltage):
    """Rested samples (0 A); the last EnduranceEstimate published."""
    last = None
    for k in range(int(seconds * 10)):
        t = t0 + k * 0.1
        out = est.on_battery(cv.make_battery_state(t, voltage, 0.0), t)
        last = out.endurance or last
    return last


def test_battery_swap_at_rest_reinitialises_from_the_rest_voltage():
    fl = Flight().run(600.0)
    old = fl.est.core.ekf.soc
    assert old < 0.85
    t = fl.t + 30.0
    v_old = fl.sim.circuit.open_circuit_voltage_v(fl.sim.x)
    _rest_samples(fl.est, t, 20.0, v_old)               # landed, motors off
    assert fl.est.core.pack_reinits == 0
    new = BatterySimProcessor()                          # a full pack, 12.6 V
    v_new = new.circuit.open_circuit_voltage_v(new.x)
    e = _rest_samples(fl.est, t + 25.0, 10.0, v_new)
    assert fl.est.core.pack_reinits == 1 and "voltage" in fl.est.core.faults.swap.last_reason
    # (at rest the endurance is unbounded, so not valid; the SOC is there and converged)
    assert abs(e.soc - 1.0) <= 2 * e.soc_std and e.soc > 0.95 and e.soc_std < 0.05
    # and it flies on with the new pack, honest throughout
    fl.sim = new
    n0 = len(fl.endurance)
    fl.run(200.0, t_offset=t + 40.0 - fl.t)
    rows = [(t, e, s) for t, e, s, _ in fl.endurance[n0:]]
    assert sum(e.valid for _, e, _ in rows) > 0.9 * len(rows)
    assert not _within_2_sigma(rows)


def test_swap_detector_present_and_serial():
    sw = SwapDetector(3)
    assert sw.observe(12.0, 5.0, 12.0, True, "A1") == ""
    assert sw.observe(12.0, 5.0, 12.0, False, "") == "absent"
    assert "hot plug" in sw.observe(12.6, 0.0, 12.0, True, "A1")
    assert "serial" in sw.observe(12.0, 5.0, 12.0, True, "B2")
    assert sw.swaps == 2
    # publishers that never set present (default False) are not "absent"
    assert SwapDetector(3).observe(12.0, 5.0, 12.0, False, "") == ""


# ----------------------------------------------------------------------------- restart
def test_resume_predicts_over_the_gap_and_honours_the_gate(tmp_path):
    path = tmp_path / "state.json"
    fl = Flight(est_params={"state_file": str(path)}).run(200.0)
    fl.est = EstimatorMsgProcessor({"state_file": str(path)})
    assert fl.est.core.resumed
    fl.run(30.0, lambda m, t: None)                     # the node is down 30 s, flight goes on
    n0 = len(fl.endurance)
    fl.run(20.0)
    first = fl.endurance[n0][1]
    assert "gap" in first.status_text                   # predicted over the 30 s
    rows = [(t, e, s) for t, e, s, _ in fl.endurance[n0:]]
    assert not _within_2_sigma(rows)
    assert fl.est.core.pack_reinits == 0


def test_pack_swapped_while_down_detected_after_resume(tmp_path):
    path = tmp_path / "state.json"
    fl = Flight(est_params={"state_file": str(path)}).run(200.0)
    assert fl.est.core.ekf.soc > 0.75
    fl.est = EstimatorMsgProcessor({"state_file": str(path)})
    assert fl.est.core.resumed
    fl.sim = BatterySimProcessor({"initial_soc": 0.45})   # another pack, in flight at once
    n0 = len(fl.endurance)
    fl.run(120.0)
    rows = [(t, e, s) for t, e, s, _ in fl.endurance[n0:]]
    assert fl.est.core.pack_reinits == 1
    assert not (rows[0][1].valid and rows[0][1].status == E.STATUS_OK)
    assert "re-initialised" in rows[0][1].status_text
    # a fresh start under load, as at power-up in flight: the convergence transient of the
    # filter's loaded initialisation (issue 12 "honest sigma", the filter's noise model) is
    # not judged here; once converged the estimate is within its sigma
    assert not _within_2_sigma([r for r in rows if r[0] >= 260.0])
    last = rows[-1][1]          # the new pack's SOC, honest (valid once sigma allows)
    assert abs(last.soc - rows[-1][2]) < min(0.05, 2 * last.soc_std)


@pytest.mark.parametrize("field,value", [("extra", None), ("adapted", None), ("x", "abc"),
                                         ("P", None), ("stamp_s", "x"), ("extra", {"power": 3})])
def test_malformed_state_file_ignored_with_warning(tmp_path, field, value):
    path = tmp_path / "state.json"
    Flight(est_params={"state_file": str(path)}).run(5.0)
    good = json.loads(path.read_text())
    path.write_text(json.dumps({**good, field: value}))
    est = EstimatorMsgProcessor({"state_file": str(path)})    # never raises
    assert not est.core.resumed and "ignored" in est.core.state_message
    out = est.on_battery(cv.make_battery_state(1.0, 12.3, -5.0), 1.0)
    assert out.estimator_state is not None


def test_ten_minute_gap_recovers_at_once():
    """Samples stop for 10 min (landed, or telemetry lost) and come back: the load during
    the gap is unknown, sigma says so, and the output is valid again at once."""
    fl = Flight().run(300.0)
    for _ in range(600):               # landed: the true pack rests 600 s at 0 A
        fl.sim.x = fl.sim.circuit.step(fl.sim.x, 0.0, 1.0)
    n0 = len(fl.endurance)
    fl.run(300.0, t_offset=600.0)      # and flies on; the stamps jumped 600 s
    rows = [(t, e, s) for t, e, s, _ in fl.endurance[n0:]]
    assert not rows[0][1].valid and "gap" in rows[0][1].status_text
    assert sum(e.valid for _, e, _ in rows[1:]) >= 0.98 * (len(rows) - 1)
    assert not _within_2_sigma(rows[:120])              # the minute after the gap
    # bounded, not perfect: after a 600 s flight + 600 s gap the adaptive filter (default)
    # had 266 of 1199 outputs beyond 2 sigma later on (max 2.2; 0 without the gap), and the
    # fixed BatteryEKF here 26 of 599 in the first minute (max 2.5): docs/hardening.md
    assert max(abs(e.soc - s) / e.soc_std for _, e, s in rows if e.valid) < 3.0


def test_resume_at_10x_sim_time_predicts_over_the_sim_gap(tmp_path):
    """Issue 27: kill -9 and resume at 10x sim time: the downtime is the 93 s of stamps,
    not the 7 s of wall-clock age of the state file (the stamp gap was refused as another
    time line because it exceeded the wall age + 60 s)."""
    from uav_prop_model.estimation import BatterySample, EstimatorProcessor
    path, wall = tmp_path / "state.json", [5000.0]
    params = {"state_file": str(path), "state_save_period_s": 1.0}
    proc = EstimatorProcessor(params, wall_clock=lambda: wall[0])
    for k in range(1200):                       # 120 s of stamps in 12 s of wall time
        t = 1000.0 + 0.1 * k
        wall[0] = 5000.0 + 0.01 * k
        proc.on_battery(BatterySample.discharging(t, 11.9, 6.0), t)
    assert proc.state.time_line_rate == pytest.approx(10.0, rel=0.02)
    wall[0] += 7.0                               # down 7 s of wall time = 70 s of sim ...
    proc = EstimatorProcessor(params, wall_clock=lambda: wall[0])
    assert proc.resumed
    gaps = []
    take = proc.state.take_resume_gap_s
    proc.state.take_resume_gap_s = lambda t: gaps.append(take(t)) or gaps[-1]
    t = 1000.0 + 0.1 * 1199 + 93.0               # ... and the stamps say 93 s
    proc.on_battery(BatterySample.discharging(t, 11.85, 6.0), t)
    assert gaps == [pytest.approx(t - 1119.0)]   # from the last save (stamps 1 s apart)


def test_resume_gap_on_another_time_line_is_the_wall_age_at_its_rate():
    from uav_prop_model.estimation.state_persistence import StatePersistence
    from types import SimpleNamespace
    sp = StatePersistence(SimpleNamespace(state_file="", state_save_period_s=1.0), lambda: 0.0)
    sp._resume_pending = (1000.0, 7.0, 10.0)
    assert sp.take_resume_gap_s(1093.0) == pytest.approx(93.0)
    sp._resume_pending = (1000.0, 7.0, 10.0)
    assert sp.take_resume_gap_s(5e8) == pytest.approx(70.0)     # a new time line
    sp._resume_pending = (1000.0, 7.0, 1.0)       # real time: 93 s of stamps in 7 s of wall
    assert sp.take_resume_gap_s(1093.0) == pytest.approx(7.0)   # is not this time line
    sp._resume_pending = (1000.0, 7.0, 1.0)
    assert sp.take_resume_gap_s(1050.0) == pytest.approx(50.0)  # within wall age + 60 s
