"""Fault injection through the processors: each case asserts its specific reaction
(docs/hardening.md, reactions table)."""
import json
import math

import pytest

from uav_prop_model.estimation.input_checks import check_battery, check_flight, Limits, StampMonitor
from uav_prop_model.forecast.mission import Mission
from uav_prop_model.ros import conversions as cv
from uav_prop_model.ros.battery_sim_node import BatterySimProcessor
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
from uav_prop_model.params import ParameterError
from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor
from uav_prop_msgs.msg import EnduranceEstimate

RATE_HZ = 10.0


class Flight:
    """mission -> propulsion -> battery sim -> estimator, with a hook on the measured sample."""

    def __init__(self, mission="docile", est_params=None, sim_params=None, est=None):
        self.m = Mission.builtin(mission)
        self.prop = PropulsionMsgProcessor()
        self.sim = BatterySimProcessor(sim_params)
        self.est = est or EstimatorMsgProcessor(est_params)
        self.t = 0.0
        self.last = None        # last Outputs
        self.endurance = []     # (t, EnduranceEstimate, true soc, climb rate)

    def run(self, seconds, hook=None, t_offset=0.0):
        n = int(round(seconds * RATE_HZ))
        for _ in range(n):
            t = self.t
            f = self.m.sample(min(t, self.m.duration_s))
            fc = cv.make_flight_condition(t + t_offset + 1e-3, f.airspeed_mps,
                                          f.climb_rate_mps, f.altitude_m)
            ps = self.prop.on_flight_condition(fc, t + t_offset)
            ps_sim = ps
            self.est.on_propulsion(ps, t + t_offset)
            for meas, truth in self.sim.on_propulsion(ps_sim, t):
                meas.header.stamp = cv.s_to_stamp(cv.stamp_to_s(meas.header.stamp) + t_offset)
                if hook is not None:
                    meas = hook(meas, t)
                    if meas is None:
                        continue
                self.prop.on_battery(meas, t + t_offset)
                self.last = self.est.on_battery(meas, t + t_offset)
                if self.last.endurance is not None:
                    self.endurance.append((t, self.last.endurance, truth.percentage,
                                           f.climb_rate_mps))
            self.t += 1.0 / RATE_HZ
        return self


# ----------------------------------------------------------------------------- spikes
def test_voltage_spike_2v_moves_soc_less_than_half_a_point():
    ref = Flight().run(200.0)
    spikes = {1000: +2.0, 1300: -2.0, 1600: +2.0}
    count = {"k": 0}

    def hook(meas, t):
        count["k"] += 1
        if count["k"] in spikes:
            meas.voltage += spikes[count["k"]]
        return meas

    hit = Flight().run(200.0, hook)
    assert abs(hit.est.core.ekf.soc - ref.est.core.ekf.soc) < 0.005
    # a spike inside the plausible voltage range is caught by the Mahalanobis gate, one
    # beyond it (+2 V on a full 3S pack > 13.5 V) by the input check: all counted
    gate = hit.est.core.ekf.n_rejected - ref.est.core.ekf.n_rejected
    checks = hit.est.core.inputs.batt_in.rejected - ref.est.core.inputs.batt_in.rejected
    assert gate >= 1 and gate + checks >= len(spikes)
    diag = {d.name: d for d in hit.est.core.diagnostics(hit.t)}
    assert diag["ekf"].values["gate_rejected"] == hit.est.core.ekf.n_rejected
    assert diag["battery input"].values["battery.rejected"] == hit.est.core.inputs.batt_in.rejected


def test_voltage_dropout_and_px4_sentinels_rejected_and_counted():
    k = {"n": 0}

    def hook(meas, t):
        k["n"] += 1
        if k["n"] % 50 == 0:
            meas.voltage = 0.0            # PX4 "no reading"
        elif k["n"] % 50 == 25:
            meas.voltage = math.nan
        return meas

    fl = Flight().run(120.0, hook)
    fl0 = Flight().run(120.0)
    assert abs(fl.est.core.ekf.soc - fl0.est.core.ekf.soc) < 0.005
    assert fl.est.core.inputs.batt_in.rejected >= 40
    reasons = fl.est.core.inputs.batt_in.reasons
    assert "voltage # V (sensor 'no reading' sentinel)" in reasons  # values masked
    r = check_battery(11.5, -1.0, Limits(3))
    assert r.voltage_ok and not r.current_ok and "sentinel" in r.current_reason


