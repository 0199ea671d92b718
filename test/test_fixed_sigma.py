"""Issue 12, fixed-parameter filter (BatteryEKF, adapt_parameters: false): the SOC sigma the
node publishes is honest (|error| <= 2 sigma in >= 90 % of outputs) when the pack differs
from battery.yaml, through the consider terms of the resistance and capacity
(battery_consider) and, for a gross mismatch, the NIS monitor; and it is the node's figure.

The truths are the bench scenarios (bench.scenarios: their own aged circuit / ProgPy pack,
sensors with noise, quantisation); each docile run of the fixed filter takes ~2 s.
"""
from dataclasses import replace

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters.fixed import BatteryEKF, EstimatorConfig
from uav_prop_model.battery.kernel import consider_jacobians
from uav_prop_model.bench import scenarios as sc
from uav_prop_model.bench import sigma_coverage as cov

FIXED = ("uav_prop_ekf",)
NO_CONSIDER = dict(consider_resistance_rel_std=0.0, consider_capacity_rel_std=0.0)


@pytest.fixture(scope="module")
def docile():
    return sc.mission_profile("docile")


def _scenario(variant, mission="docile"):
    return sc.all_scenarios(missions=(mission,), variants=(variant,))[0]


def _within(r, key="sigma_published"):
    return float(np.mean(np.abs(r["soc"] - r["soc_true"]) <= 2.0 * r[key]))


def test_consider_jacobians_match_aged_circuits():
    """F_p, H_p against central differences of BatteryParams.aged (the truth's ageing), in
    the filter's coordinates (q_b of the configured pack: q_b,true = k_c q_b)."""
    p = BatteryParams.from_yaml()
    c = BatteryCircuit(p)
    x = c.step(np.array(c.initial_state(0.6)), 12.0, 30.0)   # RC charged, mid SOC
    cur, dt, e = 12.0, 0.1, 1e-5

    def f(kr, kc):
        ca = BatteryCircuit(p.aged(kc, kr))
        xa = x * np.array([kc, 1.0, 1.0])
        return ca.step(xa, cur, dt) / np.array([kc, 1.0, 1.0]), \
            ca.terminal_voltage_v(xa, cur)

    Fp, Hp = consider_jacobians(c, x, cur, dt)
    for j, (a, b) in enumerate((((1 + e, 1), (1 - e, 1)), ((1, 1 + e), (1, 1 - e)))):
        (xa, va), (xb, vb) = f(*a), f(*b)
        np.testing.assert_allclose(Fp[:, j], (xa - xb) / (2 * e), rtol=1e-5, atol=1e-7)
        assert Hp[j] == pytest.approx((va - vb) / (2 * e), abs=1e-7)
    assert Fp[0, 1] > 0.0   # d q_b+/d k_c = i_b dt: a smaller pack (k_c < 1) empties faster


@pytest.mark.parametrize("which,scale", [("resistance_scale", 1.05), ("capacity_scale", 0.97)])
def test_sensitivity_predicts_the_error_of_a_slightly_different_pack(docile, which, scale):
    """First order: the SOC error a pack with k = 1 + dp adds (same noise, same seed) is
    -M[0, j] dp / C_max (M = d(x_true - x_est)/dp, the sensitivity the filter propagates) -- the consider sigma is this
    error at dp = 1 sigma, so this checks it is the right size (not just 'large')."""
    base = _scenario("nominal")
    aged = replace(base, **{which: scale})
    p = BatteryParams.from_yaml()
    c = BatteryCircuit(p)
    cfg = EstimatorConfig.from_yaml()
    runs = []
    for scn in (base, aged):
        d = sc.simulate_truth(scn, p, docile, max_duration_s=900.0)
        f = BatteryEKF(c, cfg, soc0=1.0)
        err, m = [], []
        for k, (i, v) in enumerate(zip(d["current_meas_a"].tolist(),
                                       d["voltage_meas_v"].tolist())):
            f.step(i, v, 0.1)
            if k % 50 == 0 and k > 600:
                err.append(f.soc - d["soc_true"][k])
                m.append(f.consider.M[0][0 if which == "resistance_scale" else 1] / c.capacity_c)
        runs.append((np.array(err), np.array(m)))
    (e0, m0), (e1, _) = runs
    de = e1 - e0
    pred = -m0 * (scale - 1.0)
    assert np.max(np.abs(de)) > 1e-3                    # the pack difference shows
    rel = np.abs(de - pred) / np.maximum(np.abs(pred), 2e-3)
    assert np.max(rel) < 0.1, (np.max(rel), de[:5], pred[:5])   # measured: <= 4 %


@pytest.mark.parametrize("variant", ["resistance_plus30", "capacity_fade10"])
def test_published_sigma_covers_an_aged_pack(docile, variant):
    """Resistance +30 % / capacity -10 % (whole docile flight): >= 90 % within 2 sigma and
    still valid (sigma <= 0.05) nearly always. Without the consider terms (the filter before
    issue 12) the same run misses (it was 72-84 %): the check can fail."""
    scn = _scenario(variant)
    r = cov.series(scn, FIXED, profile=docile)["uav_prop_ekf"]
    assert _within(r) >= 0.9, _within(r)
    assert np.mean(r["sigma_published"] <= cov.MAX_VALID_SOC_STD) > 0.99
    old = cov.series(scn, FIXED, profile=docile,
                     ekf_cfg=replace(EstimatorConfig.from_yaml(), **NO_CONSIDER))["uav_prop_ekf"]
    assert _within(old) < 0.9, _within(old)
    np.testing.assert_allclose(r["soc"], old["soc"], atol=1e-12)   # the estimate is the same


