"""Issue 12, honest sigma of the default (adaptive) filter on bench scenarios it used to fail,
and the mechanisms that fixed them (each test failed on the code before its fix).

Scenario tests run one full bench scenario (simulated truth with its own pack and sensors)
through ``tools.sigma_coverage`` and ask the promise of the published sigma: |SOC error| <=
2 sigma in >= 90 % of the outputs.

* docile_soc_plus30 (pack at 0.7, configured full), docile_sensor_noise_bias (+0.3 A current
  bias): a constant k_r random walk (0.03/sqrt(s)) let k_r wander +/-0.3 per 100 s of a 0.5C
  loiter, where the sag hardly tells it from SOC; at low SOC it ran to its lower clip and SOC
  took the rest: 85 % / 77 %. The walk now follows the load (Joule heat); the bias scenario
  is left to ``python -m uav_prop_model.bench.sigma_coverage`` (test time).
* docile_capacity_fade10: a capacity prior of sigma 0.02 is 5 sigma from a 10 % faded pack
  (83 % once the k_r walk no longer blurred everything); the prior is 0.05 now, with k_c held
  at rest (the relaxation after landing no longer moves it, see the rest test).
* docile_progpy_raw (a ProgPy pack: 6.7x the DC resistance, most of it in a 1 s pair): the
  filter fits the sag with k_r 10-13 (prior 1 +/- 1), its NIS stays ~0 and its SOC is 0.2
  off with sigma 0.03 (13 %). A k_r beyond resistance_scale_mismatch_sigma prior sigmas is a
  model mismatch now: R x z^2 and the SOC the voltage moved held in the sigma (100 %).
"""
import math

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
from uav_prop_model.bench.sigma_coverage import TARGET, run

ADAPTIVE = "uav_prop_ekf_adaptive"


@pytest.mark.parametrize("scenario", ["docile_soc_plus30", "docile_capacity_fade10",
                                      "docile_progpy_raw"])
def test_published_sigma_is_honest(scenario):
    res = run(only=scenario, log=lambda *_: None, filters=(ADAPTIVE,))[scenario][ADAPTIVE]
    assert res["published"]["within_2sigma"] >= TARGET, res


def test_resistance_walk_follows_the_load():
    """No resistance drift at rest, 1C -> the configured density, 5C -> 5x (relative to k_r)."""
    f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()))
    f.initialize(12.3, 0.0)
    x = f.state
    x[4] = 2.0
    f.set_state(x, f.covariance)
    G = np.zeros(f.N_STATES)
    i_1c = f.circuit.capacity_c / 3600.0
    q = [f.process_noise(G, 1.0, cur)[4, 4] for cur in (0.0, i_1c, 5 * i_1c)]
    d = f.adaptive.process_noise_resistance_rel_per_sqrt_s_at_1c
    assert q[0] == 0.0
    assert q[1] == pytest.approx((d * 2.0) ** 2)
    assert q[2] == pytest.approx(25 * q[1])


def test_capacity_not_learnt_at_rest():
    """At rest (|I| below rest_current_threshold_a) an innovation moves SOC but neither k_c nor
    b_v (one rest voltage cannot tell b_v from SOC), and their variances stay (Schmidt update);
    under load the same innovation moves k_c through the u-k_c correlation the charge drawn
    built, and b_v."""
    def filt():
        f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()), soc0=0.6)
        f.initialize(11.6, 0.0)
        P = f.covariance
        P[0, 3] = P[3, 0] = 0.5 * np.sqrt(P[0, 0] * P[3, 3])   # as after charge drawn
        f.set_state(f.state, P)
        return f
    for cur, moves in ((0.0, False), (5.0, True)):
        f = filt()
        kc0, p33, p55 = f.capacity_scale, f.covariance[3, 3], f.covariance[5, 5]
        v = f.predicted_voltage_v(cur) - 0.05
        f.update(v, cur)
        assert (f.capacity_scale != kc0) == moves
        assert (f.voltage_bias_v != 0.0) == moves
        if not moves:
            P = f.covariance
            assert P[3, 3] == pytest.approx(p33, rel=1e-12)
            assert P[5, 5] == pytest.approx(p55, rel=1e-12)
            assert np.all(np.linalg.eigvalsh(P) > -1e-9 * np.abs(P).max())


def test_polarisation_left_after_a_load_drop_is_uncertain_too():
    """Just after a load drop the voltage still carries the polarisation the RC pairs hold;
    it is as uncertain as the sag that built it (load_model_sigma_rel), so R does not fall to
    the sensor noise with the current (on landing that read a too-fast real recovery as SOC)."""
    f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()), soc0=0.6)
    f.initialize(11.6, 0.0)
    c = f.circuit
    x = f.state
    x[2] = 0.5 * c.c_s_f                       # 0.5 V held by the slow pair, current now 0
    f.set_state(x, np.diag([(1e-3 * c.capacity_c) ** 2, 1e-2, 1e-2, 1e-8, 1e-8, 1e-10, 1e-8]))
    f.update(f.predicted_voltage_v(0.0), 0.0)                                # (settled)
    r_load = f.adaptive.load_model_sigma_rel * 0.5
    assert f.innovation_var_v2 >= r_load ** 2


