"""Processor unit tests (no DDS), conversions, parameters, params files, launch file, CLI."""
import ast
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.ros.battery_sim_node import BatterySimProcessor  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor  # noqa: E402
from uav_prop_model.ros.graph import NODES  # noqa: E402
from uav_prop_model.ros.mission_player_node import MissionPlayerProcessor  # noqa: E402
from uav_prop_model.params import ParameterError, validate_all  # noqa
from uav_prop_model.ros.params import read_params_file  # noqa
from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "src" / "uav_prop_model"


@pytest.fixture(scope="module")
def prop():
    return PropulsionMsgProcessor()


def _offline(t0=0.0, t1=200.0, est_params=None, sim_params=None):
    """The processors chained directly (what the bag-replay issue will do)."""
    mp = MissionPlayerProcessor({"start_time_s": t0, "end_time_s": t1})
    pp, bs = PropulsionMsgProcessor(), BatterySimProcessor(sim_params)
    es = EstimatorMsgProcessor(est_params)
    ends, truths = [], []
    while not mp.done:
        fc = mp.next_tick(0.0)
        t = mp.last_tick_s
        ps = pp.on_flight_condition(fc, t)
        es.on_propulsion(ps, t)
        for meas, truth in bs.on_propulsion(ps, t):
            pp.on_battery(meas, t)
            out = es.on_battery(meas, t)
            truths.append((t, truth.percentage))
            if out.endurance is not None:
                ends.append(out.endurance)
    return ends, np.array(truths), bs, es


# ---------------------------------------------------------------- conversions
def test_battery_state_sign_convention():
    m = cv.make_battery_state(1.0, 12.0, 7.5, 0.5, 7.0, 6.6, cells=3)
    assert m.current == -7.5                       # ROS: negative while discharging
    assert cv.discharge_current_from_battery_state(m) == 7.5
    assert m.charge == pytest.approx(3.5) and m.percentage == 0.5
    assert math.isnan(cv.make_battery_state(1.0, 12.0).current)   # not measured -> NaN
    from uav_prop_model.estimation.propulsion_inputs import battery_reading
    assert math.isnan(battery_reading(cv.battery_sample(cv.make_battery_state(1.0, 12.0))
                                      ).discharge_current_a)
    assert not battery_reading(cv.battery_sample(cv.make_battery_state(1.0, 0.0, 5.0))
                               ).voltage_valid
    # one rule for the -1 A "not measured" sentinel (input_checks.check_battery): the
    # propulsion node read it as a 1 A discharge before
    assert math.isnan(battery_reading(cv.battery_sample(cv.make_battery_state(1.0, 12.0, 1.0))
                                      ).discharge_current_a)
    assert battery_reading(cv.battery_sample(cv.make_battery_state(1.0, 12.0, 1.5))
                           ).discharge_current_a == 1.5


def test_nan_fill_and_stamps():
    from uav_prop_msgs.msg import EstimatorState, PropulsionState
    m = cv.nan_fill(PropulsionState())
    assert math.isnan(m.motor.efficiency) and math.isnan(m.flight.airspeed_mps)
    e = cv.nan_fill(EstimatorState())
    assert all(math.isnan(v) for v in e.covariance)
    assert cv.stamp_to_s(cv.s_to_stamp(1234.56789)) == pytest.approx(1234.56789, abs=1e-9)


# ---------------------------------------------------------------- propulsion
def test_propulsion_valid_and_invalid(prop):
    ok = prop.on_flight_condition(cv.make_flight_condition(1.0, 14.0, 0.0, 300.0), 1.0)
    assert ok.valid and ok.status == "ok" and not ok.battery_measured
    assert ok.predicted_battery_power_w == pytest.approx(
        ok.esc.input_power_w + ok.payload_power_w, rel=1e-9)
    assert 0 < ok.overall_efficiency < 1 and ok.battery.soc <= 1.0
    for v, c, h in ((math.nan, 0, 0), (-3.0, 0, 0), (14.0, 15.0, 0), (14.0, 0, -1e4)):
        bad = prop.on_flight_condition(cv.make_flight_condition(2.0, v, c, h), 2.0)
        assert not bad.valid and bad.status.startswith("invalid")
        assert math.isnan(bad.predicted_discharge_current_a)


def test_propulsion_uses_measured_voltage():
    p = PropulsionMsgProcessor()
    p.on_battery(cv.make_battery_state(1.0, 11.5, 6.0), 1.0)
    m = p.on_flight_condition(cv.make_flight_condition(1.0, 14.0, 0.0, 300.0), 1.0)
    assert m.battery_measured and abs(m.esc.input_voltage_v - 11.5) < 0.01
    assert math.isnan(m.battery.soc)
    # stale measurement -> own circuit again
    m2 = p.on_flight_condition(cv.make_flight_condition(10.0, 14.0, 0.0, 300.0), 10.0)
    assert not m2.battery_measured and m2.esc.input_voltage_v > 12.0