def test_invalid_sample_output_not_valid_and_says_why():
    fl = Flight(est_params={"initial_soc_sigma": 0.02}).run(30.0)
    msg = cv.make_battery_state(fl.t + 0.05, 0.0, 10.0)
    out = fl.est.on_battery(msg, fl.t + 0.05)
    assert out.endurance is not None and not out.endurance.valid
    assert "voltage 0 V" in out.endurance.status_text


def test_rejection_reasons_bounded_memory():
    """Every rejection carries its measured value; the counter keys do not (issue 12:
    +7.5 MB per hour on the ground before)."""
    from uav_prop_model.estimation.input_checks import MAX_REASONS, InputMonitor
    mon = InputMonitor("battery", 0.1)
    for k in range(20000):
        mon.reject(f"voltage {20.0 + k * 1e-3:g} V outside plausible [6, 13.5] V (3 cells)")
    assert len(mon.reasons) == 1 and mon.rejected == 20000
    for k in range(200):
        mon.reject(f"kind{chr(65 + k % 26)}{chr(65 + k // 26)} {k}")
    assert len(mon.reasons) <= MAX_REASONS + 1 and mon.reasons["other"] > 0


# ----------------------------------------------------------------------------- staleness
def test_stale_battery_detected_within_twice_the_period():
    fl = Flight().run(60.0)
    t_last = fl.est.core.last_sample_stamp_s
    period = fl.est.core.p["battery_period_s"]
    assert fl.est.check_staleness(t_last + 1.5 * period) is None
    out = fl.est.check_staleness(t_last + 2.0 * period + 1e-3)
    assert out is not None
    e = out.endurance
    assert not e.valid and e.status == EnduranceEstimate.STATUS_STALE
    assert "silent" in e.status_text
    diag = {d.name: d for d in fl.est.core.diagnostics(t_last + 0.5)}
    assert diag["battery input"].level == 3 and diag["battery input"].values["battery.stale"]


def test_stale_flight_condition_gives_invalid_propulsion_state():
    fl = Flight().run(5.0)
    t_last = fl.prop.core.flight_in.last_valid_s
    period = fl.prop.core.flight_in.period_s    # max(flight_period_s, the observed period)
    assert period >= fl.prop.core.p["flight_period_s"]
    assert fl.prop.check_staleness(t_last + 1.5 * period) is None
    ps = fl.prop.check_staleness(t_last + 2.0 * period + 1e-3)
    assert ps is not None and not ps.valid and "stale" in ps.status
    assert math.isnan(ps.predicted_battery_power_w)


def test_stale_model_current_not_used_and_said():
    """Current sensor missing and the model silent: no made-up current, not valid."""
    fl = Flight(sim_params={"publish_current": False}).run(30.0)
    t = fl.t + 5.0
    out = fl.est.on_battery(cv.make_battery_state(t, 11.6), t)
    assert not out.endurance.valid
    assert "no usable current" in out.endurance.status_text


# ----------------------------------------------------------------------------- time
def test_bag_loop_time_jump_back_resets_cleanly():
    fl = Flight(est_params={"initial_soc_sigma": 0.05}).run(120.0)
    soc_end = fl.est.core.ekf.soc
    # the bag starts over: stamps back to 0, a full pack again
    fl2 = Flight(est=fl.est)
    fl2.prop = fl.prop
    fl2.run(0.3)
    assert fl.est.core.resets == 1 and "jumped back" in fl.est.core.last_reset_reason
    assert fl.prop.core.resets == 1
    texts = " ".join(e.status_text for _, e, _, _ in fl2.endurance)
    assert "time jumped back" in texts
    fl2.run(60.0)
    assert abs(fl.est.core.ekf.soc - fl2.sim.soc) < 0.02
    assert fl.est.core.ekf.soc > soc_end
    assert any(e.valid for _, e, _, _ in fl2.endurance[-10:])


