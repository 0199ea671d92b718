"""The multirotor and VTOL chains and the generic components against textbook numbers
(momentum theory: Leishman 2006 ch. 2 and 5; the DC motor model; the UIUC APC 11x7 table)."""
import math

import pytest

from uav_prop_model.aircraft_file import load_aircraft
from uav_prop_model.estimation.propulsion_processor import PropulsionProcessor
from uav_prop_model.estimation.samples import FlightConditionSample
from uav_prop_model.propulsion import atmosphere
from uav_prop_model.propulsion.aerodynamics import G0_MPS2, FlightCondition
from uav_prop_model.propulsion.esc import ConstantEfficiencyEsc
from uav_prop_model.propulsion.generic_propeller import GenericPropeller
from uav_prop_model.propulsion.kv_motor import KvMotor
from uav_prop_model.propulsion.propeller import Propeller
from uav_prop_model.propulsion.rotor_momentum import (hover_induced_velocity_mps,
                                                      ideal_hover_power_w,
                                                      induced_velocity_mps)
from uav_prop_model.propulsion.vehicle import power_chain

RHO0 = atmosphere.RHO0_KGPM3


@pytest.fixture(scope="module")
def m100():
    return power_chain(load_aircraft("dji_m100"))


def test_ideal_hover_power_is_the_textbook_one():
    # T^1.5 / sqrt(2 rho A): 10 N on 0.05 m^2 at 1.225 kg/m^3 -> 90.35 W
    assert ideal_hover_power_w(10.0, 1.225, 0.05) == pytest.approx(10.0 ** 1.5 / math.sqrt(
        2 * 1.225 * 0.05), rel=1e-12)
    assert ideal_hover_power_w(10.0, 1.225, 0.05) == pytest.approx(90.35, abs=0.01)


def test_hover_shaft_power_is_ideal_over_figure_of_merit(m100):
    op = m100.solve(FlightCondition(0.0, 0.0, 0.0), m100.initial_state(1.0), RHO0)
    t = m100.mass_kg * G0_MPS2 / m100.rotor_count
    assert op.propeller.thrust_n == pytest.approx(t, rel=1e-6)
    ideal = ideal_hover_power_w(t, RHO0, m100.disk_area_m2)
    assert op.propeller.shaft_power_w == pytest.approx(ideal / m100.figure_of_merit, rel=1e-9)
    assert op.propeller.efficiency == pytest.approx(m100.figure_of_merit, rel=1e-9)
    assert 0.5 < m100.figure_of_merit < 0.8          # a plausible propeller FM


@pytest.mark.parametrize("v_n, v_p", [(0.0, 0.0), (2.0, 0.0), (0.0, 8.0), (1.0, 5.0),
                                      (-1.0, 6.0), (-15.0, 0.0)])
def test_glauert_root(v_n, v_p):
    v_h = 5.0
    v = induced_velocity_mps(v_h, v_n, v_p)
    assert v * math.sqrt(v_p ** 2 + (v_n + v) ** 2) == pytest.approx(v_h ** 2, rel=1e-9)
    if v_p == 0.0 and v_n >= 0.0:         # axial climb, closed form
        assert v == pytest.approx(-v_n / 2 + math.sqrt(v_n ** 2 / 4 + v_h ** 2), rel=1e-9)
    if v_n == -15.0:                      # windmill-brake state: the smaller root
        assert v == pytest.approx(7.5 - math.sqrt(7.5 ** 2 - 25.0), rel=1e-9)


def test_induced_falls_parasite_cubic_total_has_a_bucket(m100):
    x = m100.initial_state(0.9)
    speeds = [0.0, 3.0, 6.0, 9.0, 12.0, 15.0, 18.0]
    induced, powers = [], []
    for v in speeds:
        fc = FlightCondition(v, 0.0, 0.0)
        t_tot, alpha, drag, vh, vc = m100.thrust_vector(fc, RHO0)
        t = t_tot / m100.rotor_count
        v_i = induced_velocity_mps(hover_induced_velocity_mps(t, RHO0, m100.disk_area_m2),
                                   vh * math.sin(alpha), vh * math.cos(alpha))
        induced.append(m100.kappa * t * v_i)
        op = m100.solve(fc, x, RHO0)
        powers.append(op.battery_power_w)
        if v > 0:
            assert op.aero.drag_n * v / v ** 3 == pytest.approx(
                0.5 * RHO0 * m100.drag_area_m2, rel=1e-12)
    assert all(a > b for a, b in zip(induced, induced[1:]))
    k = powers.index(min(powers))
    assert 0 < k < len(speeds) - 1 and powers[0] > 1.05 * powers[k] < powers[-1]


