"""Adaptive EKF on the bench's docile scenarios: pins the fix of the nominal regression
(k_c as a consider state kept its prior sigma in every coulomb counted) without letting a
wrong initial SOC leak into the capacity scale (state u = q_b / k_c, iterated update)."""
import pytest

from uav_prop_model.battery import BatteryParams
from uav_prop_model.battery_ekf import EstimatorConfig
from uav_prop_model.bench.run import load_bench_config, run_scenario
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
    assert r["soc_rmse"] <= 0.003, r["soc_rmse"]
    assert r["endurance_err_median_common_load"] <= 0.01, r
    assert abs(r["capacity_scale_final"] - 1.0) <= 0.03


def test_capacity_fade_converges(results):
    r = results["capacity_fade10"]
    assert abs(r["capacity_scale_final"] - 0.90) <= 0.02, r["capacity_scale_final"]
    assert r["soc_rmse"] <= 0.005


@pytest.mark.parametrize("variant", ["soc_plus30", "soc_minus30"])
def test_wrong_initial_soc_does_not_leak_into_capacity(results, variant):
    r = results[variant]
    assert abs(r["capacity_scale_final"] - 1.0) <= 0.03, r["capacity_scale_final"]
    assert r["soc_rmse"] <= 0.01, r["soc_rmse"]
