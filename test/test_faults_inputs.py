"""Issue 27 (items 4 and 5, the input parts): bursts, 1 kHz, regeneration, no sag, idle
spin-up -- each flown through the estimator's message processors against the simulated pack
(bench/fault_cases.py's Run) and judged against the truth."""
import math
from pathlib import Path
from types import SimpleNamespace

from uav_prop_model.bench.fault_cases import OK, RATE_HZ, Run, case_runs, judge
from uav_prop_model.estimation.input_checks import InputMonitor, check_battery


def _z(row) -> float:
    return abs(row.soc - row.truth) / max(row.soc_std, 1e-9)


def _diag(run, name):
    return next(d for d in run.est.core.diagnostics(run.t) if d.name == name)


# ----------------------------------------------------------------------------- bursts
def test_delivery_jitter_is_tolerated_but_a_real_silence_is_stale():
    mon = InputMonitor("battery", 0.1)
    t = 0.0
    for burst in range(10):                     # stamps 10 Hz, delivered once a second
        arrival = float(burst + 1)
        for k in range(10):
            t = burst + (k + 1) * 0.1
            mon.arrived(arrival)
            mon.stamped(t, arrival)
            mon.accept(arrival)
    assert 0.85 <= mon.jitter_s <= 0.95
    assert not mon.is_stale(10.9)               # between two bursts: not stale
    assert mon.is_stale(10.0 + mon.stale_after_s + 0.01)   # the next burst missing: stale
    steady = InputMonitor("battery", 0.1)       # on time: no tolerance added
    for k in range(100):
        steady.arrived(k * 0.1)
        steady.stamped(k * 0.1, k * 0.1 + 0.02)
        steady.accept(k * 0.1)
    assert steady.jitter_s < 1e-9 and steady.is_stale(9.9 + 0.21)


def test_bursts_of_10_per_second_are_valid_and_the_diagnostics_agree():
    run = Run().fly(300.0, arrival=lambda t: t if abs(t - round(t)) < 0.05 else None)
    rows = [r for r in run.rows if r.t > 60.0]            # past the start-up
    assert sum(r.valid for r in rows) > 0.95 * len(rows)  # main: 0 %
    assert not any("silent" in r.text for r in rows)
    valid = [r for r in rows if r.valid]
    assert sum(_z(r) > 2.0 for r in valid) <= 0.1 * len(valid)
    d = _diag(run, "battery input")
    assert d.level == 0 and d.values["battery.delivery_jitter_s"] > 0.5, d.message


# ----------------------------------------------------------------------------- 1 kHz
def test_sample_window_averages_fast_inputs_only():
    from uav_prop_model.estimation.sample_window import SampleWindow
    w = SampleWindow(0.1)
    ok = check_battery(11.5, -6.0)
    assert w.take(0.0, ok) is ok                  # the first sample passes
    assert w.take(0.1, ok) is ok                  # 10 Hz: every sample is an update
    out = [w.take(0.1 + k * 1e-3, check_battery(11.5 + (k % 2) * 0.02, -(6.0 + k % 2)))
           for k in range(1, 76)]
    assert all(o is None for o in out[:-1]) and out[-1] is not None
    assert math.isclose(out[-1].voltage_v, 11.5 + 0.02 * 38 / 75, rel_tol=1e-9)
    assert math.isclose(out[-1].discharge_current_a, 6.0 + 38 / 75, rel_tol=1e-9)
    bad = check_battery(0.0, -6.0)                # a bad voltage passes through (said)
    assert w.take(0.2, bad) is bad


def test_sample_window_weighs_each_sample_by_its_stamp_gap():
    """Uneven stamps (the real Solar Surfer's 5 Hz log opens with a pair 10 ms apart): a
    sample standing for 10 ms weighs 1/20 of the next one standing for 190 ms (equal weights
    made the window's voltage and charge half the held sample's)."""
    from uav_prop_model.estimation.sample_window import SampleWindow
    w = SampleWindow(0.1)
    assert w.take(0.0, check_battery(12.0, -2.0)) is not None       # the first passes
    assert w.take(0.01, check_battery(11.0, -21.0)) is None         # held (10 ms)
    out = w.take(0.2, check_battery(12.0, -2.0))                    # 190 ms
    assert math.isclose(out.voltage_v, (0.01 * 11.0 + 0.19 * 12.0) / 0.2, rel_tol=1e-9)
    assert math.isclose(out.discharge_current_a, (0.01 * 21.0 + 0.19 * 2.0) / 0.2,
                        rel_tol=1e-9)


