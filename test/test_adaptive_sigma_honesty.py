"""Issue 12, honest sigma of the default (adaptive) filter on bench scenarios it used to fail,
and the mechanisms that fixed them (each test failed on the code before its fix).

Scenario tests run one full bench scenario (simulated truth with its own pack and sensors)
through ``tools.sigma_coverage`` and ask the promise of the published sigma: |SOC error| <=
2 sigma in >= 90 % of the outputs.

* docile_soc_plus30 (pack at 0.7, configured full), docile_sensor_noise_bias (+0.3 A current
  bias): a constant k_r random walk (0.03/sqrt(s)) let k_r wander +/-0.3 per 100 s of a 0.5C
  loiter, where the sag hardly tells it from SOC; at low SOC it ran to its lower clip and SOC
  took the rest: 85 % / 77 %. The walk now follows the load (Joule heat); the bias scenario
  is left to ``python -m uav_prop_model.tools.sigma_coverage`` (test time).
* docile_capacity_fade10: a capacity prior of sigma 0.02 is 5 sigma from a 10 % faded pack
  (83 % once the k_r walk no longer blurred everything); the prior is 0.05 now, with k_c held
  at rest (the relaxation after landing no longer moves it, see the rest test).
* docile_progpy_raw (ProgPy's 18650 chemistry, 6.7x the DC resistance): one resistance scale
  for all of the circuit gave this pack the wrong time constants; the slow recovery modelled
  after each load drop was read as SOC: 13 %. A separate slow-pair scale k_s: >= 90 %.
"""
from dataclasses import replace

import numpy as np
import pytest

from uav_prop_model.battery import BatteryCircuit, BatteryParams
from uav_prop_model.battery_ekf_adaptive import AdaptiveBatteryEKF
from uav_prop_model.tools.sigma_coverage import TARGET, run

ADAPTIVE = "uav_prop_ekf_adaptive"


@pytest.mark.parametrize("scenario", ["docile_soc_plus30", "docile_capacity_fade10",
                                      "docile_progpy_raw"])
def test_published_sigma_is_honest(scenario):
    res = run(only=scenario, log=lambda *_: None, filters=(ADAPTIVE,))[scenario][ADAPTIVE]
    assert res["published"]["within_2sigma"] >= TARGET, res


def test_resistance_walk_follows_the_load():
    """No resistance drift at rest, 1C -> the configured density, 5C -> 5x (relative to k)."""
    f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()))
    f.initialize(12.3, 0.0)
    f.x[4], f.x[6] = 2.0, 0.5
    G = np.zeros(f.N_STATES)
    i_1c = f.circuit._cmax / 3600.0
    Q = [f.process_noise(G, 1.0, cur) for cur in (0.0, i_1c, 5 * i_1c)]
    d = f.adaptive.process_noise_resistance_rel_per_sqrt_s_at_1c
    assert Q[0][4, 4] == 0.0 and Q[0][6, 6] == 0.0
    assert Q[1][4, 4] == pytest.approx((d * 2.0) ** 2)
    assert Q[1][6, 6] == pytest.approx((d * 0.5) ** 2)
    assert Q[2][4, 4] == pytest.approx(25 * Q[1][4, 4])


def test_fast_and_slow_resistance_told_apart():
    """A pack with twice the fast resistance (R_i, R_cp) and 0.4x the slow pair's (R_s) under
    a 4/12 A square wave: k_r and k_s found within 300 s (measured 1.99 and 0.40)."""
    p = BatteryParams()
    truth = BatteryCircuit(replace(p, r_i_ohm=2 * p.r_i_ohm, r_cp0_ohm=2 * p.r_cp0_ohm,
                                   r_cp1_ohm=2 * p.r_cp1_ohm, r_s_ohm=0.4 * p.r_s_ohm))
    f = AdaptiveBatteryEKF(BatteryCircuit(p), soc0=1.0)
    rng = np.random.default_rng(3)
    x, dt = truth.initial_state(1.0), 0.1
    for k in range(3000):
        cur = 12.0 if (k * dt) % 60.0 < 20.0 else 4.0
        x = truth.step(x, cur, dt)
        f.step(cur + rng.normal(0, 0.05), truth.terminal_voltage_v(x, cur) + rng.normal(0, 0.005),
               dt)
    assert f.resistance_scale == pytest.approx(2.0, abs=0.15)
    assert f.slow_resistance_scale == pytest.approx(0.4, abs=0.15)
    assert abs(f.soc - truth.soc(x)) <= 2 * f.soc_sigma


def test_capacity_not_learnt_at_rest():
    """At rest (|I| below rest_current_threshold_a) an innovation moves SOC and the bias but
    not k_c, and k_c's variance stays (Schmidt update); under load the same innovation moves
    k_c through the u-k_c correlation the charge drawn built."""
    def filt():
        f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()), soc0=0.6)
        f.initialize(11.6, 0.0)
        P = f.P.copy()
        P[0, 3] = P[3, 0] = 0.5 * np.sqrt(P[0, 0] * P[3, 3])   # as after charge drawn
        f.P = P
        return f
    for cur, moves in ((0.0, False), (5.0, True)):
        f = filt()
        kc0, p33 = f.capacity_scale, f.P[3, 3]
        v = f.terminal_voltage_v(cur) - 0.05
        f.update(v, cur)
        assert (f.capacity_scale != kc0) == moves
        if not moves:
            assert f.P[3, 3] == pytest.approx(p33, rel=1e-12)
            assert np.all(np.linalg.eigvalsh(f.P) > -1e-9 * np.abs(f.P).max())
