"""Combined propulsion operating point: aircraft -> propeller -> motor -> ESC -> battery.

Chain (Gong & Verstraete 2015, Fig. 7), for a flight condition (airspeed V, climb rate,
altitude h, optional dV/dt and bank) and a battery state x:

1. rho = ISA density(h)                                       (atmosphere.py)
2. T_req = D + W sin(gamma) + m dV/dt, gamma = asin(climb/V)  (aerodynamics.py, eq. 1)
3. propeller rpm n with T(n) = CT rho n^2 D^4 = T_req;  Q = CQ rho n^2 D^5   (eqs. 12-13)
4. motor Vm = v1 n + v2 Q + v3, Im = i1 n + i2 Q + i3, P_m = Vm Im (eqs. 6-10; Q in N*cm)
5. ESC at the battery terminal voltage V_t:
       eta_esc = [V_t - Ri,ESC Im - PTF (1 - P_m/(V_t I_max))] / V_t  (eq. 11, see esc.py)
       P_esc,in = P_m / eta_esc
6. battery current I = (P_esc,in + P_payload) / V_t with V_t = V_p(x) - I R_i: a small fixed
   point, because eta_esc depends on V_t (electric_tail.py, shared with the other chains).

overall_efficiency = T V / P_esc,in (thrust power over battery power for propulsion, the
payload's 20 W excluded) = eta_prop * eta_motor * eta_esc.

Saturation: the returned point is what the chain *would* need; ``saturated`` is True and the
reason is in ``flags`` when the propeller cannot give T_req within its rpm range
(``propeller_saturated``; thrust/power are then those at rpm_max), when the ESC cannot apply
the motor voltage (``esc_voltage_limit``, Vm > max_duty V_t) or current
(``esc_current_limit``), or when the battery cannot deliver the power at all
(``battery_power_limit``; current then set to the maximum-power current V_p/(2 R_i)).
Informational flags (not saturation): ``windmill`` (propeller at idle rpm giving more thrust
than needed, or motor power <= 0: the ESC is assumed not to regenerate, P_esc,in >= 0),
``prop_rpm_extrapolated``, ``prop_j_extrapolated``, ``stall``, ``battery_below_cutoff``.

Performance: pure-float hot path; ``python -m uav_prop_model.propulsion.powertrain`` prints
the median microseconds per :meth:`Powertrain.solve` and :meth:`Powertrain.step`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import atmosphere
from .aerodynamics import AIRCRAFT_PARAMS, AeroPoint, Aircraft, FlightCondition
from ..aircraft_file import AircraftFile
from ..params import validate_params
from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from ..config import config_dir as _default_config_dir
from .electric_tail import chain_flags, solve_electric_tail
from .components import esc_from_section, motor_from_section, propeller_from_section
from .esc import Esc, EscPoint
from .motor import MotorFit, MotorPoint
from .propeller import Propeller, PropellerPoint



@dataclass(frozen=True)
class OperatingPoint:
    aero: AeroPoint
    propeller: PropellerPoint
    motor: MotorPoint
    esc: EscPoint
    battery_current_a: float        # positive discharging
    battery_voltage_v: float        # terminal voltage = ESC input voltage
    battery_power_w: float          # V_t * I = P_esc,in + payload
    propulsion_power_w: float       # P_esc,in (battery power for propulsion)
    payload_power_w: float
    soc: float                      # state of charge of the battery state used
    overall_efficiency: float       # T V / P_esc,in
    saturated: bool
    flags: tuple[str, ...]


def component(aircraft: AircraftFile, name: str, kind, specs, build=None):
    """One component of an aircraft file: a section that is only ``file:`` (and no identified
    term replaces one of its keys) read as that component's YAML file, as
    :meth:`Powertrain.from_config` reads it; else its keys (identified terms applied) given
    to ``build(values, source)`` (:mod:`.components`: a Kv motor, a generic propeller, a
    constant-efficiency ESC) or checked against ``specs``."""
    f = aircraft.section_file(name)
    if f is not None and set(aircraft.data[name]) == {"file"} and \
            not aircraft.identified_values(name):
        return kind.from_yaml(f)
    values = aircraft.section(name)
    src = f"{aircraft.path} [{name}]"
    if build is not None:
        return build(values, src)
    return kind(**validate_params(values, specs, src))


def aircraft_battery(aircraft: AircraftFile, battery: BatteryParams | None) -> BatteryParams:
    """``battery`` if given, else the aircraft file's battery file (default battery.yaml)."""
    if battery is not None:
        return battery
    bf = aircraft.battery_file()
    return BatteryParams.from_yaml(bf) if bf else BatteryParams.from_yaml()


