"""Issue 11: a pack configured from its nameplate, cell count detected, ground/water, density.

Each test fails on the code before the fix (no pack_* parameters: a 6S pack was rejected
sample by sample; the propulsion model published 'valid' power at 0 m/s on the water; the
measured density was ignored)."""
import math

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.battery.chemistry import LIION_OCV_PER_CELL, BatteryParams
from uav_prop_model.battery.pack import (PackError, PackNameplate, cells_mismatch, detect_cells,
                                         pack_params)
from uav_prop_model.ros import conversions as cv
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor


@pytest.mark.parametrize("volts,cells", [(12.6, 3), (11.1, 3), (13.2, 4), (16.8, 4),
                                         (25.8, 6), (22.2, 6), (50.4, 12)])
def test_detect_cells_from_rest_voltage(volts, cells):
    assert detect_cells(volts) == cells


def test_detect_and_mismatch_messages_name_voltage_and_candidates():
    with pytest.raises(PackError, match=r"1\.00 V fits no cell count"):
        detect_cells(1.0)
    why = cells_mismatch(16.4, 3)
    assert "16.40 V" in why and "5.47 V/cell" in why and "4S" in why and "3S" in why
    assert cells_mismatch(12.3, 3) == ""


def test_nameplate_scales_the_paper_pack():
    base = BatteryParams.from_yaml()
    p = pack_params(base, PackNameplate(6, 4.5))
    c, c0 = BatteryCircuit(p), BatteryCircuit(base)
    # usable capacity = the nameplate's (not the characterised pack's 11 % surplus x 4.5/6.6)
    assert p.cells_series == 6 and p.c_max_c == pytest.approx(4.5 * 3600.0)
    assert p.q_max_c / p.c_max_c == pytest.approx(base.q_max_c / base.c_max_c)
    x, x0 = c.initial_state(0.5), c0.initial_state(0.5)
    assert c.open_circuit_voltage_v(x) == pytest.approx(2 * c0.open_circuit_voltage_v(x0))
    r = pack_params(base, PackNameplate(4, 5.0, "lipo", 0.06))
    cr = BatteryCircuit(r)
    assert r.r_i_ohm + r.r_s_ohm + cr.polarization_resistance_ohm(0.5) == pytest.approx(0.06)


def test_nameplate_capacity_is_the_usable_capacity_and_keeps_the_ocv_curve():
    base = BatteryParams.from_yaml()                     # 3S, 6.6 Ah nameplate, 7.33 Ah usable
    assert pack_params(base, PackNameplate()) is base    # no nameplate: the file as characterised
    p = pack_params(base, PackNameplate(3, 6.6))         # the file's own nameplate
    assert p.c_max_c == pytest.approx(6.6 * 3600.0) and p.r_i_ohm == base.r_i_ohm
    c, c0 = BatteryCircuit(p), BatteryCircuit(base)
    for soc in (0.1, 0.5, 0.9, 1.0):
        assert c.ocv_at_soc_v(soc) == pytest.approx(c0.ocv_at_soc_v(soc), abs=1e-9)
    # 1 Ah drawn moves SOC by 1/6.6, as the nameplate's coulomb count does
    x = c.step(c.initial_state(1.0), 1.0, 3600.0)
    assert c.soc(x) == pytest.approx(1.0 - 1.0 / 6.6, abs=2e-3)


def test_liion_ocv_curve_follows_its_table():
    p = pack_params(BatteryParams.from_yaml(), PackNameplate(4, 3.0, "liion"))
    c = BatteryCircuit(p)
    for soc in (0.2, 0.5, 0.8, 1.0):
        want = np.interp(soc, np.linspace(0, 1, 11), LIION_OCV_PER_CELL) * 4
        assert c.ocv_at_soc_v(soc) == pytest.approx(want, abs=0.03 * 4)


def _battery_stream(est, volts, amps, t0=0.0, n=50):
    """Feed n samples at 5 Hz; the last published EnduranceEstimate."""
    last = None
    for k in range(n):
        out = est.on_battery(cv.make_battery_state(t0 + 0.2 * k, volts, amps), t0 + 0.2 * k)
        last = out.endurance or last
    return last


def test_estimator_detects_6s_and_runs_on_the_nameplate():
    est = EstimatorMsgProcessor({"pack_capacity_ah": 4.5})   # pack_cells_series 0 = detect
    out = _battery_stream(est, 24.2, 0.1)
    assert est.core.filter.params.cells_series == 6 and "6S" in est.core.filter.pack_message
    assert est.core.capacity_ah == pytest.approx(4.5, rel=0.02)
    assert 0.7 < out.soc < 0.95 and est.core.samples == 50 and est.core.bad_samples == 0


