"""The forecast's messages <-> the estimator's plain samples and records (thin; no DDS here).

* :func:`plan_sample` / :func:`plan_to_msg`: ``uav_prop_msgs/MissionPlan`` <->
  :class:`~uav_prop_model.estimation.samples.PlanSample` /
  :class:`~uav_prop_model.forecast.plan.Plan` (leg waypoints as latitude/longitude; the
  estimator puts them in north/east metres from its home,
  :func:`~uav_prop_model.estimation.forecast_hook.plan_with_home`);
  :func:`plan_from_msg` = both steps for a given home;
* :func:`navigation_sample`: ``uav_prop_msgs/NavigationState`` ->
  :class:`~uav_prop_model.estimation.samples.NavigationSample`;
* :func:`forecast_to_msg`: :class:`~uav_prop_model.forecast.processor.ForecastOutput` ->
  ``uav_prop_msgs/PlanForecast``.

The forecast logic (:class:`~uav_prop_model.estimation.forecast_hook.PlanForecastHook`, its
parameters) is ROS-free, in ``estimation/forecast_hook.py``.
"""
from __future__ import annotations

import math

from std_msgs.msg import Header
from uav_prop_msgs.msg import MissionLeg, MissionPlan, NavigationState, PlanForecast

from ..estimation.forecast_hook import latlon_from_local, local_from_latlon, plan_with_home
from ..estimation.samples import NavigationSample, PlanSample
from ..forecast.plan import Leg, Plan
from . import conversions as cv

__all__ = ["plan_sample", "plan_from_msg", "plan_to_msg", "navigation_sample",
           "forecast_to_msg", "latlon_from_local", "local_from_latlon"]

NAN = math.nan


def plan_sample(msg: MissionPlan) -> PlanSample:
    """The plan as sent: legs with their latitude/longitude waypoints (north/east NaN until
    the estimator knows its home), a NaN payload power read as none (0 W)."""
    legs = tuple(Leg(int(m.kind), m.airspeed_mps, m.target_altitude_m, m.climb_rate_mps,
                     m.length_m, m.duration_s, m.wind_north_mps, m.wind_east_mps,
                     m.payload_power_w if math.isfinite(m.payload_power_w) else 0.0,
                     m.latitude_deg, m.longitude_deg, int(m.autopilot_item_index),
                     turn_radius_m=m.turn_radius_m)
                 for m in msg.legs)
    return PlanSample(cv.stamp_s_or_nan(msg), Plan(msg.name, legs, msg.reserve_soc),
                      int(msg.active_leg), msg.active_leg_elapsed_s)


def plan_from_msg(msg: MissionPlan, home: tuple[float, float]) -> Plan:
    """The plan of ``msg`` with its waypoints in north/east metres from ``home``."""
    return plan_with_home(plan_sample(msg).plan, home)


def navigation_sample(msg: NavigationState) -> NavigationSample:
    return NavigationSample(cv.stamp_s_or_nan(msg), msg.latitude_deg, msg.longitude_deg,
                            msg.altitude_m, msg.home_latitude_deg, msg.home_longitude_deg,
                            msg.wind_north_mps, msg.wind_east_mps, msg.wind_std_mps,
                            int(msg.mission_current_item))


def plan_to_msg(plan: Plan, t_s: float, active_leg: int, elapsed_s: float,
                home: tuple[float, float] = (NAN, NAN), frame_id: str = "map") -> MissionPlan:
    m = MissionPlan(header=Header(stamp=cv.s_to_stamp(t_s), frame_id=frame_id), name=plan.name)
    for leg in plan.legs:
        lat, lon = leg.latitude_deg, leg.longitude_deg
        if not math.isfinite(lat):
            lat, lon = latlon_from_local(home, leg.north_m, leg.east_m)
        m.legs.append(MissionLeg(
            kind=leg.kind, airspeed_mps=leg.airspeed_mps, target_altitude_m=leg.target_altitude_m,
            climb_rate_mps=leg.climb_rate_mps, length_m=leg.length_m, duration_s=leg.duration_s,
            wind_north_mps=leg.wind_north_mps, wind_east_mps=leg.wind_east_mps,
            payload_power_w=leg.payload_power_w, latitude_deg=lat, longitude_deg=lon,
            autopilot_item_index=leg.autopilot_item_index, turn_radius_m=leg.turn_radius_m))
    m.active_leg = int(active_leg)
    m.active_leg_elapsed_s = float(elapsed_s)
    m.reserve_soc = plan.reserve_soc
    return m


_FIELDS = ("plan_remaining_s", "landing_soc", "landing_soc_lower", "landing_soc_upper",
           "landing_voltage_v", "time_to_reserve_s", "time_to_reserve_lower_s",
           "time_to_reserve_upper_s", "home_distance_m", "return_airspeed_mps", "return_time_s",
           "return_energy_j", "point_of_no_return_s", "point_of_no_return_lower_s",
           "point_of_no_return_upper_s", "best_endurance_airspeed_mps", "best_endurance_s",
           "best_range_airspeed_mps", "best_range_m", "bound_coverage")


def forecast_to_msg(o, t_s: float, frame_id: str = "battery") -> PlanForecast:
    m = cv.nan_fill(PlanForecast())
    m.header = Header(stamp=cv.s_to_stamp(t_s), frame_id=frame_id)
    m.valid = bool(o.valid)
    m.status_text = o.status_text or ("ok" if o.valid else "")
    m.plan_name = o.plan_name if o.forecast == "plan" else ""
    m.active_leg = int(o.active_leg)
    m.reserve_reached, m.cutoff_reached = bool(o.reserve_reached), bool(o.cutoff_reached)
    m.limit_leg = int(o.limit_leg)
    for k in _FIELDS:
        setattr(m, k, float(getattr(o, k)))
    return m


