"""Estimator bench: each baseline on a synthetic case, truth models, metrics, results schema."""
import json
import math

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.bench import scenarios as sc
from uav_prop_model.bench.estimators import (ESTIMATOR_NAMES, CoulombCounter, OpenLoop,
                                             PX4Style, ProgPyUKF, UkfSettings)
from uav_prop_model.bench.px4_style import PX4StyleEstimator
from uav_prop_model.bench.run import _forecast_times

P = BatteryParams()
C = BatteryCircuit(P)


def test_coulomb_counting_exact_without_noise():
    cc = CoulombCounter(C.capacity_c, 1.0)
    cc.step(5.0, 12.0, 0.1)  # first sample: no interval yet
    for _ in range(1000):
        cc.step(5.0, 12.0, 0.1)
    assert cc.soc == pytest.approx(1.0 - 5.0 * 100.0 / C.capacity_c, abs=1e-12)
    assert cc.updates == 1000


def test_open_loop_equals_truth_circuit_without_noise():
    ol = OpenLoop(C, 0.9)
    x = C.initial_state(0.9)
    ol.step(8.0, 0.0, 0.1)
    for k in range(500):
        cur = 8.0 if k < 250 else 15.0
        x = C.step(x, cur, 0.1)
        v = ol.step(cur, 0.0, 0.1)
        assert v == pytest.approx(C.terminal_voltage_v(x, cur), abs=1e-9)
    assert ol.soc == pytest.approx(C.soc(x), abs=1e-12)