def test_estimator_configured_3s_says_a_6s_stream_is_misconfigured():
    est = EstimatorMsgProcessor({"pack_cells_series": 3})
    out = _battery_stream(est, 24.2, 0.1)
    assert not out.valid
    text = out.status_text + " ".join(
        d.message + str(d.values) for d in est.core.diagnostics(10.0))
    assert "3S" in text and "6S" in text


def test_propulsion_model_not_used_on_ground_or_water():
    pp = PropulsionMsgProcessor()
    still = pp.on_flight_condition(cv.make_flight_condition(1.0, 4.0, 0.0, 0.0), 1.0)
    assert not still.valid and "ground/water" in still.status
    flying = pp.on_flight_condition(cv.make_flight_condition(1.1, 14.0, 0.0, 0.0), 1.1)
    assert flying.valid


def test_measured_density_is_used():
    pp = PropulsionMsgProcessor()
    isa = pp.on_flight_condition(cv.make_flight_condition(1.0, 14.0, 0.0, 0.0), 1.0)
    thin = pp.on_flight_condition(cv.make_flight_condition(1.05, 14.0, 0.0, 0.0,
                                                           air_density_kgpm3=1.0), 1.05)
    assert thin.valid and thin.aero.air_density_kgpm3 == pytest.approx(1.0)
    assert not math.isclose(thin.predicted_battery_power_w, isa.predicted_battery_power_w,
                            rel_tol=1e-3)
    bad = pp.on_flight_condition(cv.make_flight_condition(1.1, 14.0, 0.0, 0.0,
                                                          air_density_kgpm3=5.0), 1.1)
    assert "implausible_isa_used" in bad.status


@pytest.mark.parametrize("rate_hz", [1.0, 5.0, 50.0])
def test_inputs_at_1_to_50_hz_need_no_period_parameters(rate_hz):
    """Defaults (battery_period_s 0.1 s): no STALE, no 'gap' between the samples of a 1 Hz
    stream, and a stream that stops is STALE after 2 of its own periods."""
    est = EstimatorMsgProcessor({"pack_cells_series": 3})
    dt, last, t = 1.0 / rate_hz, None, 0.0
    for k in range(int(60 * rate_hz)):
        t = k * dt
        out = est.on_battery(cv.make_battery_state(t, 12.0 - 0.001 * t, 8.0), t)
        last = out.endurance or last
    assert last.valid and last.status != last.STATUS_STALE, last.status_text
    assert "gap" not in last.status_text
    period = max(dt, 0.1)     # the configured battery_period_s stays the shortest period
    batt_in = est.core.inputs.batt_in
    assert batt_in.is_stale(t + 2.5 * period) and not batt_in.is_stale(t + 1.5 * period)


def test_initialised_under_load_from_the_load_compensated_voltage_with_matching_sigma():
    """A first sample under 20 A on a pack of 2x the configured resistance: the SOC is
    read off V + I R (not the sagging V) and its sigma covers what the unknown resistance does."""
    from uav_prop_model.filters.fixed import EstimatorConfig
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    base = pack_params(BatteryParams.from_yaml(), PackNameplate(6, 4.5))
    truth = BatteryCircuit(base.aged(1.0, 2.0))
    x = truth.initial_state(0.6)
    for _ in range(300):                      # 30 s at 20 A: the RC pairs charged
        x = truth.step(x, 20.0, 0.1)
    soc_true, v = truth.soc(x), truth.terminal_voltage_v(x, 20.0)
    # a tight configured SOC prior: what covers the sag error is the load term of the sigma
    ekf = AdaptiveBatteryEKF(BatteryCircuit(base), EstimatorConfig(initial_soc_sigma=0.005))
    ekf.initialize(v, 20.0)
    naive = BatteryCircuit(base).soc_from_rest_voltage(v)
    assert abs(ekf.soc - soc_true) < abs(naive - soc_true)
    assert abs(ekf.soc - soc_true) <= 2.0 * ekf.soc_sigma
    assert abs(naive - soc_true) > 2.0 * 0.02          # the sag alone would be far off


def test_battery_only_has_no_stale_model_noise():
    """A multirotor / no airspeed: no flight condition ever. The estimator runs on V x I and
    neither the status text nor the diagnostics complain about the missing model."""
    est = EstimatorMsgProcessor({"pack_cells_series": 6, "pack_capacity_ah": 4.5})
    # on the ground first (initialised from the rest voltage), then 20 s of hover: started
    # under a steady load with no step the SOC sigma stays above max_valid_soc_std (k_r and
    # k_s unknown, so the loaded voltage is worth ~0.05 SOC), which is not what this checks
    _battery_stream(est, 24.0, 0.2, n=25)
    last = _battery_stream(est, 23.5, 15.0, t0=5.0, n=100)
    assert last.valid and "model" not in last.status_text and last.power_draw_w > 300
    diag = {d.name: d for d in est.core.diagnostics(20.0)}
    assert diag["propulsion input"].level == 0 and "battery-only" in diag["propulsion input"].message
