"""Adaptive EKF on the bench's docile scenarios: pins the fix of the nominal regression
(k_c as a consider state kept its prior sigma in every coulomb counted) without letting a
wrong initial SOC leak into the capacity scale (state u = q_b / k_c, iterated update).

Since issue 11 the adaptive filter is the default and is built for real packs: it admits a
voltage bias (sensor offset / OCV error, prior 10 mV/cell) and a 20 % load-sag model error,
and learns the resistance fast. On this simulator, whose truth has neither, that costs
accuracy: nominal SOC RMSE 0.3 -> 0.4 points (common-load endurance error 1 -> 3.5 %; with the
load-driven k_r walk of issue 12 0.27 points, 1.4 %). The bounds below pin today's figures with
a small margin; the issue-11 note says why."""
import pytest

from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters.fixed import EstimatorConfig
from uav_prop_model.bench.run import run_scenario
from uav_prop_model.bench.settings import load_bench_config
from uav_prop_model.bench.scenarios import all_scenarios, mission_profile

NAME = "uav_prop_ekf_adaptive"


@pytest.fixture(scope="module")
def results():
    params = BatteryParams.from_yaml()
    cfg = EstimatorConfig.from_yaml()
    bs, acfg, ukf = load_bench_config()
    prof = mission_profile("docile")
    out = {}
    for scn in all_scenarios(missions=("docile",),
                             variants=("nominal", "soc_plus30", "soc_minus30", "capacity_fade10")):
        out[scn.variant] = run_scenario(scn, params, prof, cfg, acfg, ukf, bs,
                                        names=(NAME,))["estimators"][NAME]
    return out


def test_nominal_accuracy(results):
    r = results["nominal"]
    assert r["soc_rmse"] <= 0.006, r["soc_rmse"]        # measured 0.0027
    assert r["endurance_err_median_common_load"] <= 0.04, r
    assert abs(r["capacity_scale_final"] - 1.0) <= 0.02   # measured 0.997


def test_capacity_fade_learnt_in_the_right_direction(results):
    """Capacity prior sigma 0.05 (was 0.02: 5 sigma from this 10 % fade, and the published
    sigma broke its promise on capacity_fade10, issue 12), k_c held at rest: one flight now
    finds the fade (measured k_c 0.906; 0.981 with the 0.02 prior) and SOC RMSE falls from
    2.8 to 1.4 points."""
    r = results["capacity_fade10"]
    assert 0.87 < r["capacity_scale_final"] < 0.95, r["capacity_scale_final"]
    assert r["soc_rmse"] <= 0.02, r["soc_rmse"]


@pytest.mark.parametrize("variant", ["soc_plus30", "soc_minus30"])
def test_wrong_initial_soc_does_not_leak_into_capacity(results, variant):
    r = results[variant]
    assert abs(r["capacity_scale_final"] - 1.0) <= 0.03, r["capacity_scale_final"]
    assert r["soc_rmse"] <= 0.025, r["soc_rmse"]


def test_start_under_load_does_not_know_the_pairs():
    """A start under load does not know how long the load has been on: the RC pairs start
    half-charged with half as their sigma (BatteryEKF: at their steady state); after a
    re-initialisation in flight (``load_settled``) at their steady state."""
    from uav_prop_model.battery.circuit import BatteryCircuit
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    c = BatteryCircuit(BatteryParams.from_yaml())
    cold = AdaptiveBatteryEKF(c, soc0=0.9)
    warm = AdaptiveBatteryEKF(c, soc0=0.9, load_settled=True)
    for f in (cold, warm):
        f.initialize(11.8, 20.0)
    qcs_ss = 20.0 * c.tau_s_s
    assert warm.charges_c[2] == pytest.approx(qcs_ss)
    assert cold.charges_c[2] == pytest.approx(0.5 * qcs_ss)
    assert cold.covariance[2, 2] == pytest.approx(warm.covariance[2, 2] + (0.5 * qcs_ss) ** 2)


def test_progpy_raw_from_the_nameplate():
    """ProgPy's pack (6.7x the resistance, its pairs empty at the loaded start), the filter
    configured from the nameplate only: issue 11's target, SOC RMSE <= 2 points. Measured
    0.34 points. Before: 9.8 with the characterised pack's 7.33 Ah for the 6.6 Ah label and
    the pairs started at their steady state; 4.3 with the label's 6.6 Ah and half-charged
    pairs; 3.2 with the SOC also held under load while the resistance flags a mismatch;
    0.34 with the SOC the voltage moved before the flag taken back as well. (Its sigma's
    coverage: tools.sigma_coverage, test_adaptive_sigma_honesty.)"""
    params = BatteryParams.from_yaml()
    cfg = EstimatorConfig.from_yaml()
    bs, acfg, ukf = load_bench_config()
    scn = all_scenarios(missions=("docile",), variants=("progpy_raw",))[0]
    r = run_scenario(scn, params, mission_profile("docile"), cfg, acfg, ukf, bs,
                     names=(NAME,))["estimators"][NAME]
    assert r["soc_rmse"] <= 0.02, r["soc_rmse"]
