"""Adaptive (capacity + resistance) battery EKF: Jacobians and convergence on an aged pack."""
import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters.fixed import EstimatorConfig
from uav_prop_model.battery.kernel import adaptive_measurement, adaptive_step_and_jacobians
from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF, AdaptiveConfig


@pytest.fixture(scope="module")
def circuit():
    return BatteryCircuit(BatteryParams())


STATES = [
    (0.8, 40.0, 150.0, 0.93, 1.2, 0.7, 9.0, 0.1),
    (0.25, 80.0, 250.0, 1.05, 0.8, 1.6, 14.0, 1.0),
    (0.55, -5.0, 10.0, 0.9, 1.3, 1.0, 2.0, 5.0),
]


@pytest.mark.parametrize("soc,qcp,qcs,kc,kr,ks,cur,dt", STATES)
def test_jacobians_match_finite_differences(circuit, soc, qcp, qcs, kc, kr, ks, cur, dt):
    c = circuit
    x = np.array([c.charge_at_soc(soc), qcp, qcs, kc, kr, 0.05, ks])   # u = q_b / k_c, b_v 50 mV
    xn, F, G = adaptive_step_and_jacobians(c, x, cur, dt)
    h, H = adaptive_measurement(c, x, cur)
    steps = np.array([1.0, 1e-2, 1e-2, 1e-6, 1e-6, 1e-6, 1e-6])
    Fn = np.zeros((7, 7))
    Hn = np.zeros(7)
    for j in range(7):
        e = np.zeros(7)
        e[j] = steps[j]
        Fn[:, j] = (adaptive_step_and_jacobians(c, x + e, cur, dt)[0]
                    - adaptive_step_and_jacobians(c, x - e, cur, dt)[0]) / (2 * steps[j])
        Hn[j] = (adaptive_measurement(c, x + e, cur)[0]
                 - adaptive_measurement(c, x - e, cur)[0]) / (2 * steps[j])
    Gn = (adaptive_step_and_jacobians(c, x, cur + 1e-4, dt)[0]
          - adaptive_step_and_jacobians(c, x, cur - 1e-4, dt)[0]) / 2e-4
    # relative 1e-5, plus the float round-off of the differenced outputs (|x_i| ~ 2e4 C)
    atol = 1e-9 * np.maximum(np.abs(xn), 1.0)[:, None] / steps[None, :]
    assert np.all(np.abs(F - Fn) <= 1e-5 * np.abs(Fn) + atol), (F - Fn)
    # the entries that carry the adaptation must be non-trivial and accurate
    assert abs(F[0, 3]) > 0 and abs(F[1, 4]) > 0 and abs(F[2, 6]) > 0
    # the slow pair scales with k_s, not with k_r (see ekf_adaptive)
    assert F[2, 4] == 0.0 and H[6] == 0.0
    assert np.allclose(H, Hn, rtol=1e-5, atol=1e-12)
    assert np.allclose(G, Gn, rtol=1e-5, atol=1e-9)


def test_model_at_unit_scales_equals_base_circuit(circuit):
    c = circuit
    x3 = (c.charge_at_soc(0.6), 30.0, 120.0)
    xn, _, _ = adaptive_step_and_jacobians(c, np.array([*x3, 1.0, 1.0, 0.0, 1.0]), 8.0, 0.1)
    assert np.allclose(xn[:3], c.step_scalar(*x3, 8.0, 0.1), rtol=0, atol=1e-9)
    h, _ = adaptive_measurement(c, np.array([*x3, 1.0, 1.0, 0.0, 1.0]), 8.0)
    assert h == pytest.approx(c.terminal_voltage_v(x3, 8.0), abs=1e-12)


def test_scaled_model_equals_aged_circuit(circuit):
    aged = BatteryCircuit(BatteryParams().aged(0.9, 1.3, slow_pair_scale=0.8))
    assert aged.tau_s_s == pytest.approx(0.8 * circuit.tau_s_s, rel=1e-12)
    x3 = aged.initial_state(0.7) + np.array([0.0, 20.0, 90.0])
    xa = np.array([x3[0] / 0.9, x3[1], x3[2], 0.9, 1.3, 0.0, 0.8])     # u = q_b / k_c
    xn, _, _ = adaptive_step_and_jacobians(circuit, xa, 9.0, 0.1)
    xn_aged = np.array([xn[0] * 0.9, xn[1], xn[2]])
    assert np.allclose(xn_aged, aged.step(x3, 9.0, 0.1), rtol=1e-12, atol=1e-9)
    h, _ = adaptive_measurement(circuit, xa, 9.0)
    assert h == pytest.approx(aged.terminal_voltage_v(x3, 9.0), abs=1e-9)