class Powertrain:
    """Aircraft + propeller + motor + ESC + battery, solved together for one flight condition."""

    def __init__(self, aircraft: Aircraft, propeller: Propeller, motor: MotorFit, esc: Esc,
                 battery: BatteryCircuit):
        self.aircraft = aircraft
        self.propeller = propeller
        self.motor = motor
        self.esc = esc
        self.battery = battery
        self.payload_power_w = aircraft.payload_power_w
        self._v_cut = battery.v_cutoff_v

    @classmethod
    def from_config(cls, config_dir: str | Path | None = None,
                    battery: BatteryParams | None = None) -> "Powertrain":
        """Build every component from aircraft/propeller/motor/esc/battery.yaml in config_dir;
        ``battery`` (e.g. the nameplate's pack, :mod:`uav_prop_model.battery.pack`) replaces
        battery.yaml's pack."""
        d = Path(config_dir) if config_dir is not None else _default_config_dir()
        return cls(Aircraft.from_yaml(d / "aircraft.yaml"),
                   Propeller.from_yaml(d / "propeller.yaml"),
                   MotorFit.from_yaml(d / "motor.yaml"),
                   Esc.from_yaml(d / "esc.yaml"),
                   BatteryCircuit(battery if battery is not None
                                  else BatteryParams.from_yaml(d / "battery.yaml")))

    @classmethod
    def from_aircraft(cls, aircraft: AircraftFile,
                      battery: BatteryParams | None = None) -> "Powertrain":
        """The fixed-wing chain of an aircraft file: its ``airframe``, ``propeller``,
        ``motor`` and ``esc`` sections (a section's ``file:`` is read as that component's
        YAML file, exactly as :meth:`from_config` reads it; inline keys are read by
        :mod:`.components`: a Kv motor, a generic propeller, a constant-efficiency ESC);
        ``battery`` replaces the aircraft's battery file."""
        return cls(component(aircraft, "airframe", Aircraft, AIRCRAFT_PARAMS),
                   component(aircraft, "propeller", Propeller, None, propeller_from_section),
                   component(aircraft, "motor", MotorFit, None, motor_from_section),
                   component(aircraft, "esc", Esc, None, esc_from_section),
                   BatteryCircuit(aircraft_battery(aircraft, battery)))

    def min_flying_airspeed_mps(self, density_kgpm3: float) -> float:
        """Below this airspeed the aircraft is not flying: its stall speed."""
        return self.aircraft.stall_speed_mps(density_kgpm3)

    def initial_state(self, soc: float = 1.0) -> np.ndarray:
        return self.battery.initial_state(soc)

    # ---------------------------------------------------------------------------- solve
    def solve(self, flight: FlightCondition, battery_state,
              density_kgpm3: float = math.nan) -> OperatingPoint:
        """Operating point of the whole chain at ``flight`` for battery state ``battery_state``;
        air density the measured ``density_kgpm3`` if given (finite), else ISA at altitude."""
        rho = density_kgpm3 if math.isfinite(density_kgpm3) else \
            atmosphere.density_kgpm3(flight.altitude_m)
        v = flight.airspeed_mps
        aero = self.aircraft.evaluate(v, flight.climb_rate_mps, rho, flight.accel_mps2,
                                      flight.bank_angle_rad)
        prop = self.propeller.solve_rpm_for_thrust(aero.thrust_required_n, v, rho)
        mot = self.motor.operating_point(prop.rpm, prop.torque_nm)
        flags: list[str] = []
        p_m = mot.power_in_w
        if prop.regime == "windmill" or p_m <= 0.0:
            flags.append("windmill")
        if p_m < 0.0:
            p_m = 0.0
        i_m = mot.current_a if mot.current_a > 0.0 else 0.0

        bat = self.battery
        esc_model = self.esc
        payload = self.payload_power_w
        tail = solve_electric_tail(esc_model, bat, battery_state, p_m, mot.voltage_v, i_m,
                                   payload)
        esc, i_b, v_t, power_limited = tail
        p_prop = esc.input_power_w
        thrust_power = prop.thrust_n * v
        overall = thrust_power / p_prop if (p_prop > 0.0 and thrust_power > 0.0) else 0.0

        sat = chain_flags(prop, esc_model, esc, i_m, power_limited, v_t, self._v_cut, flags,
                          aero.stall)
        return OperatingPoint(aero, prop, mot, esc, i_b, v_t, v_t * i_b, p_prop, payload,
                              bat.soc(battery_state), overall, sat, tuple(flags))

    # ----------------------------------------------------------------------------- step
    def step(self, state, flight: FlightCondition, dt_s: float):
        """Solve at the start-of-step state, hold the battery current over ``dt_s``.

        Returns ``(new_state, operating_point)``; ``state`` is the battery state
        [qb_c, qcp_c, qcs_c] (numpy array), not modified in place.
        """
        op = self.solve(flight, state)
        new = self.battery.step_scalar(float(state[0]), float(state[1]), float(state[2]),
                                       op.battery_current_a, dt_s)
        return np.array(new), op


def _benchmark() -> None:  # pragma: no cover - exercised by hand / CI log
    import timeit

    pt = Powertrain.from_config()
    x = pt.initial_state(0.8)
    cases = {
        "cruise 14 m/s @ 305 m": FlightCondition(14.0, 0.0, 304.8),
        "climb 14 m/s, 2 m/s @ 60 m": FlightCondition(14.0, 2.0, 60.0),
        "descent 14 m/s, -0.5 m/s": FlightCondition(14.0, -0.5, 200.0),
        "dash 22 m/s @ 305 m": FlightCondition(22.0, 0.0, 304.8),
    }
    number, repeat = 2000, 7
    for name, fc in cases.items():
        op = pt.solve(fc, x)
        t = sorted(timeit.repeat(lambda: pt.solve(fc, x), number=number, repeat=repeat))
        s = sorted(timeit.repeat(lambda: pt.step(x, fc, 1.0), number=number, repeat=repeat))
        print(f"{name:28s} rpm {op.propeller.rpm:6.0f} T {op.propeller.thrust_n:5.2f} N "
              f"P_batt {op.battery_power_w:6.1f} W eta_all {op.overall_efficiency:.3f} | "
              f"solve median {t[repeat // 2] / number * 1e6:6.1f} us, "
              f"step median {s[repeat // 2] / number * 1e6:6.1f} us")


if __name__ == "__main__":  # pragma: no cover
    _benchmark()
