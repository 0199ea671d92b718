"""Tests of the remaining-endurance estimators (uav_prop_model.battery.endurance)."""
import math

import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.endurance import (forward_endurance, forward_endurance_s,
                                      paper_endurance_s, range_m)

CMAX = 2.64e4


@pytest.fixture(scope="module")
def circ():
    return BatteryCircuit(BatteryParams.from_yaml())


def test_paper_endurance_values():
    # (0.7 - 0.2) * 26400 C / 10 A = 1320 s
    assert paper_endurance_s(0.7, CMAX, current_a=10.0) == pytest.approx(1320.0)
    # P/V = 110 W / 11 V = 10 A -> same
    assert paper_endurance_s(0.7, CMAX, power_w=110.0, voltage_v=11.0) == pytest.approx(1320.0)
    assert paper_endurance_s(0.2, CMAX, current_a=10.0) == 0.0
    assert paper_endurance_s(0.1, CMAX, current_a=10.0) == 0.0
    assert paper_endurance_s(0.5, CMAX, current_a=0.0) == math.inf
    assert paper_endurance_s(0.7, CMAX, current_a=10.0, reserve_soc=0.3) == pytest.approx(1056.0)


def test_constant_current_paper_vs_forward_rested_low_current(circ):
    x = circ.initial_state(0.9)
    paper = paper_endurance_s(0.9, CMAX, current_a=2.0)  # 9240 s
    r = forward_endurance(circ, x, current_a=2.0)
    assert r.limit == "reserve_soc"
    assert r.final_soc == pytest.approx(0.2, abs=1e-12)
    # Only the ~1.4e-5 A parasitic current separates them.
    assert r.endurance_s == pytest.approx(paper, rel=2e-5)
    assert paper == pytest.approx(9240.0)


def test_constant_power_forward_is_a_bit_shorter_than_paper(circ):
    x = circ.initial_state(0.5)
    p = 20.0
    v = circ.terminal_voltage_v(x, circ.current_for_power(x, p))
    paper = paper_endurance_s(0.5, CMAX, power_w=p, voltage_v=v)
    fwd = forward_endurance_s(circ, x, p)
    # OCV falls 11.49 -> 11.09 V, so the current rises ~3 % by the end: forward 1-3 % shorter.
    assert 0.005 < (paper - fwd) / paper < 0.03


def test_forward_zero_at_and_below_reserve(circ):
    for soc in (0.2, 0.15):
        r = forward_endurance(circ, circ.initial_state(soc), 100.0)
        assert r.endurance_s == 0.0 and r.limit == "reserve_soc"
    r = forward_endurance(circ, circ.initial_state(0.45), 100.0, reserve_soc=0.5)
    assert r.endurance_s == 0.0


def test_forward_coarse_matches_fine(circ):
    x = circ.step(circ.initial_state(0.9), 20.0, 30.0)  # RC pairs not rested
    coarse = forward_endurance(circ, x, 150.0)
    fine = forward_endurance(circ, x, 150.0, dt_min_s=0.1, dt_max_s=0.1, dsoc_per_step=1e-9)
    assert coarse.limit == fine.limit == "reserve_soc"
    assert coarse.endurance_s == pytest.approx(fine.endurance_s, rel=2e-4)
    assert coarse.steps < 100 < fine.steps
    assert coarse.final_voltage_v == pytest.approx(fine.final_voltage_v, abs=2e-3)


def test_forward_voltage_cutoff_and_power_limit(circ):
    x = circ.initial_state(0.6)
    r = forward_endurance(circ, x, 1500.0)  # ~140 A: terminal voltage reaches 9 V first
    assert r.limit == "cutoff_voltage"
    assert r.final_voltage_v == pytest.approx(9.0)
    assert r.final_soc > 0.3 and 5.0 < r.endurance_s < 100.0
    r2 = forward_endurance(circ, x, 1500.0, v_cutoff_v=8.0)
    assert r2.endurance_s > r.endurance_s
    pmax = circ.max_power_w(x)
    r3 = forward_endurance(circ, x, 1.1 * pmax)
    assert r3.limit == "power_limit" and r3.endurance_s == 0.0
    assert forward_endurance(circ, x, 0.0).limit == "no_load"


def test_forward_energy_balance(circ):
    # Constant power from full: drawn charge 0.8*Cmax at mean current P/V_mean.
    r = forward_endurance(circ, circ.initial_state(1.0), 100.0)
    mean_current = 0.8 * CMAX / r.endurance_s
    assert 8.0 < mean_current < 9.5  # 100 W / (11.0 ... 12.5 V)
    assert r.final_voltage_v == pytest.approx(10.92, abs=0.03)


def test_range():
    assert range_m(600.0, 14.0) == pytest.approx(8400.0)
    assert range_m(0.0, 22.0) == 0.0