def test_nominal_pack_stays_tight_and_unchanged(docile):
    """Truth = the filter's model: the estimate is bit-identical to the plain EKF's, no
    mismatch is flagged, and the sigma is the consider term's (valid throughout after the
    first seconds, below 0.05), with the errors well inside it."""
    scn = _scenario("nominal")
    d = sc.simulate_truth(scn, BatteryParams.from_yaml(), docile)
    c = BatteryCircuit(BatteryParams.from_yaml())
    cfg = EstimatorConfig.from_yaml()
    f = BatteryEKF(c, cfg, soc0=1.0)
    g = BatteryEKF(c, replace(cfg, **NO_CONSIDER), soc0=1.0)
    sig = []
    for k, (i, v) in enumerate(zip(d["current_meas_a"].tolist(), d["voltage_meas_v"].tolist())):
        f.step(i, v, 0.1)
        g.step(i, v, 0.1)
        assert f.charges_c == g.charges_c
        if k >= 100:
            sig.append(f.soc_sigma)
            assert f.soc_sigma >= g.soc_sigma
    sig = np.array(sig)
    assert not f.monitor.mismatch_samples and f.consider.scale == 1.0
    assert f.monitor.moved_soc == 0.0
    assert sig.max() < cov.MAX_VALID_SOC_STD
    assert abs(f.soc - d["soc_true"][-1]) < 0.5 * f.soc_sigma


def test_gross_mismatch_is_flagged_and_not_valid(docile):
    """3x the resistance, 40 mV noise (real_pack): the fixed filter cannot be right; the
    mismatch is flagged, the sigma grows to the size of the errors (>= 90 % within 2 sigma,
    it was 23 %) and the outputs are not valid."""
    r = cov.series(_scenario("real_pack"), FIXED, profile=docile)["uav_prop_ekf"]
    err = np.abs(r["soc"] - r["soc_true"])
    assert err.max() > 0.2                                  # the filter is far off ...
    assert _within(r) >= 0.9, _within(r)                    # ... and says so
    late = r["t_s"] > 120.0
    assert np.mean(r["sigma_published"][late] > cov.MAX_VALID_SOC_STD) > 0.95


def test_the_tool_measures_what_the_node_publishes(docile):
    """EstimatorProcessor (adapt_parameters false) fed the scenario's measured samples as
    BatteryState publishes EnduranceEstimate.soc_std = the tool's 'published' sigma at every
    output; on a gross mismatch its status says 'model mismatch' and the output is not
    valid."""
    pytest.importorskip("rclpy")
    from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor

    scn = _scenario("real_pack")
    ser = cov.series(scn, FIXED, profile=docile, max_duration_s=180.0)
    r, d = ser["uav_prop_ekf"], ser["_data"]
    proc = EstimatorMsgProcessor({"adapt_parameters": False, "initial_soc": scn.assumed_soc0})
    node = {}
    for k, (i, v) in enumerate(zip(d["current_meas_a"].tolist(), d["voltage_meas_v"].tolist())):
        out = proc.on_battery(_battery_msg(k, i, v), k * sc.DT_S)
        if out.endurance is not None:
            node[k] = out.endurance
    ks = [k for k in r["k"].tolist() if k in node]
    assert len(ks) > 0.95 * len(r["k"])
    for k, s in zip(r["k"].tolist(), r["sigma_published"].tolist()):
        if k in node:
            assert node[k].soc_std == pytest.approx(s, rel=1e-6), k
    last = node[max(node)]
    assert not last.valid and "model mismatch" in last.status_text, last.status_text


def _battery_msg(k, i, v):
    from sensor_msgs.msg import BatteryState

    m = BatteryState()
    m.header.stamp.sec, m.header.stamp.nanosec = k // 10, (k % 10) * 100_000_000
    m.voltage, m.current, m.present = float(v), -float(i), True   # ROS: < 0 discharging
    return m


def test_restart_keeps_the_widened_sigma(docile, tmp_path):
    """A restart (state file) resumes the consider terms and the mismatch evidence: the first
    output after it is as uncertain as the last before (without them the sigma fell back to
    P's, 0.002, on this 3x-resistance pack); a malformed part is ignored and said."""
    pytest.importorskip("rclpy")
    import json

    from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor

    d = sc.simulate_truth(_scenario("real_pack"), BatteryParams.from_yaml(), docile,
                          max_duration_s=130.0)
    im, vm = d["current_meas_a"].tolist(), d["voltage_meas_v"].tolist()
    path = tmp_path / "state.json"
    prm = {"adapt_parameters": False, "initial_soc": 1.0, "state_file": str(path)}
    wall = lambda: 1000.0       # noqa: E731  (the state file is fresh)
    proc = EstimatorMsgProcessor(prm, wall_clock=wall)
    n = 1200
    for k in range(n):
        out = proc.on_battery(_battery_msg(k, im[k], vm[k]), k * sc.DT_S)
    before = proc.core.filter.soc_sigma()
    assert before > 0.05 and proc.core.ekf.consider.qb_var() > 0.0
    saved = json.loads(path.read_text())
    for variant in ("ok", "malformed"):
        if variant == "malformed":
            saved["extra"]["uncertainty"]["consider"]["M"] = "x"
            path.write_text(json.dumps(saved))
        p2 = EstimatorMsgProcessor(prm, wall_clock=wall)
        assert p2.core.resumed, p2.core.state_message
        k = n + 10
        out = p2.on_battery(_battery_msg(k, im[k], vm[k]), k * sc.DT_S)
        if variant == "ok":
            assert out.endurance.soc_std >= 0.9 * before, (out.endurance.soc_std, before)
        else:
            assert "consider terms malformed" in p2.core.state_message
            assert p2.core.ekf.consider.scale == 1.0