def _run(truth: BatteryCircuit, ekf, seconds: float, seed: int = 3, return_state=False):
    rng = np.random.default_rng(seed)
    x = truth.initial_state(1.0)
    dt = 0.1
    n = int(seconds / dt)
    for k in range(n):
        t = k * dt
        # square-wave load 4 / 12 A with a 60 s period (cruise / climb-like)
        cur = 12.0 if (t % 60.0) < 20.0 else 4.0
        x = truth.step(x, cur, dt)
        v = truth.terminal_voltage_v(x, cur) + rng.normal(0, 0.005)
        ekf.step(cur + rng.normal(0, 0.05), v, dt)
    return x if return_state else truth.soc(x)


def test_capacity_converges_on_faded_pack(circuit):
    """The mechanism: with a prior that admits a 10 % fade (sigma 0.1), k_c is learnt from the
    charge drawn within one flight."""
    truth = BatteryCircuit(BatteryParams().aged(0.9, 1.0))
    ekf = AdaptiveBatteryEKF(circuit, EstimatorConfig(),
                             AdaptiveConfig(initial_capacity_scale_sigma=0.1), soc0=1.0)
    soc_true = _run(truth, ekf, 2000.0)
    assert 0.4 < soc_true < 0.7
    assert abs(ekf.capacity_scale - 0.9) < 0.03, ekf.capacity_scale
    assert abs(ekf.soc - soc_true) < 0.02
    assert ekf.n_forced == 0


def test_default_capacity_learning_is_slow_and_in_the_right_direction(circuit):
    """The default prior (sigma 0.02): one flight moves k_c towards a 10 % fade but by a few
    percent only (capacity is learnt over flights, through the state file), and SOC at rest
    does not move with it."""
    truth = BatteryCircuit(BatteryParams().aged(0.9, 1.0))
    ekf = AdaptiveBatteryEKF(circuit, EstimatorConfig(), AdaptiveConfig(), soc0=1.0)
    x = _run(truth, ekf, 2000.0, return_state=True)
    assert 0.9 < ekf.capacity_scale < 0.995, ekf.capacity_scale
    soc, kc = ekf.soc, ekf.capacity_scale
    for _ in range(600):                 # 60 s at rest (the truth relaxing): no coulombs drawn
        x = truth.step(x, 0.0, 0.1)
        ekf.step(0.0, truth.terminal_voltage_v(x, 0.0), 0.1)
    assert abs(ekf.capacity_scale - kc) < 0.005 and abs(ekf.soc - soc) < 0.01


def test_resistance_converges_on_aged_pack(circuit):
    truth = BatteryCircuit(BatteryParams().aged(1.0, 1.3))
    ekf = AdaptiveBatteryEKF(circuit, EstimatorConfig(), AdaptiveConfig(), soc0=1.0)
    _run(truth, ekf, 900.0)
    assert abs(ekf.resistance_scale - 1.3) < 0.1, ekf.resistance_scale


def test_config_validation():
    with pytest.raises(Exception):
        AdaptiveConfig.from_mapping({"capacity_scale_min": 2.0})
    cfg = AdaptiveConfig.from_mapping({"capacity_scale_min": 0.6})
    assert cfg.capacity_scale_min == 0.6 and cfg.capacity_scale_max == 1.5


def test_the_iteration_rule_takes_a_flat_ocv(circuit):
    """The rule "iterate only a step that moves the gradient by 1 %" compares the gradients
    without dividing by them: an OCV with zero slope (a flat stretch of another chemistry's
    curve) iterates instead of raising ZeroDivisionError; a noise-size step is the plain
    update (H and h of the prior point)."""
    from uav_prop_model.battery.kernel import (adaptive_iterated_linearization,
                                               node_voltage_gradient)
    x0 = [circuit.charge_at_soc(0.5), 10.0, 50.0, 1.0, 1.0, 0.0, 1.0]
    P = np.diag([1e4, 1.0, 1.0, 0.01, 0.01, 1e-4, 0.01])
    vp, h0, h1, h2 = node_voltage_gradient(circuit, *x0[:3])
    h4 = -5.0 * circuit.r_i_ohm
    row = np.array([h0, h1, h2, 0.0, h4, 1.0, 0.0])
    Pl, PH = P.tolist(), (P @ row).tolist()
    S = float(row @ P @ row) + 1e-4
    h = circuit.terminal_voltage_of_node_v(vp, 5.0, 1.0)
    H, hlin = adaptive_iterated_linearization(circuit, x0, Pl, PH, S, 0.001, h,
                                              (h0, h1, h2, h4), h + 0.001, 5.0, 1e-4, 5)
    assert H == (h0, h1, h2, 0.0, h4, 1.0, 0.0) and hlin == h     # 1 mV: the plain update
    H, _ = adaptive_iterated_linearization(circuit, x0, Pl, PH, S, 0.001, h,
                                           (0.0, h1, h2, h4), h + 0.001, 5.0, 1e-4, 5)
    assert H[0] != 0.0                     # a zero slope: re-linearised, no division
