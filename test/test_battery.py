"""Tests of the equivalent-circuit battery (uav_prop_model.battery.circuit)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from uav_prop_model.battery import kernel
from uav_prop_model.battery.circuit import BatteryCircuit, PowerLimitError
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.config import ConfigError, config_dir


@pytest.fixture(scope="module")
def circ():
    return BatteryCircuit(BatteryParams.from_yaml())


def test_yaml_matches_defaults():
    assert BatteryParams.from_yaml() == BatteryParams()
    assert BatteryParams().r_cp0_ohm == pytest.approx(3.298e-4)


def test_ocv_hand_values(circ):
    # Hand calculation: qb = SOC*2.64e4 C, Cb = 30.01 + 2180 SOC + 349.8 SOC^2 - 465.8 SOC^3
    hand = {1.0: 26400 / 2094.01, 0.5: 13200 / 1149.235, 0.2: 5280 / 476.2756}
    assert hand[1.0] == pytest.approx(12.607, abs=1e-3)
    for soc, v in hand.items():
        x = circ.initial_state(soc)
        assert circ.soc(x) == pytest.approx(soc, abs=1e-12)
        assert circ.open_circuit_voltage_v(x) == pytest.approx(v, abs=1e-4)
        assert circ.terminal_voltage_v(x, 0.0) == pytest.approx(v, abs=1e-4)
    assert circ.open_circuit_voltage_v(circ.initial_state(0.5)) == pytest.approx(11.486, abs=2e-3)
    assert circ.open_circuit_voltage_v(circ.initial_state(0.2)) == pytest.approx(11.086, abs=2e-3)


def test_terminal_voltage_instant_drop_is_ri(circ):
    x = circ.initial_state(0.7)
    assert circ.terminal_voltage_v(x, 0.0) - circ.terminal_voltage_v(x, 10.0) == \
        pytest.approx(10.0 * 0.0095, rel=1e-12)


def test_rcp0_decision_matches_dynamic_mission_endpoint(circ):
    # Paper: dynamic mission ends at SOC 22 % and 11.05 V. Discharge at 5 A to SOC 0.22.
    x = circ.initial_state(1.0)
    while circ.soc(x) > 0.22:
        x = circ.step(x, 5.0, 2.0)
    assert circ.terminal_voltage_v(x, 5.0) == pytest.approx(11.05, abs=0.02)
    printed = BatteryCircuit(replace(BatteryParams(), r_cp0_ohm=3.298e4))
    y = printed.initial_state(1.0)
    while printed.soc(y) > 0.22:
        y = printed.step(y, 5.0, 2.0)
    assert printed.terminal_voltage_v(y, 5.0) < 9.0  # the printed value is far off


def test_charge_conservation_varying_profile(circ):
    rng = np.random.default_rng(1)
    x = circ.initial_state(0.95)
    q0 = x[0]
    drawn = 0.0
    t = 0.0
    while t < 1800.0:
        i_a = float(rng.uniform(-5.0, 30.0))
        dt = float(rng.uniform(0.01, 5.0))
        x = circ.step(x, i_a, dt)
        drawn += i_a * dt
        t += dt
    # Only the parasitic current (~1.4e-5 A) separates them: < 0.03 C over 30 min.
    assert q0 - x[0] == pytest.approx(drawn, abs=0.03)
    assert abs(drawn) > 1000.0
    assert circ.soc(circ.initial_state(0.95)) - circ.soc(x) == pytest.approx(drawn / 2.64e4, abs=2e-6)


def test_step_matches_derivatives_small_dt(circ):
    x = np.array([2.0e4, 20.0, 150.0])
    dt = 1e-5
    num = (circ.step(x, 12.0, dt) - x) / dt
    np.testing.assert_allclose(num, kernel.derivatives(circ, x, 12.0), rtol=1e-5, atol=1e-5)


def test_step_stable_large_dt_vs_fine(circ):
    profile = [(12.0, 300.0), (25.0, 120.0), (3.0, 200.0), (15.0, 400.0)]

    def run(dt):
        x = circ.initial_state(1.0)
        for i_a, dur in profile:
            for _ in range(int(round(dur / dt))):
                x = circ.step(x, i_a, dt)
        return x

    fine, coarse = run(1e-3), run(10.0)
    assert coarse[0] == pytest.approx(fine[0], abs=1e-3)
    assert coarse[1] == pytest.approx(fine[1], rel=2e-3)
    assert coarse[2] == pytest.approx(fine[2], rel=1e-6)
    vf, vc = circ.terminal_voltage_v(fine, 15.0), circ.terminal_voltage_v(coarse, 15.0)
    assert vc == pytest.approx(vf, abs=1e-4)
    # A huge step is still bounded: RC charges go to their steady values tau*ib.
    x = circ.step(circ.initial_state(0.9), 10.0, 1e4 / 100)
    x = circ.step(x, 10.0, 500.0)
    assert x[2] == pytest.approx(10.0 * 0.0077 * 3315, rel=1e-3)


def test_scaling_capacity_and_cells():
    base = BatteryParams()
    big = base.scaled(3, 13.2)
    c1, c2 = BatteryCircuit(base), BatteryCircuit(big)
    x1, x2 = c1.initial_state(0.8), c2.initial_state(0.8)
    assert c2.open_circuit_voltage_v(x2) == pytest.approx(c1.open_circuit_voltage_v(x1), rel=1e-12)
    d1 = c1.soc(c1.step(x1, 10.0, 10.0)) - 0.8
    d2 = c2.soc(c2.step(x2, 10.0, 10.0)) - 0.8
    # rel 1e-5: only the parasitic self-discharge (it doubles with the pack) breaks exactness
    assert d2 == pytest.approx(d1 / 2.0, rel=1e-5)
    # Same C-rate: same terminal voltage.
    y1, y2 = c1.step(x1, 10.0, 60.0), c2.step(x2, 20.0, 60.0)
    assert c2.terminal_voltage_v(y2, 20.0) == pytest.approx(c1.terminal_voltage_v(y1, 10.0), rel=1e-9)
    four = BatteryCircuit(base.scaled(4, 6.6))
    assert four.open_circuit_voltage_v(four.initial_state(1.0)) == pytest.approx(12.607 * 4 / 3, abs=2e-3)
    assert four.v_cutoff_v == pytest.approx(12.0)
    assert big.capacity_ah == 13.2 and big.c_max_c == pytest.approx(5.28e4)
    assert base.scaled(3, 6.6) == base


def test_rest_voltage_round_trip(circ):
    for soc in np.linspace(0.0, 1.0, 41):
        v = circ.open_circuit_voltage_v(circ.initial_state(soc))
        assert circ.soc_from_rest_voltage(v) == pytest.approx(soc, abs=1e-9)
    assert circ.soc_from_rest_voltage(13.5) == 1.0
    assert circ.soc_from_rest_voltage(-1.0) == 0.0
    assert circ.soc_from_rest_voltage(11.486) == pytest.approx(0.5, abs=1e-3)


def test_current_for_power(circ):
    x = circ.step(circ.initial_state(0.6), 10.0, 30.0)
    i_a = circ.current_for_power(x, 120.0)
    assert circ.terminal_voltage_v(x, i_a) * i_a == pytest.approx(120.0, rel=1e-12)
    assert 9.0 < i_a < 12.0
    assert circ.current_for_power(x, -50.0) < 0.0
    pmax = circ.max_power_w(x)
    assert pmax == pytest.approx(circ.internal_voltage_v(x) ** 2 / (4 * 0.0095))
    with pytest.raises(PowerLimitError):
        circ.current_for_power(x, 1.01 * pmax)


def _write_yaml(tmp_path, edit):
    text = (config_dir() / "battery.yaml").read_text()
    text = edit(text)
    p = tmp_path / "battery.yaml"
    p.write_text(text)
    return p


def test_bad_yaml_missing_key(tmp_path):
    p = _write_yaml(tmp_path, lambda t: "\n".join(
        line for line in t.splitlines() if not line.strip().startswith("r_i_ohm:")))
    with pytest.raises(ConfigError) as e:
        BatteryParams.from_yaml(p)
    msg = str(e.value)
    assert str(p) in msg and "'r_i_ohm'" in msg and "[0, 10] ohm" in msg


def test_bad_yaml_out_of_range(tmp_path):
    p = _write_yaml(tmp_path, lambda t: t.replace("r_cp0_ohm: 3.298e-4", "r_cp0_ohm: 3.298e+4"))
    with pytest.raises(ConfigError) as e:
        BatteryParams.from_yaml(p)
    msg = str(e.value)
    assert str(p) in msg and "'r_cp0_ohm'" in msg and "[0, 10] ohm" in msg


def test_bad_yaml_non_integer_cells(tmp_path):
    p = _write_yaml(tmp_path, lambda t: t.replace("cells_series: 3 ", "cells_series: 3.5 "))
    with pytest.raises(ConfigError, match="cells_series"):
        BatteryParams.from_yaml(p)


def test_bad_yaml_nonmonotone_ocv(tmp_path):
    p = _write_yaml(tmp_path, lambda t: t.replace("c_b3_f: -465.8", "c_b3_f: -4000.0"))
    with pytest.raises(ConfigError, match="c_b0_f"):
        BatteryParams.from_yaml(p)