def _step_load(n, lo=2.0, hi=12.0, period=100):
    return np.where((np.arange(n) // (period // 2)) % 2 == 0, lo, hi)


def test_px4_rls_converges_to_true_resistance_on_step_load():
    r_pack = 0.030  # ohm; 10 mOhm per cell, twice PX4's 5 mOhm default
    ocv = np.linspace(3.3, 4.2, 50)
    est = PX4StyleEstimator(3, 20000.0, ocv, np.linspace(0, 1, 50))
    errs = []
    for k, i in enumerate(_step_load(3000)):
        est.step(float(i), 11.7 - r_pack * float(i), 0.1)
        errs.append(abs(est.r_cell_ohm * 3 - r_pack))
    # from 5 mOhm/cell (15 mOhm pack) toward 30 mOhm; the tail is slow because PX4 accepts an
    # RLS update only when it lowers the covariance norm
    assert errs[-1] < 0.1 * r_pack
    assert errs[-1] < errs[300] < errs[0]
    assert est.predicted_voltage_v(12.0) == pytest.approx(11.7 - r_pack * 12.0, abs=0.03)


def test_px4_voltage_soc_at_rest_and_fusion_with_counting():
    px = PX4Style(C)
    x = C.initial_state(0.6)
    px.step(0.0, C.terminal_voltage_v(x, 0.0), 0.1)
    assert px.soc == pytest.approx(0.6, abs=0.005)  # initialised from the OCV curve
    # a constant load of 10 A with a perfectly compensating resistance: SOC follows charge
    px.f.r_internal_cell_ohm = C.dc_resistance_ohm(0.6) / 3
    for _ in range(3000):
        x = C.step(x, 10.0, 0.1)
        px.step(10.0, C.terminal_voltage_v(x, 10.0), 0.1)
    assert px.soc == pytest.approx(C.soc(x), abs=0.01)
    t_rem = px.operator_remaining_s(0.2, 0.0, 10.0)
    assert t_rem == pytest.approx((px.soc - 0.2) * C.capacity_c / px.f.i_avg, rel=1e-9)


def test_px4_linear_ocv_is_stock_px4_map():
    v, s = PX4StyleEstimator.linear_ocv(3.5, 4.05)
    est = PX4StyleEstimator(3, 1000.0, v, s)
    est.step(0.0, 3 * 3.775, 0.1)
    assert est.soc == pytest.approx(0.5, abs=1e-9)


def test_progpy_truth_scaled_pack_full_voltage_and_capacity():
    t = sc.ProgPyTruth(1.0)
    v_full = t.voltage_v(0.0)
    assert 12.4 < v_full < 12.7                    # ~12.6 V: 3 x 4.183 V
    assert v_full == pytest.approx(3 * 4.183, abs=0.01)
    assert t.m.parameters["qMax"] == pytest.approx(6.6 * 3600.0)
    assert t.soc() == pytest.approx(1.0)
    p = sc.progpy_pack_parameters()
    # resistance scaled by 3 cells / capacity factor ~3: same per-ampere drop as one cell
    assert p["Rs"] == pytest.approx(0.0538926 * 3 / (23760 / 7856.3254), rel=1e-6)


def test_progpy_model_configured_from_pack_has_the_pack_ocv():
    from progpy.models import BatteryCircuit as PPBattery

    m = PPBattery(**sc.progpy_params_from_pack(P))
    pp = m.parameters
    for soc in (1.0, 0.8, 0.5, 0.2):
        x = m.StateContainer({"tb": 292.1, "qb": sc.progpy_qb_of_soc(pp, soc), "qcp": 0.0,
                              "qcs": 0.0})
        assert float(m.output(x)["v"]) == pytest.approx(
            C.open_circuit_voltage_v(C.initial_state(soc)), abs=1e-9)


def test_progpy_ukf_tracks_soc_on_a_synthetic_discharge():
    ukf = ProgPyUKF(UkfSettings(), 0.95, P)  # assumed 0.95, truth 1.0
    x = C.initial_state(1.0)
    ukf.step(8.0, C.terminal_voltage_v(x, 8.0), 0.1)
    for k in range(3000):
        cur = 8.0 if (k // 300) % 2 == 0 else 14.0
        x = C.step(x, cur, 0.1)
        ukf.step(cur, C.terminal_voltage_v(x, cur), 0.1)
    assert ukf.updates == 300  # 1 Hz
    assert ukf.soc == pytest.approx(C.soc(x), abs=0.01)


def test_truth_simulation_reserve_noise_and_quantisation():
    prof = {"t_s": np.arange(0, 600.0, 0.1), "power_w": np.full(6000, 150.0),
            "current_a": np.full(6000, 13.0)}
    scn = sc.Scenario("unit", "docile", "nominal", truth_soc0=0.3)
    d = sc.simulate_truth(scn, P, prof)
    # ~0.1 * 26400 C at ~14 A: reserve before the 600 s "mission" ends
    assert 120.0 < d["t_reserve_s"] < 300.0 and not d["extended_past_mission"]
    assert d["soc_true"][-1] <= 0.2 < d["soc_true"][-2]
    lsb = scn.sensors.voltage_lsb_v
    assert np.allclose(d["voltage_meas_v"] / lsb, np.round(d["voltage_meas_v"] / lsb))
    assert np.allclose(d["voltage_true_v"] * d["current_true_a"], 150.0, rtol=1e-3)
    d2 = sc.simulate_truth(scn, P, prof)
    assert np.array_equal(d["voltage_meas_v"], d2["voltage_meas_v"])  # seeded
    # extension past the mission at the last power
    long = sc.simulate_truth(sc.Scenario("unit2", "docile", "nominal", truth_soc0=0.9), P,
                             prof)
    assert long["extended_past_mission"] and long["t_reserve_s"] > 600.0


def test_aged_truth_fade_keeps_the_ocv_curve():
    aged = BatteryCircuit(sc.aged_params(P, 0.9, 1.3))
    for soc in (0.9, 0.5, 0.25):
        assert aged.open_circuit_voltage_v(aged.initial_state(soc)) == pytest.approx(
            C.open_circuit_voltage_v(C.initial_state(soc)), abs=1e-9)
    assert aged.capacity_c == pytest.approx(0.9 * C.capacity_c)
    assert aged.r_i_ohm == pytest.approx(1.3 * C.r_i_ohm)


def test_common_forecast_constant_current():
    cum = np.concatenate([[0.0], np.cumsum(np.full(10000, 5.0) * 0.1)])
    assert _forecast_times(cum, 100, 500.0, 0.1) == pytest.approx(100.0)
    assert _forecast_times(cum, 100, 0.0, 0.1) == 0.0


def test_quick_bench_results_schema(tmp_path):
    from uav_prop_model.bench.__main__ import main

    assert main(["--out", str(tmp_path), "--quick"]) == 0
    text = (tmp_path / "results.json").read_text()
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"not strict JSON: {c}"))
    assert set(doc["results"]) == {"docile_nominal", "docile_sensor_noise_bias"}
    keys = {"soc_rmse", "endurance_err_median", "endurance_err_p90", "voltage_rmse_v",
            "cpu_us_per_update"}
    from uav_prop_model.bench.plan_aware import FORECAST_NAMES

    for scn, per in doc["results"].items():
        assert set(per) == set(ESTIMATOR_NAMES) | set(FORECAST_NAMES)
        for est in FORECAST_NAMES:   # forecasts: scored on endurance and bounds only
            m = per.pop(est)
            assert {"endurance_err_median", "endurance_err_p90", "bound_coverage",
                    "pit_hist", "crps_rel_mean"} <= set(m)
            assert 0.0 <= m["bound_coverage"] <= 1.0
            assert sum(m["pit_hist"]) > 0
        for est, m in per.items():
            assert keys <= set(m)
            assert 0.0 <= m["soc_rmse"] < 1.0
            assert m["cpu_us_per_update"] > 0.0
            if est == "coulomb_counting":
                assert m["voltage_rmse_v"] is None  # no voltage model (NaN -> null)
            else:
                assert 0.0 < m["voltage_rmse_v"] < 1.0
        assert per["uav_prop_ekf"]["soc_rmse"] < 0.01
    for k in ("solve_us", "ekf_us", "mission_x_realtime"):
        assert doc["speed"][k] > 0.0
    assert (tmp_path / "bench.md").read_text().strip()


def test_bench_only_refuses_an_unknown_scenario_naming_the_known(tmp_path):
    from uav_prop_model.bench.run import run_bench

    with pytest.raises(ValueError, match=r"unknown scenario\(s\) \['dynamic_nominall'\].*"
                                         r"dynamic_nominal"):
        run_bench(tmp_path, only=["dynamic_nominall"])
