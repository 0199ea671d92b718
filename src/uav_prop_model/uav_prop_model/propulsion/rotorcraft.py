"""The multirotor power chain: momentum theory -> per-rotor propeller -> motor -> ESC ->
battery (issue 23). The rotor equations are :mod:`.rotor_momentum`'s, the electrical tail
is the fixed-wing chain's (:mod:`.electric_tail`).

For a flight condition (for a rotorcraft ``airspeed_mps`` is the *horizontal* air-relative
speed V_h, e.g. an anemometer's or ground speed minus wind, and it may be 0; climb rate V_c):

1. rho = measured, else ISA(h). Parasite drag D = 1/2 rho (V_h^2 + V_c^2) f (drag area f,
   along the air-relative velocity); thrust vector = weight / cos(bank) up + D against the
   velocity + m dV/dt along it: total thrust T_tot, disk tilt alpha = atan(T_x / T_z).
2. per rotor T = T_tot / N on the propeller's disk A = pi D^2 / 4; velocity through the disk
   V_n = V_h sin(alpha) + V_c cos(alpha), in its plane V_p = |V_h cos(alpha) - V_c sin(alpha)|;
   v_i from Glauert's equation; shaft power P = kappa T v_i + T V_n + P_0 (1 + 4.65 mu^2)
   (T V_n is the parasite power D V plus the climb power W V_c).
3. profile power, stated reading of the figure of merit FM: at hover at the design mass,
   ISA sea level, P_hover = T v_h / FM = kappa T v_h + P_0,ref, so
   P_0,ref = T v_h (1/FM - kappa), and P_0 = P_0,ref (Omega / Omega_ref)^3 (profile power
   ~ sigma CD0/8 rho A (Omega R)^3: rho scales it too). FM: the file's ``figure_of_merit``,
   or (0) the propeller's static FM = CT^1.5 / (CP sqrt(pi/2)) at the hover rpm.
4. rpm: the propeller's rpm for T at axial inflow max(V_n, 0) (its CT(J) table, measured or
   generic); torque Q = P / Omega; the motor model at (rpm, Q); N identical ESCs and the
   battery by the shared fixed point.

The OperatingPoint is the fixed-wing chain's: ``aero`` with cl/cd NaN, drag_n = D,
thrust_required_n = T_tot, lift_n = its vertical part, thrust_power_w = N T V_n; the
``propeller``, ``motor`` and ``esc`` points are one rotor's (propeller torque/power the
momentum theory's, its efficiency T (v_i + V_n) / P: the FM in hover);
overall_efficiency = N T (v_i + V_n) / P_esc,in (ideal rotor power over battery propulsion
power). Flags as the fixed-wing chain's, and ``vortex_ring_state`` (descent where momentum
theory fails: the power is an estimate).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from . import atmosphere
from .aerodynamics import G0_MPS2, AeroPoint, FlightCondition
from .electric_tail import chain_flags, solve_electric_tail
from .powertrain import OperatingPoint
from .rotor_momentum import (DEFAULT_INDUCED_POWER_FACTOR, PROFILE_GROWTH_K,
                             hover_induced_velocity_mps, in_vortex_ring_state,
                             induced_velocity_mps)
from ..params import Param, REQUIRED

__all__ = ["RotorcraftChain", "ROTORCRAFT_PARAMS"]

ROTORCRAFT_PARAMS = {
    "mass_kg": Param(REQUIRED, "take-off mass (battery and payload included)", "kg",
                     0.05, 500.0),
    "payload_power_w": Param(0.0, "payload and avionics power from the battery", "W",
                             0.0, 5000.0),
    "rotor_count": Param(REQUIRED, "number of lifting rotors N", "-", 1, 16),
    "figure_of_merit": Param(0.0, "rotor figure of merit FM in hover; 0 = the propeller's "
                             "static CT^1.5/(CP sqrt(pi/2))", "-", 0.0, 0.85),
    "induced_power_factor": Param(DEFAULT_INDUCED_POWER_FACTOR, "kappa: induced power over "
                                  "its momentum-theory ideal", "-", 1.0, 2.0),
    "drag_area_m2": Param(REQUIRED, "equivalent flat-plate drag area f (D = 1/2 rho V^2 f)",
                          "m^2", 0.0, 10.0),
}


class RotorcraftChain:
    """N rotors (propeller + motor + ESC each) on one battery; see the module docstring."""

    hovers = True

    def __init__(self, values: dict, propeller, motor, esc, battery):
        self.mass_kg = float(values["mass_kg"])
        self.payload_power_w = float(values["payload_power_w"])
        self.rotor_count = int(values["rotor_count"])
        self.kappa = float(values["induced_power_factor"])
        self.drag_area_m2 = float(values["drag_area_m2"])
        self.propeller, self.motor, self.esc, self.battery = propeller, motor, esc, battery
        self.aircraft = None                  # no fixed-wing airframe
        self.disk_area_m2 = math.pi * propeller.diameter_m ** 2 / 4.0
        self._v_cut = battery.v_cutoff_v
        rho0 = atmosphere.RHO0_KGPM3
        t_ref = self.mass_kg * G0_MPS2 / self.rotor_count
        ref = propeller.solve_rpm_for_thrust(t_ref, 0.0, rho0)
        fm = float(values["figure_of_merit"]) or static_figure_of_merit(ref.ct, ref.cp)
        self.figure_of_merit = fm
        self.rpm_ref = ref.rpm
        p_ideal = t_ref * hover_induced_velocity_mps(t_ref, rho0, self.disk_area_m2)
        self.profile_power_ref_w = max(0.0, p_ideal * (1.0 / fm - self.kappa))

    def min_flying_airspeed_mps(self, density_kgpm3: float) -> float:
        """A rotorcraft flies at any airspeed >= 0."""
        return 0.0

    def initial_state(self, soc: float = 1.0):
        return self.battery.initial_state(soc)

    def thrust_vector(self, flight: FlightCondition, rho: float):
        """(T_tot, tilt alpha, parasite drag D, V_h, V_c): step 1 of the module docstring."""
        vh, vc = max(flight.airspeed_mps, 0.0), flight.climb_rate_mps
        v2 = vh * vh + vc * vc
        v = math.sqrt(v2)
        drag = 0.5 * rho * v2 * self.drag_area_m2
        w = self.mass_kg * G0_MPS2 / math.cos(flight.bank_angle_rad)
        along = drag + self.mass_kg * flight.accel_mps2          # against the velocity
        tx = along * vh / v if v > 0.0 else 0.0
        tz = w + (along * vc / v if v > 0.0 else 0.0)
        return math.hypot(tx, tz), math.atan2(tx, tz), drag, vh, vc

    def solve(self, flight: FlightCondition, battery_state,
              density_kgpm3: float = math.nan) -> OperatingPoint:
        rho = density_kgpm3 if math.isfinite(density_kgpm3) else \
            atmosphere.density_kgpm3(flight.altitude_m)
        t_tot, alpha, drag, vh, vc = self.thrust_vector(flight, rho)
        n = self.rotor_count
        t = t_tot / n
        v_n = vh * math.sin(alpha) + vc * math.cos(alpha)
        v_p = abs(vh * math.cos(alpha) - vc * math.sin(alpha))
        v_h = hover_induced_velocity_mps(t, rho, self.disk_area_m2)
        v_i = induced_velocity_mps(v_h, v_n, v_p)
        prop = self.propeller.solve_rpm_for_thrust(t, max(v_n, 0.0), rho)
        omega = prop.rpm * 2.0 * math.pi / 60.0
        mu = v_p / (omega * self.propeller.diameter_m / 2.0)
        p0 = self.profile_power_ref_w * (prop.rpm / self.rpm_ref) ** 3 * \
            (rho / atmosphere.RHO0_KGPM3) * (1.0 + PROFILE_GROWTH_K * mu * mu)
        p_shaft = self.kappa * t * v_i + t * v_n + p0
        ideal = t * (v_i + v_n)
        prop = self._rotor_point(prop, p_shaft, omega, rho, ideal)
        aero = AeroPoint(math.nan, math.nan, drag, t_tot, t_tot * math.cos(alpha),
                         self.mass_kg * G0_MPS2, math.atan2(vc, vh), vh, rho,
                         0.5 * rho * (vh * vh + vc * vc), n * t * v_n, False)
        flags = ["vortex_ring_state"] if in_vortex_ring_state(v_h, v_n, v_p) else []
        return self._electric(aero, prop, battery_state, n * ideal, flags)

    def _rotor_point(self, prop, p_shaft: float, omega: float, rho: float, ideal: float):
        """The propeller point with the momentum theory's torque and power."""
        q = p_shaft / omega
        n_rps = omega / (2.0 * math.pi)
        d = self.propeller.diameter_m
        cp = p_shaft / (rho * n_rps ** 3 * d ** 5)
        eff = ideal / p_shaft if p_shaft > 0.0 and ideal > 0.0 else 0.0
        return replace(prop, torque_nm=q, shaft_power_w=p_shaft, cp=cp,
                       cq=cp / (2.0 * math.pi), efficiency=eff)

    def _electric(self, aero, prop, battery_state, ideal_w: float, flags: list[str]):
        """Motor, N ESCs and the battery (the fixed-wing chain's tail and flags)."""
        mot = self.motor.operating_point(prop.rpm, prop.torque_nm)
        p_m = mot.power_in_w
        if prop.regime == "windmill" or p_m <= 0.0:
            flags.append("windmill")
        p_m = max(p_m, 0.0)
        i_m = max(mot.current_a, 0.0)
        n = self.rotor_count
        esc, i_b, v_t, limited = solve_electric_tail(
            self.esc, self.battery, battery_state, p_m, mot.voltage_v, i_m,
            self.payload_power_w, n)
        p_prop = n * esc.input_power_w
        sat = chain_flags(prop, self.esc, esc, i_m, limited, v_t, self._v_cut, flags)
        overall = ideal_w / p_prop if p_prop > 0.0 and ideal_w > 0.0 else 0.0
        return OperatingPoint(aero, prop, mot, esc, i_b, v_t, v_t * i_b, p_prop,
                              self.payload_power_w, self.battery.soc(battery_state),
                              overall, sat, tuple(flags))

    def step(self, state, flight: FlightCondition, dt_s: float):
        """Solve at the start-of-step state, hold the battery current over ``dt_s``."""
        op = self.solve(flight, state)
        new = self.battery.step_scalar(float(state[0]), float(state[1]), float(state[2]),
                                       op.battery_current_a, dt_s)
        return np.array(new), op


def static_figure_of_merit(ct: float, cp: float) -> float:
    """A propeller's static FM from its coefficients (n, D based): the ideal power
    T^1.5/sqrt(2 rho A) over CP rho n^3 D^5 = CT^1.5 / (CP sqrt(pi/2))."""
    return ct ** 1.5 / (cp * math.sqrt(math.pi / 2.0)) if cp > 0.0 and ct > 0.0 else 0.5