def test_propulsion_own_battery_discharges():
    p = PropulsionMsgProcessor({"use_measured_battery": False})
    socs = [p.on_flight_condition(cv.make_flight_condition(t, 14.0, 0.0, 300.0), t).battery.soc
            for t in np.arange(0.0, 60.0, 0.05)]
    i = 5.9  # ~A in cruise
    assert socs[-1] < socs[0]
    assert (socs[0] - socs[-1]) * 2.64e4 == pytest.approx(i * 60, rel=0.05)


# ---------------------------------------------------------------- battery sim
def test_battery_sim_rate_noise_seed_and_mismatch():
    from uav_prop_msgs.msg import PropulsionState
    def run(seed):
        bs = BatterySimProcessor({"seed": seed})
        out = []
        for k in range(201):
            ps = cv.nan_fill(PropulsionState())
            ps.header.stamp = cv.s_to_stamp(k * 0.05)
            ps.valid, ps.predicted_discharge_current_a = True, 10.0
            out += bs.on_propulsion(ps, k * 0.05)
        return bs, out
    bs, out = run(1)
    assert len(out) == 101                                  # 10 Hz over 10 s, both ends
    v = np.array([m.voltage for m, _ in out])
    vt = np.array([t.voltage for _, t in out])
    assert np.all(np.abs(np.round(v / 0.01) * 0.01 - v) < 1e-9)   # quantised
    assert 0.003 < np.std(v - vt) < 0.03
    assert out[-1][0].current == pytest.approx(-10.0, abs=0.5)
    assert [m.voltage for m, _ in run(1)[1]] == list(v)          # seeded
    assert bs.params.c_max_c == pytest.approx(0.97 * bs.base.c_max_c)
    assert bs.params.r_i_ohm == pytest.approx(1.10 * bs.base.r_i_ohm)
    # same OCV curve (only the usable charge scaled)
    x = bs.circuit.initial_state(0.5)
    from uav_prop_model.battery.circuit import BatteryCircuit
    base = BatteryCircuit(bs.base)
    assert bs.circuit.open_circuit_voltage_v(x) == pytest.approx(
        base.open_circuit_voltage_v(base.initial_state(0.5)), rel=1e-9)


# ---------------------------------------------------------------- estimator
def test_estimator_offline_converges_and_bounds():
    ends, truth, _, es = _offline(0.0, 200.0, {"initial_soc": 0.7})
    t = np.array([cv.stamp_to_s(e.header.stamp) for e in ends])
    soc = np.array([e.soc for e in ends])
    err = soc - np.interp(t, truth[:, 0], truth[:, 1])
    assert abs(err[0]) > 0.25 and np.all(np.abs(err[t >= 120.0]) < 0.02)
    assert not ends[0].valid and ends[0].status == ends[0].STATUS_INITIALIZING
    last = ends[-1]
    assert last.valid and last.status == last.STATUS_OK
    assert last.endurance_lower_s <= last.endurance_s <= last.endurance_upper_s
    assert last.limit == "reserve_soc" and last.reserve_soc == 0.2


def test_estimator_current_from_model_when_not_measured():
    ends, *_ = _offline(300.0, 330.0, {"initial_soc": 0.85}, {"publish_current": False})
    last = ends[-1]
    assert last.status == last.STATUS_DEGRADED and "current from model" in last.status_text


def test_estimator_never_raises_on_garbage():
    from sensor_msgs.msg import BatteryState
    from uav_prop_msgs.msg import PropulsionState
    es = EstimatorMsgProcessor()
    for k, (v, i) in enumerate([(math.nan, math.nan), (0.0, 5.0), (1e9, 1e9), (-1.0, -1.0)]):
        out = es.on_battery(cv.make_battery_state(0.1 * k, v, i), 0.1 * k)
        assert out.endurance is not None and not out.endurance.valid
    es.on_propulsion(cv.nan_fill(PropulsionState()), 1.0)
    out = es.on_battery(BatteryState(), 1.0)           # all-zero message
    assert not out.endurance.valid


# ---------------------------------------------------------------- mission player
def test_mission_player_grid_and_lockstep():
    mp = MissionPlayerProcessor({"rate_hz": 20.0, "end_time_s": 1.0,
                                 "lockstep_timeout_s": 0.5})
    assert mp.n_ticks == 21
    m0 = mp.next_tick(0.0)
    assert cv.stamp_to_s(m0.header.stamp) == 0.0 and m0.airspeed_mps == 14.0
    assert not mp.lockstep_ready(0.1)           # tick 0 not acknowledged yet
    mp.on_propulsion_ack(0.0)
    assert mp.lockstep_ready(0.1)
    mp.next_tick(0.1)
    mp.on_propulsion_ack(0.05)
    mp.on_estimator_ack(-1.0)                    # estimator lagging by > max lead
    assert not mp.lockstep_ready(0.2)
    assert mp.lockstep_ready(0.7) and mp.timeouts == 1   # watchdog
    while not mp.done:
        mp.next_tick(1.0)
    assert mp.last_tick_s == 1.0


