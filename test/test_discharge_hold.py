"""The SOC shown under a discharge current never rises while valid (issue 24, item 5):
estimation/discharge_hold.py, on its own and on the real PX4 quadrotor log whose SOC rose
0.572 -> 0.623 within 0.6 s of its first valid output at 0.6 A."""
import math

import numpy as np
import pytest

from uav_prop_model.estimation.discharge_hold import DischargeHold


C = 1000.0      # usable capacity [C] of these cases
TAU = 25.0      # the pack's slow time constant [s]


def show(h, soc, t, discharging=True, valid=True, started=0.0, sigma=0.02):
    return h.show(soc, sigma, t, discharging=discharging, valid=valid, started_s=started,
                  capacity_c=C, tau_s=TAU, release_s=30.0)


def test_a_rise_under_discharge_is_held_and_never_shown():
    h = DischargeHold()
    assert show(h, 0.60, 0.0) == (0.60, 0.02)
    h.draw(10.0)                                    # 1 % of the pack drawn in 0.5 s
    soc, sig = show(h, 0.65, 0.5)                   # the filter stepped up 5 points
    close = 0.06 * -math.expm1(-0.5 / TAU)          # the gap closes on tau_s ...
    assert soc == pytest.approx(0.59 + close) and soc < 0.60    # ... by falling slower
    assert sig == pytest.approx(math.hypot(0.02, 0.65 - soc)) and h.gap_soc > 0.05
    h.draw(-50.0)                                   # regenerating: nothing drawn
    assert show(h, 0.66, 1.0)[0] == pytest.approx(soc)          # not one step up
    h.draw(10.0)
    assert show(h, 0.50, 1.5) == (0.50, 0.02)       # the filter's lower: followed


def test_a_kept_rise_closes_on_the_slow_time_constant_without_a_rise():
    h = DischargeHold()
    shown, filt = [show(h, 0.60, 0.0)[0]], [0.65]   # the filter stays 5 points up
    for k in range(1, 1200):                        # 10 min at 0.5 s, 0.02 % per output
        h.draw(0.2)
        filt.append(filt[-1] - 0.0002)
        shown.append(show(h, filt[-1], 0.5 * k)[0])
    assert max(np.diff(shown)) <= 0.0
    assert filt[-1] - shown[-1] < 0.001             # after ~20 tau_s: the filter's again
    assert filt[20] - shown[20] > 0.03              # 10 s in: mostly still held


def test_a_short_rest_keeps_the_hold_a_long_one_or_a_new_start_ends_it():
    h = DischargeHold()
    show(h, 0.60, 0.0)
    assert show(h, 0.64, 1.0, discharging=False)[0] == 0.60    # one idle sample
    assert show(h, 0.64, 2.0)[0] == 0.60                        # (nothing drawn)
    assert show(h, 0.64, 10.0, discharging=False)[0] == 0.60
    assert show(h, 0.64, 40.0, discharging=False)[0] == 0.64    # rested 30 s
    assert show(h, 0.66, 41.0)[0] == 0.66                       # a new discharge
    assert show(h, 0.70, 42.0)[0] == 0.66
    assert show(h, 0.70, 43.0, started=42.5) == (0.70, 0.02)    # re-initialised


def test_a_hold_begins_at_a_valid_output_a_converging_soc_is_not_kept():
    h = DischargeHold()
    assert show(h, 0.50, 0.0, valid=False, sigma=0.2) == (0.50, 0.2)
    assert show(h, 0.60, 0.5, sigma=0.04) == (0.60, 0.04)
    assert show(h, 0.62, 1.0, valid=False)[0] == 0.60           # then kept


def test_the_real_px4_quadrotor_soc_never_rises_under_discharge_while_valid(tmp_path):
    pytest.importorskip("rclpy")
    from uav_prop_model.bags.offline import run_offline
    from uav_prop_model.bags.ulog import convert
    from uav_prop_model.config import shared_data
    from uav_prop_model.report.data import ENDURANCE, ESTIMATOR_STATE, load
    log = shared_data("autopilot", "px4_quadrotor_local.ulg")
    if not log.is_file():
        pytest.skip("../shared/data/autopilot is absent")
    convert(log, tmp_path / "bag")
    run_offline(tmp_path / "bag", tmp_path / "out")
    d = load(tmp_path / "out", t0_s=0.0)
    e, st = d.series[ENDURANCE], d.series[ESTIMATOR_STATE]
    valid = np.asarray(e["valid"], bool)
    current = np.interp(e["t"], st["t"], st["current_a"])
    soc = np.asarray(e["soc"])[valid]
    discharging = (current[valid] >= 0.5)[1:]       # the filter's rest threshold
    rises = np.diff(soc)[discharging]
    assert valid.mean() > 0.95
    assert rises.max() <= 0.0, f"the SOC shown rose by {rises.max():.4f} under discharge"
    # the gap is in the sigma, and a valid output keeps its sigma under max_valid_soc_std
    assert np.all(np.asarray(e["soc_std"])[valid] < 0.05)


def test_a_valid_output_with_a_held_soc_says_so():
    """Every output says what it assumed: a valid SOC held below the filter's says by how
    much (a constant voltage under a constant load: the filter's SOC rises, the shown one
    does not)."""
    from uav_prop_model.estimation import BatterySample, EstimatorProcessor
    proc = EstimatorProcessor({})
    said = []
    for k in range(800):
        t = 0.1 * k
        out = proc.on_battery(BatterySample.discharging(t, 11.6, 8.0), t)
        e = out.endurance if out is not None else None
        if e is not None and e.valid:
            gap = proc.filter.ekf.soc - e.soc
            assert (gap >= 0.005) == ("SOC shown held" in e.status_text), (gap, e.status_text)
            said.append(gap >= 0.005)
    assert any(said), "no valid output with a held SOC: the case no longer tests the note"