def test_resistance_far_outside_its_prior_is_a_model_mismatch():
    """k_r beyond resistance_scale_mismatch_sigma prior sigmas: mismatch with the reason named,
    the voltage down-weighted (R x z^2), the SOC the updates moved since held in the sigma;
    cleared (and the hold decaying) once k_r is back inside."""
    f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()), soc0=0.8)
    f.initialize(12.0, 10.0)
    a = f.adaptive
    assert not f.model_mismatch and f.mismatch_text.startswith("NIS=")
    x = f.state
    x[4] = 1.0 + (a.resistance_scale_mismatch_sigma + 3.0) * a.initial_resistance_scale_sigma
    f.set_state(x, f.covariance)
    v = f.predicted_voltage_v(10.0) + 0.2         # the voltage pulls SOC up
    f.update(v, 10.0)
    assert f.model_mismatch and "resistance" in f.mismatch_text
    assert f.monitor.r_scale >= (a.resistance_scale_mismatch_sigma + 2.9) ** 2
    moved = f.monitor.moved_soc
    assert moved > 0.0
    assert f.soc_sigma == pytest.approx(np.hypot(f._p_soc_sigma(), f.monitor.moved_soc))
    x = f.state
    x[4] = 1.5
    f.set_state(x, f.covariance)
    f.update(f.predicted_voltage_v(10.0), 10.0)
    assert not f.model_mismatch
    held = f.monitor.moved_soc
    f.predict(10.0, 60.0)
    assert 0.0 < f.monitor.moved_soc < held


@pytest.mark.parametrize("soc", [pytest.param(0.3, marks=pytest.mark.xfail(strict=True, reason=(
    "h27bias: EKF inconsistency along the unobservable (SOC, b_v) direction where the OCV bends "
    "(slope 2.7 at 0.2, 1.07 at 0.35): the noise moves the SOC estimate, the slope in H moves "
    "with it, and P_uu shrinks to 0.47-1.1 x sigma_b / slope by the seed; b_v's gain held at rest "
    "keeps b_v's sigma, not this. docs/adaptive_filter.md, 'A bias prior of percent size'"))),
    0.5, 0.7])
def test_rest_voltages_do_not_teach_the_bias(soc):
    """At rest h = OCV(SOC) + b_v: one operating point cannot tell b_v from SOC, so 60 s of rest
    voltages (8 noise seeds) leave b_v's sigma at its prior and the SOC's at no less than
    0.9 sigma_b / dOCV/dSOC (the linear result; noise-free rest voltages keep it). On main,
    where the EKF updated b_v at rest, b_v's sigma fell 0.030 -> 0.024-0.025 V."""
    c = BatteryCircuit(BatteryParams.from_yaml())
    v = c.ocv_at_soc_v(soc)
    for seed in range(8):
        f = AdaptiveBatteryEKF(c)
        f.initialize(v, 0.0)
        sb0 = math.sqrt(f.covariance[5, 5])
        rng = np.random.default_rng(seed)
        for _ in range(600):
            f.predict(0.0, 0.1)
            f.update(v + rng.normal(0.0, f.config.measurement_noise_v), 0.0)
        P = f.covariance
        assert math.sqrt(P[5, 5]) >= 0.99 * sb0, seed
        assert math.sqrt(P[0, 0]) / c.capacity_c >= 0.9 * sb0 / c.ocv_slope_v(soc), seed


def test_voltage_noise_does_not_walk_the_soc_along_the_bias():
    """White voltage noise of 10 mV (the configured measurement_noise_v: a matched R) on the
    climb400 mission from a rested 70 %: its 300 s windmilling descent at 2 A comes at SOC
    0.3, near the knee. The iterated update re-linearised every sample at a point moved by
    that sample's noise, so its gain was correlated with the innovation it multiplied: the
    SOC walked 4 points low with b_v +63 mV (SOC and bias along the ridge one voltage cannot
    separate), at sigma 0.010 (31 % of the valid outputs beyond 2 sigma, the worst at 4.1
    sigma). A step that hardly changes the gradient is now the plain update
    (kernel.ITERATE_MIN_SLOPE_CHANGE)."""
    from dataclasses import replace

    from uav_prop_model.bench.scenarios import (Sensors, estimator_params, mission_profile,
                                                plan_scenarios, simulate_truth)
    from uav_prop_model.estimation.estimator_params import PARAMS
    from uav_prop_model.filters import EstimatorConfig

    valid_std = PARAMS["max_valid_soc_std"].default
    params = BatteryParams.from_yaml()
    scn = replace(next(s for s in plan_scenarios() if s.name == "climb400_soc70"),
                  sensors=Sensors(voltage_noise_v=0.01))
    data = simulate_truth(scn, params, mission_profile(scn.mission))
    cfg = EstimatorConfig.from_yaml()
    assert cfg.measurement_noise_v == pytest.approx(0.01)
    f = AdaptiveBatteryEKF(BatteryCircuit(estimator_params(scn, params)), cfg,
                           soc0=scn.assumed_soc0)
    z = []
    for k, (i, v) in enumerate(zip(data["current_meas_a"].tolist(),
                                   data["voltage_meas_v"].tolist())):
        f.step(i, v, 0.1)
        if k * 0.1 >= 120.0 and f.soc_sigma <= valid_std:
            z.append(abs(f.soc - data["soc_true"][k]) / f.soc_sigma)
    z = np.array(z)
    assert len(z) > 10000
    assert np.mean(z > 2.0) <= 0.10, (np.mean(z > 2.0), z.max())
    assert z.max() < 3.0, z.max()