def test_mission_player_speed_schedule():
    mp = MissionPlayerProcessor({"speed": 10.0, "rate_hz": 20.0})
    assert mp.ticks_due(0.0) == 1 and mp.ticks_due(1.0) == 201


# ---------------------------------------------------------------- parameters
def test_parameter_errors_are_clear():
    from uav_prop_model.ros.estimator_node import PARAMS
    with pytest.raises(ParameterError, match=r"estimator_node: parameter 'reserve_soc' = 1.5 "
                                             r"is outside the allowed range \[0, 0.9\]"):
        validate_all("estimator_node", PARAMS, {"reserve_soc": 1.5})
    with pytest.raises(ParameterError, match="unknown parameter"):
        validate_all("estimator_node", PARAMS, {"reserve_sco": 0.2})
    with pytest.raises(ParameterError, match="one of 'auto'"):
        validate_all("estimator_node", PARAMS, {"current_source": "x"})
    assert math.isnan(validate_all("estimator_node", PARAMS, {})["initial_soc"])
    with pytest.raises(ParameterError, match="initial_soc"):
        validate_all("estimator_node", PARAMS, {"initial_soc": 1.2})


@pytest.mark.parametrize("node", sorted(NODES))
def test_params_file_matches_declarations(node):
    path = ROOT / "config" / f"{node}.yaml"
    values = read_params_file(path, node)
    specs = NODES[node][1]
    assert set(values) == set(specs), (f"{path} and {node} PARAMS differ in {set(values) ^ set(specs)}: "
                                       "run python -m uav_prop_model.cli.params_files")
    validate_all(node, specs, values)
    lines = path.read_text().splitlines()
    for i, line in enumerate(lines):                  # every key has a comment above it
        if line.startswith("    ") and not line.strip().startswith("#") and ":" in line:
            assert lines[i - 1].strip().startswith("#"), line


def test_launch_file_static():
    """Every executable the launch file names is a console_script; every params file exists."""
    tree = ast.parse((PKG / "launch" / "uav_prop.launch.py").read_text())
    setup = ast.parse((PKG / "setup.py").read_text())
    scripts = {}
    for node in ast.walk(setup):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                " = " in node.value and ":" in node.value:
            name, target = (s.strip() for s in node.value.split("="))
            scripts[name] = target
    executables, params = [], []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            fn = getattr(node.func, "id", getattr(node.func, "attr", ""))
            if fn == "Node":
                kw = {k.arg: k.value for k in node.keywords}
                executables.append(kw["executable"].value)
            if fn == "_params":
                params.append(node.args[0].value)
    assert sorted(executables) == sorted(list(NODES) + ["mavlink_bridge"])   # + the autopilot link
    for exe in executables:
        assert exe in scripts, exe
        mod, func = scripts[exe].split(":")
        path = PKG / (mod.replace(".", "/") + ".py")
        assert path.exists() and f"def {func}(" in path.read_text(), scripts[exe]
    for name in params:
        assert (ROOT / "config" / f"{name}.yaml").exists(), name


def test_bad_parameter_exits_nonzero_without_traceback():
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-m", "uav_prop_model.ros.estimator_node", "--ros-args",
                        "-p", "reserve_soc:=1.5"], capture_output=True, text=True, env=env,
                       timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    assert "estimator_node" in r.stderr and "reserve_soc" in r.stderr and "0.9" in r.stderr


def test_battery_sim_survives_foreign_and_garbage_inputs():
    from uav_prop_msgs.msg import PropulsionState

    def ps(t, i, valid=True):
        m = cv.nan_fill(PropulsionState())
        m.header.stamp = cv.s_to_stamp(t)
        m.valid, m.predicted_discharge_current_a = valid, i
        return m
    bs = BatterySimProcessor()
    assert len(bs.on_propulsion(ps(100.0, 10.0), 0.0)) == 1
    assert bs.on_propulsion(ps(50.0, 10.0), 0.0) == [] and bs.out_of_order == 1
    out = bs.on_propulsion(ps(1e9, 1e6), 0.0)          # huge jump: no flood of samples
    assert len(out) == 1 and bs.gaps == 1
    for k in range(1, 2000):                          # clipped current drains the pack...
        out = bs.on_propulsion(ps(1e9 + k, 1e6), 0.0)
    assert bs.soc <= 0.01 and all(math.isfinite(v) for v in bs.x)   # ...and stops at empty
    assert all(math.isfinite(m.voltage) for m, _ in out)
    bs.on_propulsion(ps(2e9, math.nan, valid=False), 0.0)
