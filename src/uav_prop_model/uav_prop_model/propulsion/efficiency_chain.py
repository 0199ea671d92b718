"""The fixed-wing chain of an owner who knows one overall propulsive efficiency (issue 23).

For an aircraft file with ``airframe`` (the keys of
:data:`~.aerodynamics.AIRCRAFT_PARAMS`) and ``propulsion: {efficiency, solar_power_w}``
instead of ``propeller``/``motor``/``esc``:

1. rho = the measured density, else ISA(h)                          (atmosphere.py)
2. T V = thrust power of :meth:`Aircraft.evaluate` (drag polar, climb, m dV/dt, bank)
3. P_prop = max(T V, 0) / efficiency  (battery power for propulsion: propeller x motor x ESC
   in one number; a thrust power <= 0 draws nothing, the ESC does not regenerate: flag
   ``windmill``)
4. P_batt = P_prop + payload_power_w - solar_power_w  (:meth:`EfficiencyChain.battery_power_w`;
   ``solar_power_w``: power reaching the loads past the battery's current sensor)
5. battery current for P_batt at the state's internal voltage: the same battery step as
   :class:`.powertrain.Powertrain` (:meth:`BatteryCircuit.current_for_power_vp`); with a
   constant efficiency the terminal-voltage fixed point of the paper chain is exact after
   this one pass (nothing in 3-4 depends on V_t). Beyond the pack's largest power:
   ``battery_power_limit``, the current of the largest power.

Returns the :class:`.powertrain.OperatingPoint` of the paper chain: the propeller point's
thrust and the ESC point's input power/current are filled, the propeller/motor/ESC
efficiencies and rpm, torque, voltages are NaN (unknown: only their product, the
``overall_efficiency``, is described). :func:`~uav_prop_model.identification.fixed_wing`
fits this chain's :meth:`battery_power_w` (one home of the equation).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import atmosphere
from .aerodynamics import AIRCRAFT_PARAMS, Aircraft, FlightCondition
from .esc import EscPoint
from .motor import MotorPoint
from .powertrain import OperatingPoint, aircraft_battery, component
from .propeller import PropellerPoint
from ..aircraft_file import AircraftFile
from ..battery.chemistry import BatteryParams
from ..battery.circuit import BatteryCircuit, PowerLimitError
from ..params import REQUIRED, Param, validate_params

__all__ = ["EfficiencyChain", "PROPULSION_PARAMS"]

PROPULSION_PARAMS = {
    "efficiency": Param(REQUIRED, "battery power -> thrust power T V (propeller x motor x ESC)",
                        "-", 0.05, 1.0),
    "solar_power_w": Param(0.0, "power reaching the loads past the battery's current sensor "
                           "(solar panels)", "W", 0.0, 5000.0),
}
_NAN = math.nan
_MOTOR_UNKNOWN = MotorPoint(_NAN, _NAN, _NAN, _NAN, _NAN)


class EfficiencyChain:
    """Airframe / efficiency + payload - solar -> battery (module docstring)."""

    def __init__(self, aircraft: Aircraft, efficiency: float, battery: BatteryCircuit,
                 solar_power_w: float = 0.0):
        self.aircraft = aircraft
        self.efficiency = float(efficiency)
        self.solar_power_w = float(solar_power_w)
        self.battery = battery
        self.payload_power_w = aircraft.payload_power_w
        self._v_cut = battery.v_cutoff_v

    @classmethod
    def from_aircraft(cls, aircraft: AircraftFile,
                      battery: BatteryParams | None = None) -> "EfficiencyChain":
        """The chain of an aircraft file (identified terms applied, aircraft_file.py)."""
        prop = validate_params(aircraft.section("propulsion"), PROPULSION_PARAMS,
                               f"{aircraft.path} [propulsion]")
        return cls(component(aircraft, "airframe", Aircraft, AIRCRAFT_PARAMS),
                   prop["efficiency"], BatteryCircuit(aircraft_battery(aircraft, battery)),
                   prop["solar_power_w"])

    def with_terms(self, **terms: float) -> "EfficiencyChain":
        """A copy with airframe keys, ``efficiency`` or ``solar_power_w`` replaced."""
        eff = terms.pop("efficiency", self.efficiency)
        solar = terms.pop("solar_power_w", self.solar_power_w)
        ac = dataclasses.replace(self.aircraft, **terms) if terms else self.aircraft
        return EfficiencyChain(ac, eff, self.battery, solar)

    def min_flying_airspeed_mps(self, density_kgpm3: float) -> float:
        """Below this airspeed the aircraft is not flying: its stall speed."""
        return self.aircraft.stall_speed_mps(density_kgpm3)

    def initial_state(self, soc: float = 1.0) -> np.ndarray:
        return self.battery.initial_state(soc)

    def propulsion_power_w(self, thrust_power_w: float) -> float:
        """Step 3: battery power for propulsion [W] for a thrust power T V [W]."""
        return max(thrust_power_w, 0.0) / self.efficiency

    def battery_power_w(self, thrust_power_w: float) -> float:
        """Step 4: battery power [W] for a thrust power T V [W]."""
        return (self.propulsion_power_w(thrust_power_w) + self.payload_power_w
                - self.solar_power_w)

    def solve(self, flight: FlightCondition, battery_state,
              density_kgpm3: float = math.nan) -> OperatingPoint:
        """Operating point at ``flight`` for ``battery_state`` (module docstring)."""
        rho = density_kgpm3 if math.isfinite(density_kgpm3) else \
            atmosphere.density_kgpm3(flight.altitude_m)
        v = flight.airspeed_mps
        aero = self.aircraft.evaluate(v, flight.climb_rate_mps, rho, flight.accel_mps2,
                                      flight.bank_angle_rad)
        flags = ["windmill"] if aero.thrust_power_w <= 0.0 else []
        thrust = max(aero.thrust_required_n, 0.0)
        p_prop = self.propulsion_power_w(aero.thrust_power_w)
        p_b = self.battery_power_w(aero.thrust_power_w)
        bat = self.battery
        vp = bat.internal_voltage_v(battery_state)
        limited = False
        try:
            i_b = bat.current_for_power_vp(vp, p_b) if vp > 0.0 else _NAN
        except PowerLimitError:
            limited = True
            i_b = vp / (2.0 * bat.r_i_ohm)     # the current of the largest power
        v_t = bat.terminal_voltage_of_node_v(vp, i_b) if math.isfinite(i_b) else 1e-3
        if limited:
            flags.append("battery_power_limit")
        if aero.stall:
            flags.append("stall")
        if v_t < self._v_cut:
            flags.append("battery_below_cutoff")
        prop = PropellerPoint(_NAN, _NAN, _NAN, _NAN, _NAN, thrust, _NAN, _NAN, _NAN, False,
                              "efficiency_only")
        esc = EscPoint(_NAN, _NAN, p_prop, p_prop / v_t, _NAN, False)
        return OperatingPoint(aero, prop, _MOTOR_UNKNOWN, esc, i_b, v_t, v_t * i_b, p_prop,
                              self.payload_power_w, bat.soc(battery_state),
                              self.efficiency if thrust > 0.0 else 0.0, limited,
                              tuple(flags))

    def step(self, state, flight: FlightCondition, dt_s: float):
        """Solve at the start-of-step state, hold the battery current over ``dt_s``."""
        op = self.solve(flight, state)
        new = self.battery.step_scalar(float(state[0]), float(state[1]), float(state[2]),
                                       op.battery_current_a, dt_s)
        return np.array(new), op