def test_climb_adds_between_half_and_all_of_t_vc(m100):
    x = m100.initial_state(0.9)
    n = m100.rotor_count
    hover = n * m100.solve(FlightCondition(0.0, 0.0, 0.0), x, RHO0).propeller.shaft_power_w
    w = m100.mass_kg * G0_MPS2
    for vc in (0.5, 2.0, 5.0):
        climb = n * m100.solve(FlightCondition(0.0, vc, 0.0), x, RHO0).propeller.shaft_power_w
        assert 0.5 * w * vc < climb - hover < 1.1 * w * vc


def test_kv_motor_is_the_standard_dc_model():
    m = KvMotor(350.0, 0.15, 0.4)
    kt = 60.0 / (2 * math.pi * 350.0)
    p = m.operating_point(5000.0, 0.3)
    assert p.current_a == pytest.approx(0.4 + 0.3 / kt, rel=1e-12)
    assert p.voltage_v == pytest.approx(p.current_a * 0.15 + 5000.0 / 350.0, rel=1e-12)
    assert p.power_out_w == pytest.approx(5000.0 * 2 * math.pi / 60 * 0.3, rel=1e-12)
    assert 0.7 < p.efficiency < 1.0
    idle = m.operating_point(5000.0, 0.0)
    assert idle.current_a == 0.4 and idle.efficiency == 0.0


def test_constant_esc():
    e = ConstantEfficiencyEsc(0.95, 20.0).operating_point(22.0, 95.0, 15.0, 8.0)
    assert e.efficiency == 0.95 and e.input_power_w == pytest.approx(100.0)
    assert e.input_current_a == pytest.approx(100.0 / 22.0) and not e.saturated
    assert ConstantEfficiencyEsc(0.95, 20.0).operating_point(22.0, 95.0, 23.0, 8.0).saturated


def test_generic_propeller_against_the_measured_apc_11x7():
    """The stated accuracy of the generic BEMT propeller (generic_propeller.py docstring)."""
    gen = GenericPropeller.from_geometry(0.2794, 0.1778)
    meas = Propeller.from_yaml()
    ct_g, cp_g = gen.coefficients(0.0, 5000.0)
    ct_m, cp_m = meas.coefficients(0.0, 5000.0)
    assert ct_g == pytest.approx(ct_m, rel=0.15)
    assert cp_g == pytest.approx(cp_m, rel=0.25)

    def zero_thrust_j(p):
        j = 0.0
        while p.coefficients(j, 5000.0)[0] > 0.0:
            j += 0.005
        return j
    assert zero_thrust_j(gen) == pytest.approx(zero_thrust_j(meas), rel=0.15)
    pt = gen.solve_rpm_for_thrust(5.0, 5.0, RHO0)
    assert pt.regime == "generic_model" and not pt.rpm_extrapolated
    assert gen.evaluate(2000.0, 30.0, RHO0).j_extrapolated      # J 3.2: beyond the table


def _flight(t, v, c=0.0):
    return FlightConditionSample(t, v, c, 100.0)


def test_processor_hovers_a_multirotor_and_keeps_the_fixed_wing_floor():
    quad = PropulsionProcessor({"aircraft": "generic_quad", "use_measured_battery": False})
    out = quad.on_flight_condition(_flight(0.0, 0.0, 2.0), 0.0)
    assert out.op is not None, out.status
    assert out.op.battery_power_w > 50.0
    wing = PropulsionProcessor({"use_measured_battery": False})
    assert wing.on_flight_condition(_flight(0.0, 0.0), 0.0).op is None
    assert wing.on_flight_condition(_flight(0.1, 2.0), 0.1).op is None     # below 3 m/s
    assert wing.on_flight_condition(_flight(0.2, 14.0), 0.2).op is not None


def test_vtol_phase_by_airspeed_or_autopilot():
    ch = power_chain(load_aircraft("generic_vtol"))
    x = ch.initial_state(0.9)
    vt = ch.transition_airspeed_mps
    stall = ch.cruise.aircraft.stall_speed_mps(RHO0)
    assert vt == pytest.approx(1.3 * stall)
    slow = ch.solve(FlightCondition(0.5 * vt, 0.0, 0.0), x)
    fast = ch.solve(FlightCondition(1.2 * vt, 0.0, 0.0), x)
    assert "vtol_hover" in slow.flags and "vtol_cruise" in fast.flags
    assert slow.battery_power_w > 2.0 * fast.battery_power_w
    forced = ch.solve(FlightCondition(1.2 * vt, 0.0, 0.0), x, phase="hover")
    assert "vtol_hover" in forced.flags
    with pytest.raises(ValueError, match="phase"):
        ch.solve(FlightCondition(10.0, 0.0, 0.0), x, phase="transition")
