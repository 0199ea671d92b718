"""The processors' outputs as plain values: what the nodes publish, before the messages.

:class:`FilterState` = uav_prop_msgs/EstimatorState, :class:`Endurance` =
uav_prop_msgs/EnduranceEstimate, :class:`BatteryStateEstimate` = the estimated
sensor_msgs/BatteryState, :class:`Forecast` = uav_prop_msgs/PlanForecast (a
:class:`~uav_prop_model.forecast.processor.ForecastOutput` and its stamp). Field names are
the messages' (``ros/conversions.py`` copies them one to one); NaN = not known.
The propulsion processor's output: :class:`PropulsionPrediction` (uav_prop_msgs/
PropulsionState is built from its :class:`~uav_prop_model.propulsion.powertrain.
OperatingPoint`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..forecast.processor import ForecastOutput
from ..propulsion.powertrain import OperatingPoint
from .samples import FlightConditionSample

NAN = math.nan

# EnduranceEstimate.STATUS_* (same numbers as the message; test_ros_processors checks them)
STATUS_OK, STATUS_INITIALIZING, STATUS_DEGRADED, STATUS_STALE, STATUS_INVALID = 0, 1, 2, 3, 4

__all__ = ["FilterState", "Endurance", "BatteryStateEstimate", "Forecast", "Outputs",
           "PropulsionPrediction", "STATUS_OK", "STATUS_INITIALIZING", "STATUS_DEGRADED",
           "STATUS_STALE", "STATUS_INVALID"]


@dataclass
class FilterState:
    """The filter after one battery sample (EstimatorState): charges [C], their 3x3
    covariance row-major [C^2], the measured and predicted voltage [V], innovation [V]."""

    stamp_s: float
    frame_id: str
    qb_c: float
    qcp_c: float
    qcs_c: float
    covariance: list
    capacity_ah: float
    resistance_scale: float
    measured_voltage_v: float
    predicted_voltage_v: float
    innovation_v: float
    innovation_std_v: float
    nis: float
    discharge_current_a: float
    current_source: str
    updates: int
    rejected: int


@dataclass
class Endurance:
    """SOC +/- sigma, remaining endurance [s] and range [m] with their bounds
    (EnduranceEstimate); ``status`` one of STATUS_*, ``valid`` False: do not use."""

    stamp_s: float
    frame_id: str
    soc: float = NAN
    soc_std: float = NAN
    endurance_s: float = NAN
    endurance_lower_s: float = NAN
    endurance_upper_s: float = NAN
    range_m: float = NAN
    range_lower_m: float = NAN
    range_upper_m: float = NAN
    speed_mps: float = NAN
    power_draw_w: float = NAN
    reserve_soc: float = NAN
    bound_sigma: float = NAN
    valid: bool = False
    status: int = STATUS_OK
    status_text: str = ""
    limit: str = ""
    forecast: str = ""

    STATUS_OK = STATUS_OK                    # as on the message class, for the callers
    STATUS_INITIALIZING = STATUS_INITIALIZING
    STATUS_DEGRADED = STATUS_DEGRADED
    STATUS_STALE = STATUS_STALE
    STATUS_INVALID = STATUS_INVALID


@dataclass(frozen=True)
class BatteryStateEstimate:
    """The estimated pack as a standard battery reading (sensor_msgs/BatteryState):
    measured voltage [V], the current used [A, positive discharging], SOC, capacities [Ah]."""

    stamp_s: float
    voltage_v: float
    discharge_current_a: float
    soc: float
    capacity_ah: float
    design_capacity_ah: float
    cells_series: int
    frame_id: str
    location: str = "uav_prop estimate"


@dataclass(frozen=True)
class Forecast:
    """One forecast along the plan / learnt load (PlanForecast), stamped ``stamp_s``."""

    stamp_s: float
    output: ForecastOutput = field(default_factory=ForecastOutput)


@dataclass
class Outputs:
    """What the processor gives out for one input (None = nothing)."""

    estimator_state: FilterState | None = None
    endurance: Endurance | None = None
    battery_estimate: BatteryStateEstimate | None = None
    plan_forecast: Forecast | None = None


@dataclass
class PropulsionPrediction:
    """The propulsion model's answer to one flight condition (PropulsionState): the operating
    point of every component (None: not valid, the reason in ``status``), the flight
    condition it is for, and the own battery circuit's state [C] when no measured battery
    was used (None when measured: SOC is the estimator's job)."""

    stamp_s: float
    flight: FlightConditionSample
    op: OperatingPoint | None
    status: str
    battery_state: tuple | None = None
    battery_measured: bool = False

    @property
    def valid(self) -> bool:
        return self.op is not None