def test_duplicate_and_out_of_order_stamps_ignored():
    fl = Flight().run(20.0)
    n = fl.est.core.ekf.n_updates
    t = fl.est.core.last_sample_stamp_s
    for ts in (t, t - 0.05, t - 0.3):
        fl.est.on_battery(cv.make_battery_state(ts, 11.0, 5.0), ts)
    assert fl.est.core.ekf.n_updates == n and fl.est.core.resets == 0
    assert fl.est.core.inputs.batt_stamps.counts["duplicate"] == 1
    assert fl.est.core.inputs.batt_stamps.counts["out_of_order"] == 2
    m = StampMonitor(loop_jump_s=1.0)
    assert [m.classify(x) for x in (1.0, 1.0, 0.5, 2.0, 0.2)] == \
        ["new", "duplicate", "out_of_order", "new", "time_jump_back"]


def test_absurd_flight_inputs_invalid():
    p = PropulsionMsgProcessor()
    for i, (v, c, h) in enumerate([(0.0, 0, 100), (200.0, 0, 100), (14, math.nan, 100),
                                   (14, 0, math.inf), (-14, 0, 100)]):
        ps = p.on_flight_condition(cv.make_flight_condition(1.0 + i, v, c, h), 1.0 + i)
        assert not ps.valid and ps.status.startswith("invalid")
    ok = p.on_flight_condition(cv.make_flight_condition(10.0, 14, 0, 100), 10.0)
    assert ok.valid
    jump = p.on_flight_condition(cv.make_flight_condition(10.05, 14, 0, 900), 10.05)
    assert not jump.valid and "altitude jump" in jump.status
    assert not check_flight(14, 0, 900, 1.0, (0.95, 100.0)).ok


# ----------------------------------------------------------------------------- current
def test_missing_current_falls_back_to_model_and_says_so():
    fl = Flight(sim_params={"publish_current": False},
                est_params={"initial_soc_sigma": 0.02,   # the fallback, not the adaptation
                            "adapt_parameters": False}).run(60.0)
    e = fl.endurance[-1][1]
    assert e.valid and e.status == EnduranceEstimate.STATUS_DEGRADED
    assert "current from model" in e.status_text
    assert fl.last.estimator_state.current_source == "model"
    assert abs(fl.est.core.ekf.soc - fl.sim.soc) < 0.02


def test_px4_current_sentinel_falls_back_to_model():
    def hook(meas, t):
        meas.current = -1.0
        return meas
    # 60 s: started under load, the sag's error is in the sigma (issue 27): valid after ~35 s
    fl = Flight(est_params={"initial_soc_sigma": 0.02}).run(60.0, hook)
    e = fl.endurance[-1][1]
    assert "current from model" in e.status_text and "sentinel" in e.status_text


# ----------------------------------------------------------------------------- persistence
def test_restart_resumes_soc_within_one_point(tmp_path):
    path = tmp_path / "state.json"
    fl = Flight(est_params={"state_file": str(path)}).run(400.0)
    soc_before = fl.est.core.ekf.soc
    assert path.exists() and fl.est.core.state.saves > 100
    # the node restarts mid-flight: a new processor, the flight goes on
    est2 = EstimatorMsgProcessor({"state_file": str(path)})
    assert est2.core.resumed, est2.core.state_message
    fl.est = est2
    fl.run(1.0)
    assert abs(est2.core.ekf.soc - soc_before) < 0.01
    assert abs(est2.core.ekf.soc - fl.sim.soc) < 0.01
    e = fl.endurance[-1][1]
    assert e.valid, e.status_text     # no re-convergence from a 35 % sigma
    # a fresh start instead converges from the voltage, flagged not valid meanwhile
    fresh = EstimatorMsgProcessor()
    assert not fresh.core.resumed


def test_corrupt_or_mismatched_state_file_ignored_with_warning(tmp_path):
    path = tmp_path / "state.json"
    Flight(est_params={"state_file": str(path)}).run(20.0)
    good = json.loads(path.read_text())
    path.write_text("{not json")
    e = EstimatorMsgProcessor({"state_file": str(path)})
    assert not e.core.resumed and "corrupt" in e.core.state_message
    path.write_text(json.dumps({**good, "config_hash": "0" * 64}))
    e = EstimatorMsgProcessor({"state_file": str(path)})
    assert not e.core.resumed and "different pack" in e.core.state_message
    path.write_text(json.dumps({**good, "version": 99}))
    e = EstimatorMsgProcessor({"state_file": str(path)})
    assert not e.core.resumed and "version" in e.core.state_message
    path.write_text(json.dumps(good))
    e = EstimatorMsgProcessor({"state_file": str(path), "measurement_noise_v": 0.02})
    assert not e.core.resumed and "different pack" in e.core.state_message
    e = EstimatorMsgProcessor({"state_file": str(path), "state_max_age_s": 0.0},
                           wall_clock=lambda: good["saved_wall_s"] + 10.0)
    assert not e.core.resumed and "old" in e.core.state_message


