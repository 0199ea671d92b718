"""The processors' inputs as plain values: one sample per message of the live graph.

Each dataclass (slotted: one is built per message) holds what the sensor or the propulsion
model *reported*, unvalidated: the checks are the processors' (the estimator's
:func:`~uav_prop_model.estimation.input_checks.check_battery`, the propulsion model's
:mod:`~uav_prop_model.estimation.propulsion_inputs` and flight gate), so a sample built by
hand, from a CSV or from a ROS message (``ros/conversions.py``, ``ros/forecast_io.py``) is
judged alike.

Time: ``stamp_s`` is the sample's own time stamp [s], NaN when it has none (a ROS header left
at zero); the estimator then uses the receive time it is given.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..forecast.plan import Plan

NAN = math.nan

__all__ = ["BatterySample", "FlightConditionSample", "FlightSample", "PropulsionSample",
           "NavigationSample", "PlanSample", "stamp_or"]


def stamp_or(stamp_s: float, fallback_s: float) -> float:
    """``stamp_s``, or ``fallback_s`` (the receive time) when the sample has no stamp (NaN)."""
    return float(fallback_s) if math.isnan(stamp_s) else stamp_s


@dataclass(slots=True)
class BatterySample:
    """One battery reading as the power module reports it.

    ``current_a`` is in the sensor_msgs/BatteryState convention the autopilots use:
    **negative while discharging**, NaN when not measured (PX4 also sends exactly -1 A for
    "unknown"); :meth:`discharging` builds a sample from a discharge-positive current.
    """

    stamp_s: float                      # [s], NaN = none
    voltage_v: float                    # terminal voltage [V]
    current_a: float = NAN              # [A], negative discharging, NaN not measured
    present: bool = True                # False: the pack is reported absent (unplugged)
    serial_number: str = ""             # pack identity when the monitor gives one
    cell_voltages_v: tuple[float, ...] = ()   # per-cell voltages [V], empty when not given

    @classmethod
    def discharging(cls, stamp_s: float, voltage_v: float, discharge_current_a: float = NAN,
                    **kw) -> "BatterySample":
        """A sample from a discharge-positive current [A] (the model's sign)."""
        i = float(discharge_current_a)
        return cls(float(stamp_s), float(voltage_v), -i if math.isfinite(i) else NAN, **kw)


@dataclass(slots=True)
class FlightConditionSample:
    """One flight-condition input of the propulsion model (uav_prop_msgs/FlightCondition), as
    the autopilot reports it; NaN air density = ISA, NaN ground speed = not known."""

    stamp_s: float                      # [s], NaN = none
    airspeed_mps: float
    climb_rate_mps: float
    altitude_m: float
    air_density_kgpm3: float = NAN
    ground_speed_mps: float = NAN
    frame_id: str = "base_link"


@dataclass(slots=True)
class FlightSample:
    """The flight condition a propulsion prediction was made for (NaN = not known)."""

    airspeed_mps: float = NAN
    climb_rate_mps: float = NAN
    altitude_m: float = NAN
    ground_speed_mps: float = NAN


@dataclass(slots=True)
class PropulsionSample:
    """The propulsion model's prediction for one flight condition (uav_prop_msgs/
    PropulsionState): the battery current [A, positive discharging] and power [W] it predicts
    and the flight condition; ``valid`` False with the reason in ``status``."""

    stamp_s: float
    valid: bool
    predicted_discharge_current_a: float = NAN
    predicted_battery_power_w: float = NAN
    flight: FlightSample = field(default_factory=FlightSample)
    status: str = ""


@dataclass(slots=True)
class NavigationSample:
    """Position, home and wind from the autopilot (uav_prop_msgs/NavigationState)."""

    stamp_s: float
    latitude_deg: float = NAN
    longitude_deg: float = NAN
    altitude_m: float = NAN
    home_latitude_deg: float = NAN
    home_longitude_deg: float = NAN
    wind_north_mps: float = NAN
    wind_east_mps: float = NAN
    wind_std_mps: float = NAN
    mission_current_item: int = -1


@dataclass(slots=True)
class PlanSample:
    """A mission plan (uav_prop_msgs/MissionPlan): the legs with their waypoints as latitude/
    longitude (``north_m``/``east_m`` are filled from the home by the forecast), the active
    leg and the time already flown on it [s] (NaN = 0)."""

    stamp_s: float
    plan: Plan
    active_leg: int = 0
    active_leg_elapsed_s: float = NAN
