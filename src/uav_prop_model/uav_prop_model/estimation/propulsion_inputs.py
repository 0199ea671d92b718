"""The propulsion model's input checks, ROS-free: the domain the model accepts and the
measured battery it lets the ESC see.

* :func:`flight_from_values` -- airspeed/climb rate/altitude (and the optional air density,
  ground speed) inside the model's domain (not physics: airspeed > 0, |climb| < airspeed,
  ISA troposphere) -> the model's FlightCondition, or why not; the airspeed range, climb
  rate and altitude plausibility of the sensor values is
  :class:`~uav_prop_model.estimation.input_checks.FlightGate`'s alone (``min_airspeed_mps`` /
  ``max_airspeed_mps``, at most 150 m/s), so each limit has one home.
* :func:`battery_reading` -- a battery sample (ROS sign) in the model's sign, its voltage
  checked against a wide range (the propulsion model only needs the ESC input voltage).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .input_checks import Limits, check_battery, finite
from ..propulsion.aerodynamics import FlightCondition as ModelFlight
from ..propulsion.atmosphere import H_MAX_M, H_MIN_M
from .samples import BatterySample

__all__ = ["FlightInput", "flight_from_values", "BatteryReading", "battery_reading"]

NAN = math.nan


@dataclass(frozen=True)
class FlightInput:
    """A validated flight-condition input: the model's FlightCondition, or why it is invalid."""

    flight: ModelFlight | None
    ground_speed_mps: float
    air_density_kgpm3: float
    reason: str = ""

    @property
    def valid(self) -> bool:
        return self.flight is not None


def flight_from_values(airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
                       air_density_kgpm3: float = NAN,
                       ground_speed_mps: float = NAN, hovers: bool = False) -> FlightInput:
    """Validate raw values (domain checks only) and build the model FlightCondition.
    ``hovers`` (a multirotor or VTOL): airspeed >= 0, the climb rate apart from it."""
    v, c, h = float(airspeed_mps), float(climb_rate_mps), float(altitude_m)
    rho, gs = float(air_density_kgpm3), float(ground_speed_mps)
    why = []
    if not finite(v, c, h):
        why.append("non-finite airspeed/climb rate/altitude")
    else:
        if hovers:
            if v < 0.0:
                why.append(f"airspeed {v:g} m/s not >= 0")
        elif v <= 0.0:
            why.append(f"airspeed {v:g} m/s not > 0")
        elif abs(c) >= v:
            why.append(f"|climb rate| {abs(c):g} m/s >= airspeed {v:g} m/s")
        if not H_MIN_M <= h <= H_MAX_M:
            why.append(f"altitude {h:g} m outside ISA troposphere [{H_MIN_M:g}, {H_MAX_M:g}]")
    if not math.isnan(rho) and not (math.isfinite(rho) and rho > 0.0):
        why.append(f"air density {rho!r} kg/m^3 not > 0")
    if not math.isnan(gs) and not (math.isfinite(gs) and gs >= 0.0):
        gs = NAN  # unusable ground speed: range falls back to airspeed (not an error)
    if why:
        return FlightInput(None, gs, rho, "; ".join(why))
    return FlightInput(ModelFlight(v, c, h), gs, rho)


@dataclass(frozen=True)
class BatteryReading:
    """A battery sample in the model's convention (NaN = not measured)."""

    voltage_v: float
    discharge_current_a: float     # positive discharging, NaN if not measured
    reason: str = ""               # non-empty: voltage unusable

    @property
    def voltage_valid(self) -> bool:
        return not self.reason

    @property
    def current_valid(self) -> bool:
        return math.isfinite(self.discharge_current_a)


def wide_limits(min_voltage_v: float = 0.5, max_voltage_v: float = 100.0,
                max_abs_current_a: float = 1000.0) -> Limits:
    """The propulsion model's wide window as :class:`input_checks.Limits` (one "cell" spanning
    [``min_voltage_v``, ``max_voltage_v``]: this node does not check the cell count, the
    estimator does)."""
    return Limits(cells_series=1, min_cell_voltage_v=min_voltage_v,
                  max_cell_voltage_v=max_voltage_v, max_abs_current_a=max_abs_current_a)


WIDE_LIMITS = wide_limits()


def battery_reading(sample: BatterySample, limits: Limits = WIDE_LIMITS) -> BatteryReading:
    """Validate a battery sample with the estimator's rules (:func:`input_checks.check_battery`:
    the 0 V and -1 A sentinels, non-finite values, |I| beyond the limit) over ``limits``
    (default :data:`WIDE_LIMITS`; build others once with :func:`wide_limits`)."""
    chk = check_battery(sample.voltage_v, sample.current_a, limits)
    return BatteryReading(chk.voltage_v, chk.discharge_current_a, chk.voltage_reason)