def test_1_khz_is_as_valid_and_honest_as_10_hz():
    res = {}
    for hz in (10.0, 1000.0):
        run = Run(sim_params={"rate_hz": hz}).fly(120.0)
        e = run.est.core.ekf
        res[hz] = (judge(str(hz), run.rows, 0.0, 0.0), e.n_rejected, e.resistance_scale)
    (slow, rej10, kr10), (fast, rej1k, kr1k) = res[10.0], res[1000.0]
    assert rej1k == 0                                       # main: 2772 in 120 s
    assert fast["valid_pct"] >= slow["valid_pct"] - 5.0     # main: 21 % against 77 %
    assert fast["beyond_2sigma_pct"] <= 10.0 and fast["ok_beyond_4sigma"] == 0
    assert abs(kr1k - kr10) < 0.3                           # main: k_r 0.35 in 20 s


# ----------------------------------------------------------------------------- regen
def test_regenerative_current_is_not_a_restart():
    run, onset = case_runs(Path("/tmp"))["regen -5 A for 30 s"]()
    core = run.est.core
    assert core.pack_reinits == 0                           # main: re-initialised at 302 s
    valid = [r for r in run.rows if r.valid]
    assert not any(_z(r) > 2.0 and r.status == OK for r in valid)   # main: 9
    assert max(abs(r.soc - r.truth) for r in valid if r.t > onset) < 0.03   # main: 0.05
    after = [r for r in run.rows if r.t > onset + 40.0]     # 10 s after it ended: OK again
    assert core.faults.current_check.fault == "ok"
    assert sum(r.status == OK for r in after) > 0.9 * len(after)


# ----------------------------------------------------------------------------- no sag
def test_a_voltage_that_does_not_sag_is_said_and_the_resistance_kept_at_its_prior():
    run = Run()

    def flat(m, t):
        m.voltage = round(run.sim.circuit.open_circuit_voltage_v(run.sim.x), 2)
        return m
    run.fly(400.0, flat)
    rows = [r for r in run.rows if r.t > 70.0]     # the current first changes at 61 s
    assert rows and all(r.status != OK for r in rows)                # main: OK throughout
    assert all("no sag under load" in r.text for r in rows if r.valid)
    valid = [r for r in run.rows if r.valid]
    assert sum(_z(r) > 2.0 for r in valid) <= 0.1 * len(valid)       # main: 15 %
    e = run.est.core.ekf
    assert e.resistance_scale == 1.0 and e.slow_resistance_scale == 1.0  # main: 0.2
    d = _diag(run, "battery input")
    assert d.level == 1 and "suspect voltage sensor or simulated battery" in d.message


def test_a_pack_that_sags_is_not_flagged():
    run = Run().fly(400.0)
    assert run.est.core.inputs.sag.detections == 0
    assert not any("no sag" in r.text for r in run.rows)


# ----------------------------------------------------------------------------- the pad
def test_idle_spin_up_on_the_pad_gives_no_gate_rejections():
    run = Run().rest(60.0)
    idle = SimpleNamespace(valid=True, predicted_discharge_current_a=3.0)
    for _ in range(int(15.0 * RATE_HZ)):           # motors idling, 3 A for 15 s
        for meas, truth in run.sim.on_propulsion(idle, run.t):
            run._deliver(meas, truth.percentage, run.t, None)
        run.t += 1.0 / RATE_HZ
    e = run.est.core.ekf
    assert e.n_rejected == 0
    spin = [r for r in run.rows if r.t >= 60.0]
    assert spin and not any("rejected" in r.text or "fault" in r.text for r in spin)
    assert all(_z(r) <= 2.0 for r in spin if r.valid)
