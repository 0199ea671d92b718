"""A re-initialisation is a beginning, not an answer (issue 27 items 2 and 5, the swap parts).

Each case flies the docile mission through the nodes' message processors against the simulated
pack (bench.fault_cases.Run) and judges the outputs against the truth (bench.fault_cases.judge):
after a sign flip, a restart without state, a swap on the ground or in flight, the estimate
starts again with the sigma of what is known and is not OK until it earned it; a swap on the
ground to a pack the old step rule could not see is detected from the rest voltage against
the prediction; a rest voltage relaxing after a deep discharge is not a swap."""
import pytest

from uav_prop_model.bench.fault_cases import Run, judge
from uav_prop_model.estimation.fault_checks import SwapDetector
from uav_prop_model.ros import conversions as cv


def _judge(run, onset):
    return judge("case", run.rows, onset, 0.0)


def _faults(run):
    return {d.name: d for d in run.est.core.diagnostics(run.t)}["faults"]


def _flip_from(t0):
    def hook(m, t):
        if t >= t0:
            m.current = -m.current
        return m
    return hook


def test_sign_flip_from_boot_restarts_from_the_loaded_voltage_not_ok_until_a_rest():
    run = Run().fly(400.0, _flip_from(0.0))
    res = _judge(run, 0.0)
    core = run.est.core
    assert core.pack_reinits == 1 and core.last_reset_reason.startswith("current sign flip")
    assert res["beyond_2sigma_pct"] <= 10.0
    assert res["ok_beyond_4sigma"] == 0
    t_fix = core.faults.current_check.first_detected_s
    later = [r for r in run.rows if r.t > t_fix + 1.0 and r.valid]
    assert later and all(r.status != 0 for r in later)     # main: OK after the re-init
    assert all("under load" in r.text for r in later)


def test_restart_in_flight_without_state_is_not_ok_until_earned():
    run = Run().fly(300.0)
    run.restart().fly(900.0)
    res = _judge(run, 300.0)
    assert res["confident_wrong"] == 0                 # main: 306
    assert res["beyond_2sigma_pct"] <= 10.0            # main: 13.1 %
    assert res["flagged_after_s"] <= 60.0              # main: never
    later = [r for r in run.rows if r.t > 310.0 and r.valid]
    assert later and all(r.status != 0 for r in later)  # no rest in this flight
    assert all("under load" in r.text for r in later)


def test_ground_swap_to_a_pack_the_step_rule_misses_is_detected_at_rest():
    run = Run().fly(3000.0, until_soc=0.30).rest(60.0)
    onset = run.t
    run.new_pack(0.50).rest(60.0)
    run.t_mission = 0.0
    run.fly(900.0)
    res = _judge(run, onset)
    f = _faults(run)
    assert f.values["swaps"] == 1                      # main: 0 (a step < 0.1 V/cell)
    assert f.values["last_swap"].startswith("voltage")
    rest = [r for r in run.rows if onset + 5.0 <= r.t <= onset + 60.0]
    assert all(abs(r.soc - 0.5) < 0.02 for r in rest)  # from the new pack's rest voltage
    assert res["valid_pct"] > 90.0                     # main: 72 %
    assert res["max_valid_error_pts"] < 5.0            # main: 20 points
    assert res["ok_beyond_4sigma"] == 0


def test_hot_swap_in_flight_detected_and_valid_again_honestly():
    run = Run().fly(300.0)
    run.new_pack(1.0)
    run.fly(600.0)
    res = _judge(run, 300.0)
    assert _faults(run).values["swaps"] == 1           # main: 0 (only gate rejections)
    assert res["valid_pct"] > 80.0                     # main: 31 %
    assert res["max_valid_error_pts"] < 5.0            # main: 13.4 points
    assert res["beyond_2sigma_pct"] <= 10.0
    assert res["ok_beyond_4sigma"] == 0


def test_swap_detector_a_step_at_rest_beyond_the_prediction_sigma():
    sw = SwapDetector(3, 0.5, 0.1)
    for _ in range(20):        # the old pack, rested: fits its prediction (+/- 20 mV)
        assert sw.observe(11.30, 0.0, 11.30, True, "", 0.02) == ""
    why = [sw.observe(11.50, 0.0, 11.30, True, "", 0.02) for _ in range(5)]
    assert why[:4] == [""] * 4 and why[4].startswith("voltage 11.50 V")   # main: no swap


def test_swap_detector_a_rest_voltage_relaxing_is_not_a_swap():
    """After a deep discharge the rest voltage rises for minutes, faster or further than a
    circuit predicts: a drift of the innovation, never a step (main: 'swap' once it is
    0.1 V/cell off)."""
    sw = SwapDetector(3, 0.5, 0.1)
    for k in range(1200):      # 120 s at 10 Hz, rising 0.5 V above the prediction
        v = 10.0 + 0.5 * (1.0 - 0.99 ** k)
        assert sw.observe(v, 0.0, 10.0, True, "", 0.02) == "", k
    assert sw.swaps == 0


def test_landing_after_a_deep_discharge_relaxing_is_no_swap_and_no_pack_fault():
    """Flown to 5 %, landed: the pack relaxes (the simulator's own relaxation, Run.relax) and,
    as real packs do after a deep discharge, recovers more and faster than the circuit holds
    (diffusion: +0.2 V/cell within a second of the current's drop, on top). A rise at rest
    while the pack relaxes is the landing, not another pack (main: 'battery swap / hot plug'
    5 samples after landing, re-initialised)."""
    run = Run().fly(6000.0, until_soc=0.05)
    onset, est, sim = run.t, run.est, run.sim
    for k in range(1200):
        t = onset + 0.1 * k
        sim.x = sim.circuit.step(sim.x, 0.0, 0.1)
        v = sim.circuit.terminal_voltage_v(sim.x, 0.0) + 0.6 * (1.0 - 0.7 ** (k + 1))
        run._keep(est.on_battery(cv.make_battery_state(t, v, 0.0), t), sim.soc, t)
    run.t = onset + 120.0
    run.relax(60.0)                     # and the simulator's own relaxation, with its noise
    f = _faults(run)
    assert f.values["swaps"] == 0
    assert not f.values["pack_fault"]
    assert est.core.pack_reinits == 0
    after = [r for r in run.rows if r.t >= onset]
    assert not any("swap" in r.text or "fewer cells" in r.text for r in after)


@pytest.mark.parametrize("case", ["restart", "time jump"])
def test_a_loaded_reinit_holds_the_sag_error_until_a_rest(case):
    """Re-initialised under load: sigma >= the sag's error through the OCV slope and not OK;
    after landing (a rest voltage) the anchor is earned: OK again."""
    def future_once(m, t):
        if abs(t - 300.0) < 0.05:
            m.header.stamp = cv.s_to_stamp(t + 1e6)
        return m
    run = Run().fly(300.0)
    if case == "restart":
        run.restart().fly(120.0)
    else:
        run.fly(120.0, future_once)
    f = run.est.core.filter
    assert f.anchor.loaded
    assert f.soc_sigma() >= f.anchor_floor() > 0.0
    assert run.rows[-1].status != 0
    run.rest(30.0)
    assert not f.anchor.loaded and f.anchor_floor() == 0.0
    assert run.rows[-1].status == 0 or "under load" not in run.rows[-1].text
