"""The estimator's fast paths (issue 25, "speed where the time goes") give the very floats of
the plain forms they replace: the discharge tables of an aged pack, the adaptive filter's
predicted voltage, the prediction PackFilter.correct hands back, the F and Q written in place."""
import math

import numpy as np
import pytest

from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.circuit import BatteryCircuit, aged_circuit
from uav_prop_model.battery.discharge_table import N_NODES, S_MAX, S_MIN, DischargeTable
from uav_prop_model.battery.kernel import adaptive_measurement, scaled_step_jacobians
from uav_prop_model.estimation.pack_filter import PackFilter
from uav_prop_model.estimation.estimator_params import NODE_NAME, PARAMS
from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
from uav_prop_model.params import validate_all

BASE = BatteryParams.from_yaml()


@pytest.mark.parametrize("scales", [(1.0, 1.0, 1.0), (0.87, 1.31, 0.93), (1.1, 2.4, 1.7)])
def test_discharge_table_is_the_scalar_equations_node_by_node(scales):
    """R_cp, C_cp on the grid (exponentials cached per rate, shared by every aged pack) are
    the scalar methods' floats, and the valid range is the contiguous one around SOC 0.5."""
    c = BatteryCircuit(BASE.aged(*scales))
    tab = DischargeTable(c)
    s = np.linspace(S_MIN, S_MAX, N_NODES).tolist()
    rcp = [c.polarization_resistance_ohm(v) for v in s]
    ccp = [c.polarization_capacitance_f(v) for v in s]
    assert (tab.rtot4 == 4.0 * (c.r_i_ohm + c.r_s_ohm + np.array(rcp))).all()
    tau = np.maximum(np.abs(np.array(rcp) * np.array(ccp)), c.tau_s_s)
    assert tab.tau_max_from == np.maximum.accumulate(tau[::-1])[::-1].tolist()
    ok = [c.storage_capacitance_f(v) > 0.0 and c.ocv_at_soc_v(v) > 0.0 for v in s]
    lo = hi = int(round(0.5 / (S_MAX - S_MIN) * (N_NODES - 1)))
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < N_NODES - 1 and ok[hi + 1]:
        hi += 1
    assert (tab.s_lo, tab.s_hi) == (s[lo], s[hi])


def test_aged_circuit_is_cached_by_parameters_and_scales():
    a = aged_circuit(BASE, 0.95, 1.2, 1.1)
    assert aged_circuit(BASE, 0.95, 1.2, 1.1) is a
    assert aged_circuit(BASE, 0.95, 1.2, 1.0) is not a
    assert a.params == BASE.aged(0.95, 1.2, 1.1)


def _loaded_filter() -> AdaptiveBatteryEKF:
    f = AdaptiveBatteryEKF(BatteryCircuit(BASE), soc0=0.7)
    f.initialize(11.6, 8.0)
    for k in range(50):
        f.step(8.0 + (k % 7), 11.5 - 0.002 * k, 0.1)
    return f


def test_adaptive_predict_writes_the_kernels_F_and_process_noise():
    """predict's in-place F and Q are the 7x7 assembled from scaled_step_jacobians and
    var_I G G^T + diag(densities) dt, float for float (the forms they replaced)."""
    f = _loaded_filter()
    x, cur, dt = f.state.tolist(), 9.5, 0.1
    u, qcp, qcs, kc, kr, bv, ks = x
    xn, F3, G3, Fk = scaled_step_jacobians(f.circuit, u, qcp, qcs, cur, dt, kc, kr, ks)
    F = np.eye(7)
    for i in range(3):
        F[i] = [*F3[i], Fk[i][0], Fk[i][1], 0.0, Fk[i][2]]
    G = np.array([*G3, 0.0, 0.0, 0.0, 0.0])
    load = cur / f._i_1c
    qcp_density = (f.config.process_noise_vcp_v_per_sqrt_s *
                   f.circuit.polarization_capacitance_f(f.soc)) ** 2
    Q = f._var_i * np.outer(G, G)
    Q.flat[::8] += np.array([f._qsoc, qcp_density, f._qcs, f._qkc, f._qkr * (load * kr) ** 2,
                             f._qbv, f._qkr * (load * ks) ** 2]) * dt
    f.predict(cur, dt)
    assert (f.kf.F == F).all() and (f.kf.Q == Q).all()
    assert f.state.tolist() == [*xn, kc, kr, bv, ks]


def test_predicted_voltage_is_the_measurement_models():
    f = _loaded_filter()
    for cur in (0.0, 7.3, 25.0):
        assert f.predicted_voltage_v(cur) == adaptive_measurement(f.circuit, f.state, cur)[0]


@pytest.mark.parametrize("adaptive", [True, False])
def test_correct_returns_the_prediction_before_the_update(adaptive):
    pf = PackFilter(validate_all(NODE_NAME, PARAMS, {"initial_soc": 0.8,
                                                     "adapt_parameters": adaptive}))
    pf.initialize(11.8, 6.0)
    pf.predict_over(0.1, 6.5, 0.1)
    before = pf.predicted_voltage(6.5)
    ok, v_pred = pf.correct(11.7, 6.5)
    assert ok and v_pred == before and math.isfinite(v_pred)
    assert pf.predicted_voltage(6.5) != before       # the update moved the state


def test_one_battery_estimate_per_output(monkeypatch):
    """The present-power endurance and the forecast due with it take one battery estimate
    (OutputBuilder._battery): battery_estimate_of runs once per output whose endurance is
    computed, not again for the forecast, and the forecast gets the endurance's own estimate
    (the one OutputBuilder._battery gave: battery_estimate_of's, its SOC moved where the SOC
    shown is held under discharge, estimation/discharge_hold)."""
    import uav_prop_model.estimation.outputs as outputs_mod
    import uav_prop_model.forecast.processor as processor_mod
    from uav_prop_model.estimation import BatterySample, EstimatorProcessor
    made, used, given = [], [], []
    real_estimate = outputs_mod.battery_estimate_of
    real_forecast = processor_mod.ForecastProcessor.forecast
    real_battery = outputs_mod.OutputBuilder._battery

    def giving(self):
        given.append(real_battery(self))
        return given[-1]

    def counting(*args, **kwargs):
        made.append(real_estimate(*args, **kwargs))
        return made[-1]

    def seen(self, t_s, bat, *args, **kwargs):
        used.append(bat)
        return real_forecast(self, t_s, bat, *args, **kwargs)
    monkeypatch.setattr(outputs_mod, "battery_estimate_of", counting)
    monkeypatch.setattr(processor_mod.ForecastProcessor, "forecast", seen)
    monkeypatch.setattr(outputs_mod.OutputBuilder, "_battery", giving)
    from uav_prop_model.bench.scenarios import (DT_S, all_scenarios, mission_profile,
                                                simulate_truth)
    docile = all_scenarios(missions=("docile",), variants=("nominal",))[0]
    data = simulate_truth(docile, BASE, mission_profile("docile"))
    im, vm = data["current_meas_a"].tolist(), data["voltage_meas_v"].tolist()
    proc = EstimatorProcessor({"initial_soc": 1.0})
    endurances = forecasts = 0
    for k in range(2500):                  # the docile mission's first 250 s
        out = proc.on_battery(BatterySample.discharging(k * DT_S, vm[k], im[k]), k * DT_S)
        if out.endurance is not None and math.isfinite(out.endurance.power_draw_w):
            endurances += 1
        forecasts += out.plan_forecast is not None
    assert forecasts > 5 and used and len(made) == endurances
    assert all(any(b is g for g in given) for b in used)
