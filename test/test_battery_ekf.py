"""Tests of the battery EKF (uav_prop_model.filters.fixed)."""
from dataclasses import replace

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters.fixed import BatteryEKF, EstimatorConfig
from uav_prop_model.battery.kernel import measurement_jacobian, step_and_jacobians
from uav_prop_model.config import ConfigError, config_dir
from uav_prop_model.battery.endurance import forward_endurance

CMAX = 2.64e4


@pytest.fixture(scope="module")
def circ():
    return BatteryCircuit(BatteryParams.from_yaml())


@pytest.fixture(scope="module")
def cfg():
    return EstimatorConfig.from_yaml()


def _fd_jacobians(c, x, i_a, dt):
    hs = np.array([0.5, 0.5, 0.5])  # V_p and the step are linear in q_cp, q_cs
    F = np.zeros((3, 3))
    H = np.zeros((1, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = hs[j]
        F[:, j] = (c.step(x + e, i_a, dt) - c.step(x - e, i_a, dt)) / (2 * hs[j])
        H[0, j] = (c.terminal_voltage_v(x + e, i_a) - c.terminal_voltage_v(x - e, i_a)) / (2 * hs[j])
    hi = 1e-3
    G = (c.step(x, i_a + hi, dt) - c.step(x, i_a - hi, dt)) / (2 * hi)
    return F, G, H


@pytest.mark.parametrize("rp", [8.652e5, 20.0])  # Rp=20 ohm makes the parasitic terms visible
@pytest.mark.parametrize("soc,dt", [(0.9, 0.1), (0.25, 0.1), (0.25, 5.0), (0.6, 30.0)])
def test_jacobians_vs_finite_differences(rp, soc, dt):
    c = BatteryCircuit(replace(BatteryParams(), r_p_ohm=rp))
    x = c.initial_state(soc) + np.array([0.0, 40.0, 300.0])
    xn, F, G = step_and_jacobians(c, x, 12.0, dt)
    np.testing.assert_allclose(xn, c.step(x, 12.0, dt), rtol=1e-15, atol=1e-12)
    Fn, Gn, Hn = _fd_jacobians(c, x, 12.0, dt)
    H = measurement_jacobian(c, x)
    # absolute tolerance per column scale; relative tolerance for the large entries
    np.testing.assert_allclose(F, Fn, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(G, Gn, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(H, Hn, rtol=1e-6, atol=1e-12)
    # the SOC-dependence (dtau_p/ds) term is genuinely exercised
    assert abs(F[1, 0]) > 1e-6 or dt < 1.0 or soc > 0.5


def test_jacobian_parasitic_entries_nonzero_with_small_rp():
    c = BatteryCircuit(replace(BatteryParams(), r_p_ohm=20.0))
    x = c.initial_state(0.5)
    _, F, _ = step_and_jacobians(c, x, 5.0, 1.0)
    Fn, _, _ = _fd_jacobians(c, x, 5.0, 1.0)
    assert abs(F[0, 0] - 1.0) > 1e-6  # -dt*dI_p/dq_b
    assert F[0, 0] == pytest.approx(Fn[0, 0], rel=1e-9)
    assert F[0, 2] == pytest.approx(Fn[0, 2], rel=1e-5)


def _simulate(truth, ekf, soc_true0, seconds, rng, current=lambda t: 10.0, spike_at=None,
              v_noise=0.01, i_noise=0.05, hz=10):
    x = truth.initial_state(soc_true0)
    dt = 1.0 / hz
    hist = []
    n = int(round(seconds * hz))
    for k in range(n + 1):
        t = k * dt
        i_a = current(t)
        if k > 0:
            x = truth.step(x, i_a, dt)
        v = truth.terminal_voltage_v(x, i_a) + rng.normal(0.0, v_noise)
        if spike_at is not None and k == spike_at:
            v += 2.0
        i_meas = i_a + rng.normal(0.0, i_noise)
        before = ekf.soc if ekf.initialized else None
        ekf.step(i_meas, v, dt)
        hist.append((t, truth.soc(x), ekf.soc, ekf.soc_sigma, before))
    return x, hist


def test_convergence_from_30_points_off(circ, cfg):
    p = BatteryParams().scaled(3, 6.6 * 0.95)  # capacity -5 %
    p = replace(p, r_i_ohm=p.r_i_ohm * 1.1, r_s_ohm=p.r_s_ohm * 1.1,
                r_cp0_ohm=p.r_cp0_ohm * 1.1, r_cp1_ohm=p.r_cp1_ohm * 1.1)  # R +10 %
    truth = BatteryCircuit(p)
    ekf = BatteryEKF(circ, cfg, soc0=0.60)  # truth starts at 0.90
    rng = np.random.default_rng(7)
    load = lambda t: 10.0 + 3.0 * np.sin(2 * np.pi * t / 30.0)
    _, hist = _simulate(truth, ekf, 0.90, 120.0, rng, current=load)
    err0 = hist[0][2] - hist[0][1]
    assert err0 == pytest.approx(-0.30, abs=1e-9)
    assert abs(err0) < 1.0 * cfg.initial_soc_sigma  # initial sigma covers the error
    t_end, s_true, s_est, sig, _ = hist[-1]
    assert t_end == pytest.approx(120.0)
    assert abs(s_est - s_true) < 0.02
    # and it stays converged over the last 30 s
    assert max(abs(h[2] - h[1]) for h in hist if h[0] >= 90.0) < 0.02
    assert sig < 0.02
    assert ekf.n_rejected == 0


def test_initialize_from_rest_voltage(circ, cfg):
    ekf = BatteryEKF(circ, cfg)
    v = circ.terminal_voltage_v(circ.initial_state(0.7), 0.1)
    ekf.step(0.1, v, 0.1)  # |I| < 0.5 A: rested, V + I*Ri inverted through the OCV
    assert ekf.soc == pytest.approx(0.7, abs=1e-9)
    assert ekf.soc_sigma == pytest.approx(cfg.initial_soc_sigma)
    np.testing.assert_allclose(ekf.state[1:], 0.0)
    ekf2 = BatteryEKF(circ, cfg, soc0=0.42)
    ekf2.step(15.0, 11.0, 0.1)
    assert ekf2.soc == pytest.approx(0.42)


def test_gating_rejects_2v_spike(circ, cfg):
    ekf = BatteryEKF(circ, cfg, soc0=0.8)
    rng = np.random.default_rng(3)
    spike_k = 600
    _, hist = _simulate(circ, ekf, 0.8, 61.0, rng, spike_at=spike_k)
    assert ekf.n_rejected == 1
    t, s_true, s_after, _, s_before = hist[spike_k]
    assert abs(s_after - s_before) < 0.005
    assert ekf.nis < cfg.gate_sigma ** 2  # later samples accepted again
    # without the gate the spike moves the SOC a lot
    open_cfg = replace(cfg, gate_sigma=1e6)
    ekf2 = BatteryEKF(circ, open_cfg, soc0=0.8)
    _, hist2 = _simulate(circ, ekf2, 0.8, 61.0, np.random.default_rng(3), spike_at=spike_k)
    assert abs(hist2[spike_k][2] - hist2[spike_k][4]) > 0.01
    assert ekf2.n_rejected == 0


def test_covariance_pd_after_10k_steps_and_nis(circ, cfg):
    ekf = BatteryEKF(circ, cfg, soc0=0.95)
    rng = np.random.default_rng(11)
    load = lambda t: 8.0 + 6.0 * (np.sin(t / 7.0) > 0)
    nis = []
    x = circ.initial_state(0.95)
    for k in range(10000):
        i_a = load(k * 0.1)
        if k:
            x = circ.step(x, i_a, 0.1)
        ekf.step(i_a, circ.terminal_voltage_v(x, i_a) + rng.normal(0, 0.01), 0.1)
        if k > 2000:
            nis.append(ekf.nis)
    P = ekf.covariance
    np.testing.assert_array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0.0
    assert abs(ekf.soc - circ.soc(x)) < 0.01
    assert 0.7 < float(np.mean(nis)) < 1.4  # consistent filter on a matching model
    assert ekf.n_updates == 9999


def _textbook_ekf_step(circ, cfg, x, P, i_a, v, dt, n_iter):
    """The documented filter (module docstring of battery.ekf), written out with numpy
    from the public Jacobians and the config: predict, iterated update, Joseph form,
    q_b bounds, symmetrise and floor (no consider terms, no mismatch). (x, P, accepted)."""
    xn, F, G = step_and_jacobians(circ, x, i_a, dt)
    soc = circ.soc_at_charge(x[0])
    Q = np.diag([(cfg.process_noise_soc_per_sqrt_s * CMAX) ** 2,
                 (cfg.process_noise_vcp_v_per_sqrt_s * circ.polarization_capacitance_f(soc)) ** 2,
                 (cfg.process_noise_vcs_v_per_sqrt_s * circ.c_s_f) ** 2]) * dt \
        + cfg.current_noise_a ** 2 * np.outer(G, G)
    x0, P0 = xn, F @ P @ F.T + Q
    R = cfg.measurement_noise_v ** 2 + (circ.r_i_ohm * cfg.current_noise_a) ** 2
    xi = x0
    for it in range(n_iter):
        H = measurement_jacobian(circ, xi)[0]
        hlin = circ.terminal_voltage_v(xi, i_a) + H @ (x0 - xi)
        S = H @ P0 @ H + R
        if it == 0:
            nis = (v - hlin) ** 2 / S
        K = P0 @ H / S
        xnew = x0 + K * (v - hlin)
        if it == n_iter - 1 or abs(xnew[0] - xi[0]) < 1e-9 * CMAX:
            break
        xi = xnew
    if nis > cfg.gate_sigma ** 2:
        return x0, P0, False
    A = np.eye(3) - np.outer(K, H)
    P1 = A @ P0 @ A.T + R * np.outer(K, K)
    x1 = x0 + K * (v - hlin)
    x1[0] = min(max(x1[0], circ.charge_at_soc(-0.1)), circ.charge_at_soc(1.1))
    P1 = 0.5 * (P1 + P1.T)
    P1[np.diag_indices(3)] = np.maximum(np.diag(P1), [(cfg.min_soc_sigma * CMAX) ** 2,
                                                       1e-12, 1e-12])
    return x1, P1, True


def test_filter_on_filterpy_agrees_with_the_textbook_equations(circ, cfg):
    """BatteryEKF runs on filterpy (its kf is an ExtendedKalmanFilter that holds x and P);
    an independent numpy write-up of the documented equations gives the same numbers,
    a 2 V spike gated out by both (a wrong Q, R, F or a skipped iteration fails this)."""
    from filterpy.kalman import ExtendedKalmanFilter

    cfg = replace(cfg, consider_resistance_rel_std=0.0, consider_capacity_rel_std=0.0)
    fast = BatteryEKF(circ, cfg, soc0=0.7)
    fast.initialize(11.8, 0.0)
    assert isinstance(fast.kf, ExtendedKalmanFilter)
    xr, Pr = fast.state, fast.covariance
    rng = np.random.default_rng(5)
    x = circ.initial_state(0.85)
    for k in range(600):
        i_a = 10.0 + 5.0 * np.sin(k / 25.0)
        x = circ.step(x, i_a, 0.1)
        v = circ.terminal_voltage_v(x, i_a) + rng.normal(0, 0.01) + (2.0 if k == 400 else 0.0)
        a = fast.step(i_a, v, 0.1)
        xr, Pr, b = _textbook_ekf_step(circ, cfg, xr, Pr, i_a, v, 0.1, cfg.update_iterations)
        assert a == b
    assert fast.n_rejected == 1 and not fast.model_mismatch
    np.testing.assert_allclose(fast.state, xr, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.covariance, Pr, rtol=1e-9, atol=1e-9 * np.abs(Pr).max())
    assert abs(fast.soc - circ.soc(x)) < 0.02


def test_endurance_bounds(circ, cfg):
    ekf = BatteryEKF(circ, cfg)
    x = circ.initial_state(0.6)
    sig_q = 0.02 * CMAX  # sigma_SOC = 0.02
    ekf.set_state(x, np.diag([sig_q ** 2, 1.0, 1.0]))
    assert ekf.soc_sigma == pytest.approx(0.02)
    est, lo, hi = ekf.endurance_bounds(100.0)
    # quasi-steady fast path: within 0.5 % of the forward simulation (the reference) ...
    assert est == pytest.approx(forward_endurance(circ, x, 100.0).endurance_s, rel=0.005)
    # ... which step-control keywords select exactly
    assert ekf.endurance_bounds(100.0, dsoc_per_step=0.01)[0] == pytest.approx(
        forward_endurance(circ, x, 100.0).endurance_s)
    assert lo < est < hi
    # k=2, sigma 0.02: +/-0.04 SOC = +/-1056 C at ~8.9 A: ~ +/-119 s
    assert est - lo == pytest.approx(1056.0 / 8.9, rel=0.08)
    assert hi - est == pytest.approx(1056.0 / 8.9, rel=0.08)
    lo1, hi1 = ekf.endurance_bounds(100.0, k_sigma=1.0)[1:]
    assert lo < lo1 < est < hi1 < hi
    assert ekf.endurance_bounds(100.0, reserve_soc=0.7) == (0.0, 0.0, 0.0)


def test_bad_estimator_yaml(tmp_path):
    text = (config_dir() / "estimator.yaml").read_text()
    p = tmp_path / "estimator.yaml"
    p.write_text(text.replace("gate_sigma: 5.0", "gate_sigma: 0.1"))
    with pytest.raises(ConfigError) as e:
        EstimatorConfig.from_yaml(p)
    assert str(p) in str(e.value) and "'gate_sigma'" in str(e.value) and "[1, 1e+06]" in str(e.value)
    p.write_text("\n".join(l for l in text.splitlines() if "reserve_soc:" not in l))
    with pytest.raises(ConfigError, match="'reserve_soc'.*\\[0, 0.9\\]"):
        EstimatorConfig.from_yaml(p)


def test_plain_ekf_overshoots_where_iterated_does_not(circ, cfg):
    # Documents why update_iterations > 1: one plain-EKF update from 30 points off overshoots.
    for iters, bad in ((1, True), (5, False)):
        ekf = BatteryEKF(circ, replace(cfg, update_iterations=iters), soc0=0.60)
        ekf.initialize(12.0, 0.0)
        x = circ.initial_state(0.90)
        ekf.step(0.0, circ.terminal_voltage_v(x, 0.0), 0.1)
        raw = circ.soc_at_charge(ekf.charges_c[0])        # the state (bounded to [-0.1, 1.1])
        assert (abs(raw - 0.90) > 0.1) is bad
        assert 0.0 <= ekf.soc <= 1.0              # the published SOC is clipped


def _progpy_raw_run(circ, cfg, mission="docile"):
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.bench import scenarios as sc

    scn = [s for s in sc.all_scenarios(missions=(mission,), variants=("progpy_raw",))][0]
    d = sc.simulate_truth(scn, BatteryParams.from_yaml(), sc.mission_profile(mission))
    ekf = BatteryEKF(circ, cfg, soc0=1.0)
    rows = []
    for k, (i, v) in enumerate(zip(d["current_meas_a"].tolist(), d["voltage_meas_v"].tolist())):
        ekf.step(i, v, 0.1)
        rows.append((d["t_s"][k], ekf.soc, ekf.soc_sigma, d["soc_true"][k],
                     ekf.model_mismatch, ekf.mismatch_soc_sigma))
    return ekf, np.array(rows, dtype=float)


def test_model_mismatch_inflates_sigma_honestly(circ, cfg):
    """Truth = ProgPy pack with 6.7x our resistance: NIS monitor flags it, SOC stays in
    [0, 1] and the reported sigma covers the actual error (|err| <= 3 sigma) >= 80 % of the
    time after 120 s (it was 0 %: SOC -2.5 with sigma 0.001)."""
    ekf, r = _progpy_raw_run(circ, cfg)
    t, soc, sig, truth, mism, floor = r.T
    m = t >= 120.0
    assert np.all((soc >= 0.0) & (soc <= 1.0))
    assert mism.any() and ekf.monitor.peak_nis_mean > cfg.nis_mismatch_threshold
    cover = np.mean(np.abs(soc[m] - truth[m]) <= 3.0 * sig[m])
    assert cover >= 0.80, cover
    assert np.median(sig[m]) > 0.1            # "do not know", not a confident number
    assert floor[m].min() > 0.0


def test_no_mismatch_flag_on_the_nominal_pack(circ, cfg):
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.bench import scenarios as sc

    for variant in ("nominal", "soc_plus30", "resistance_plus30", "sensor_noise_bias"):
        scn = sc.all_scenarios(missions=("docile",), variants=(variant,))[0]
        d = sc.simulate_truth(scn, BatteryParams.from_yaml(), sc.mission_profile("docile"),
                              max_duration_s=900.0)
        ekf = BatteryEKF(circ, cfg, soc0=scn.assumed_soc0)
        peak = 0.0
        for k, (i, v) in enumerate(zip(d["current_meas_a"].tolist(),
                                       d["voltage_meas_v"].tolist())):
            ekf.step(i, v, 0.1)
            peak = max(peak, ekf.nis_mean)
        assert not ekf.monitor.mismatch_samples, variant
        assert ekf.mismatch_soc_sigma == 0.0
        assert peak < 0.5 * cfg.nis_mismatch_threshold, (variant, peak)


def test_yaml_matches_defaults(cfg):
    assert cfg == EstimatorConfig()
    assert cfg.reserve_soc == 0.2 and cfg.bounds_k_sigma == 2.0


def test_one_declaration_per_filter_setting():
    """Each filter setting is declared once (EstimatorConfig / AdaptiveConfig fields via
    params.setting); the specs, the node's parameter declarations and both documented
    YAML files (config/estimator.yaml, config/estimator_node.yaml) carry that declaration's
    default, type and range."""
    from dataclasses import fields

    from uav_prop_model.filters.fixed import ESTIMATOR_PARAMS
    from uav_prop_model.filters.adaptive import ADAPTIVE_PARAMS, AdaptiveConfig
    from uav_prop_model.config import read_yaml

    file_vals = read_yaml(config_dir() / "estimator.yaml")["estimator"]
    node_vals = read_yaml(config_dir() / "estimator_node.yaml")["estimator_node"][
        "ros__parameters"]
    try:
        from uav_prop_model.estimation.estimator_params import PARAMS
    except ImportError:       # no rclpy: the ROS declarations are checked where it is
        PARAMS = None
    for cls, specs in ((EstimatorConfig, ESTIMATOR_PARAMS), (AdaptiveConfig, ADAPTIVE_PARAMS)):
        assert list(specs) == [f.name for f in fields(cls)]
        for f in fields(cls):
            s = specs[f.name]
            assert s.default == f.default and s.min <= f.default <= s.max, f.name
            assert node_vals[f.name] == f.default and \
                type(node_vals[f.name]) is type(f.default), f.name
            if cls is EstimatorConfig:
                assert file_vals[f.name] == f.default, f.name
            if PARAMS is not None:
                p = PARAMS[f.name]
                assert (p.default, p.min, p.max, p.unit, p.description) == \
                    (f.default, s.min, s.max, s.unit, s.description), f.name
    assert set(file_vals) == set(ESTIMATOR_PARAMS)


def test_reconfigure_takes_only_the_runtime_settings(circ, cfg):
    """reconfigure: the gate (and the NIS monitor's clip with it), reserve and bounds change
    on a running filter; a noise setting would need a new filter and is refused by name."""
    ekf = BatteryEKF(circ, cfg, soc0=0.8)
    ekf.initialize(11.8, 0.0)
    ekf.reconfigure(replace(cfg, gate_sigma=3.0, reserve_soc=0.3))
    assert ekf.gate_sigma == pytest.approx(3.0) and ekf.monitor.cap == pytest.approx(36.0)
    assert ekf.config.reserve_soc == 0.3
    with pytest.raises(ValueError, match="measurement_noise_v"):
        ekf.reconfigure(replace(cfg, measurement_noise_v=0.02))
    assert ekf.config.measurement_noise_v == cfg.measurement_noise_v


@pytest.mark.parametrize("adaptive", [False, True])
def test_a_copied_filter_runs_on_its_own(circ, cfg, adaptive):
    """copy.deepcopy of a running filter (the processor's gap test, what-if runs) gives a
    filter that steps exactly as the original would, without touching it (no buffer of the
    filterpy object shared between the two)."""
    import copy

    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF

    f = AdaptiveBatteryEKF(circ, cfg, soc0=0.8) if adaptive else BatteryEKF(circ, cfg, soc0=0.8)
    f.initialize(11.8, 7.0)
    for _ in range(50):
        f.step(7.0, 11.7, 0.1)
    g = copy.deepcopy(f)
    x_f = f.state
    for _ in range(50):
        g.step(9.0, 11.6, 0.1)
    np.testing.assert_array_equal(f.state, x_f)          # the original untouched
    for _ in range(50):
        f.step(9.0, 11.6, 0.1)
    np.testing.assert_array_equal(f.state, g.state)
    np.testing.assert_array_equal(f.covariance, g.covariance)
