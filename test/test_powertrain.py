"""Combined operating point: consistency of the chain, fixed point, saturation, speed."""
import math

import numpy as np
import pytest

from uav_prop_model.propulsion import atmosphere
from uav_prop_model.propulsion.aerodynamics import FlightCondition
from uav_prop_model.propulsion.powertrain import Powertrain


@pytest.fixture(scope="module")
def pt():
    return Powertrain.from_config()


CASES = [FlightCondition(14.0, 0.0, 304.8), FlightCondition(14.0, 2.0, 50.0),
         FlightCondition(14.0, -0.5, 200.0), FlightCondition(22.0, 0.0, 304.8)]


@pytest.mark.parametrize("fc", CASES)
@pytest.mark.parametrize("soc", [1.0, 0.5, 0.25])
def test_chain_consistency(pt, fc, soc):
    x = pt.initial_state(soc)
    op = pt.solve(fc, x)
    assert not op.saturated
    rho = atmosphere.density_kgpm3(fc.altitude_m)
    # propeller thrust == thrust required
    assert op.propeller.thrust_n == pytest.approx(op.aero.thrust_required_n, rel=1e-7)
    assert op.aero.density_kgpm3 == pytest.approx(rho)
    # motor driven at the propeller's speed and torque
    assert op.motor.power_out_w == pytest.approx(op.propeller.shaft_power_w, rel=1e-9)
    # ESC: P_in = P_motor / eta, at the terminal voltage
    assert op.esc.input_power_w == pytest.approx(op.motor.power_in_w / op.esc.efficiency)
    # battery: P_batt = P_esc_in + payload 20 W, V_t I = P_batt, V_t = V_t(x, I)
    assert op.battery_power_w == pytest.approx(op.esc.input_power_w + 20.0, rel=1e-9)
    assert op.battery_voltage_v * op.battery_current_a == pytest.approx(op.battery_power_w,
                                                                      rel=1e-9)
    assert op.battery_voltage_v == pytest.approx(
        pt.battery.terminal_voltage_v(x, op.battery_current_a), abs=1e-5)
    # overall = T V / P_esc_in = product of component efficiencies
    assert op.overall_efficiency == pytest.approx(
        op.propeller.thrust_n * fc.airspeed_mps / op.propulsion_power_w)
    assert op.overall_efficiency == pytest.approx(
        op.propeller.efficiency * op.motor.efficiency * op.esc.efficiency, rel=1e-6)
    assert op.soc == pytest.approx(soc)


def test_cruise_numbers(pt):
    op = pt.solve(CASES[0], pt.initial_state(0.8))
    assert 5000 < op.propeller.rpm < 5200
    assert 0.69 < op.propeller.efficiency < 0.72
    assert 0.80 < op.motor.efficiency < 0.82
    assert 0.82 < op.esc.efficiency < 0.85
    assert 65.0 < op.battery_power_w < 80.0


def test_lower_voltage_draws_more_current(pt):
    a = pt.solve(CASES[0], pt.initial_state(1.0))
    b = pt.solve(CASES[0], pt.initial_state(0.2))
    assert b.battery_voltage_v < a.battery_voltage_v
    assert b.esc.efficiency < a.esc.efficiency
    assert b.battery_current_a > a.battery_current_a


def test_unreachable_point_is_saturated(pt):
    op = pt.solve(FlightCondition(40.0, 10.0, 100.0), pt.initial_state(1.0))
    assert op.saturated
    assert "propeller_saturated" in op.flags
    assert op.propeller.thrust_n < op.aero.thrust_required_n
    assert op.propeller.rpm == pytest.approx(pt.propeller.rpm_max)
    assert all(math.isfinite(v) for v in (op.battery_current_a, op.battery_voltage_v,
                                          op.overall_efficiency))


def test_steep_descent_windmills_not_saturated(pt):
    op = pt.solve(FlightCondition(14.0, -3.0, 200.0), pt.initial_state(0.9))
    assert op.aero.thrust_required_n < 0
    assert "windmill" in op.flags and not op.saturated
    assert op.propulsion_power_w >= 0.0
    assert op.battery_power_w >= 20.0 - 1e-9


def test_step_integrates_battery(pt):
    x = pt.initial_state(0.9)
    fc = CASES[0]
    x1, op = pt.step(x, fc, 10.0)
    assert isinstance(x1, np.ndarray) and x1.shape == (3,)
    dsoc = pt.battery.soc(x) - pt.battery.soc(x1)
    assert dsoc == pytest.approx(op.battery_current_a * 10.0 / pt.battery.params.c_max_c,
                                 rel=1e-3)
    assert np.array_equal(x, pt.initial_state(0.9))   # input not modified