# ----------------------------------------------------------------------------- parameters
def test_invalid_parameter_at_start_names_node_key_range():
    with pytest.raises(ParameterError) as exc:
        EstimatorMsgProcessor({"gate_sigma": 0.5})
    text = str(exc.value)
    assert "estimator_node" in text and "gate_sigma" in text and "[1, 1e+06]" in text
    with pytest.raises(ParameterError) as exc:
        PropulsionMsgProcessor({"max_airspeed_mps": 500.0})
    assert "propulsion_node" in str(exc.value) and "max_airspeed_mps" in str(exc.value)


def test_runtime_parameter_change_validated_in_processor():
    e = EstimatorMsgProcessor()
    ok, why = e.core.set_params({"gate_sigma": 3.0})
    assert ok and e.core.filter.cfg.gate_sigma == 3.0 and e.core.ekf.gate_sigma == 3.0
    # the NIS monitor clips at 4 gate^2: it must follow the new gate (it kept the old one)
    assert e.core.ekf.monitor.cap == 4.0 * 9.0
    ok, why = e.core.set_params({"reserve_soc": 0.95})
    assert not ok and "reserve_soc" in why and "[0, 0.9]" in why
    ok, why = e.core.set_params({"battery_file": "/x.yaml"})
    assert not ok and "read-only" in why
    p = PropulsionMsgProcessor()
    ok, why = p.core.set_params({"min_airspeed_mps": 70.0})
    assert not ok and "below max_airspeed_mps" in why


# ----------------------------------------------------------------------------- climbs
def test_no_false_alarm_on_climbs_dynamic_mission():
    """On the dynamic mission the endurance estimate does not fall below the true remaining
    time by more than its own lower-bound margin during climbs (PX4 fixed-wing climb bug)."""
    fl = Flight("dynamic").run(Mission.builtin("dynamic").duration_s)
    rows = fl.endurance
    t_res = next(t for t, _, soc, _ in rows if soc <= 0.2)
    checked = 0
    for t, e, soc, climb in rows:
        if not e.valid or t >= t_res:
            continue
        if "model not trusted" in e.status_text:
            # issue 23: the model's power is used only once the model earned its trust
            # (model_trust_earn_s of agreement with V x I); before, the measured power, said
            assert t <= fl.est.core.p.model_trust_earn_s + 1.0, (t, e.status_text)
            continue
        truth = t_res - t
        shortfall = truth - e.endurance_s
        if climb > 0.0:
            checked += 1
            assert shortfall <= max(e.endurance_s - e.endurance_lower_s, 0.0) + 1.0, \
                (t, e.endurance_s, e.endurance_lower_s, truth)
    assert checked > 500
    # and in the 2 m/s initial climb the estimate is of the mission's order, not 1/3 of it
    early = [(t, e) for t, e, _, c in rows if e.valid and 60 < t < 100 and c == 2.0]
    assert early and all(e.endurance_s > 0.8 * (t_res - t) for t, e in early)


def test_a_dropped_stamp_warns_while_recent_and_is_named():
    """A live DDS graph delivered one battery sample twice at start-up (test_dash_tmux, one
    CI run in three): the dropped duplicate kept the time diagnostic WARN for the whole
    flight with the text "0 resets", which did not say why. Now it warns for
    IRREGULAR_STAMP_WARN_S of stamps and names the dropped stamps; the counts stay."""
    from uav_prop_model.estimation.input_checks import IRREGULAR_STAMP_WARN_S
    fl = Flight().run(20.0)
    t = fl.est.core.last_sample_stamp_s
    fl.est.on_battery(cv.make_battery_state(t, 11.0, 5.0), t)      # the same stamp again

    def time_diag():
        return {x.name: x for x in fl.est.core.diagnostics(fl.t)}["time"]
    d = time_diag()
    assert d.level == 1 and "1 duplicate and 0 out-of-order stamps dropped" in d.message
    fl.run(IRREGULAR_STAMP_WARN_S + 2.0)
    d = time_diag()
    assert d.level == 0 and d.values["duplicate_stamps"] == 1, d
    assert "1 duplicate" in d.message
