"""The estimator's side of the forecast: its parameters and :class:`PlanForecastHook`.

:class:`PlanForecastHook` is what ``EstimatorProcessor`` calls -- the plan and navigation
samples in (:class:`~.samples.PlanSample`, :class:`~.samples.NavigationSample`; leg waypoints
latitude/longitude -> north/east metres from home, local flat earth,
:func:`~uav_prop_model.forecast.wind.distance_m`), the power samples in, every
``forecast_period_s`` one forecast out (:class:`~.results.Forecast`) and the endurance
record told which forecast it now carries. The messages are converted in
``ros/forecast_io.py``.

Home: the navigation's home position when it gives one, else the parameters
``home_latitude_deg``/``home_longitude_deg`` (the mission player's). Without any home, legs
keep no waypoint (they are then flown by length/duration, no way home).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from ..forecast.plan import Plan, PlanDefaults
from ..forecast.battery_estimate import BatteryEstimate
from ..forecast.processor import ForecastOutput, ForecastProcessor
from ..forecast.settings import ForecastSettings
from ..forecast.uncertainty import PACK_PRIOR_PARAMS, z_of
from ..forecast.wind import EARTH_RADIUS_M, distance_m
from ..params import Param, Settings, params_of
from .results import Endurance, Forecast
from .samples import NavigationSample, PlanSample, stamp_or

NAN = math.nan

FORECAST_PARAMS: dict[str, Param] = {
    "forecast_period_s": Param(1.0, "PlanForecast period (sim time); the endurance message "
                               "uses the latest forecast in between", "s", 0.05, 3600.0),
    **params_of(ForecastSettings),
    **params_of(PlanDefaults),
    "home_latitude_deg": Param(NAN, "home when the navigation gives none", "deg", -90.0, 90.0,
                               allow_nan=True),
    "home_longitude_deg": Param(NAN, "home when the navigation gives none", "deg", -180.0,
                                180.0, allow_nan=True),
    "resistance_rel_std": PACK_PRIOR_PARAMS["resistance_rel_std"],
}


def local_from_latlon(home: tuple[float, float], lat: float, lon: float) -> tuple[float, float]:
    if not all(map(math.isfinite, (*home, lat, lon))):
        return NAN, NAN
    return distance_m(home[0], home[1], lat, lon)


def latlon_from_local(home: tuple[float, float], north_m: float, east_m: float
                      ) -> tuple[float, float]:
    if not all(map(math.isfinite, (*home, north_m, east_m))):
        return NAN, NAN
    lat = home[0] + math.degrees(north_m / EARTH_RADIUS_M)
    lon = home[1] + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(
        0.5 * (home[0] + lat)))))
    return lat, lon


def plan_with_home(plan: Plan, home: tuple[float, float]) -> Plan:
    """``plan`` with each leg's end waypoint (latitude/longitude) as north/east metres from
    ``home`` (NaN where either is unknown)."""
    return replace(plan, legs=tuple(
        replace(leg, north_m=n, east_m=e) for leg in plan.legs
        for n, e in (local_from_latlon(home, leg.latitude_deg, leg.longitude_deg),)))


class PlanForecastHook:
    """ForecastProcessor fed from the estimator's inputs (see the module docstring)."""

    def __init__(self, p: Settings):
        self.p = p
        self.settings = ForecastSettings(
            **{name: getattr(p, name) for name in params_of(ForecastSettings)},
            defaults=PlanDefaults(**{name: getattr(p, name) for name in params_of(PlanDefaults)}))
        self.proc: ForecastProcessor | None = None
        self._plan_in: PlanSample | None = None
        self._plan_t = NAN
        self._home = (p.home_latitude_deg, p.home_longitude_deg)
        self._nav_home = (NAN, NAN)
        self._climb = NAN
        self._t_last = -math.inf
        self.last: ForecastOutput | None = None
        self.last_t = NAN

    def _processor(self, powertrain) -> ForecastProcessor | None:
        if powertrain is None:
            return None
        if self.proc is None or self.proc.powertrain is not powertrain:
            old = self.proc
            self.proc = ForecastProcessor(powertrain, self.settings)
            if old is not None:        # same flight, other pack configuration: keep learning
                self.proc.load = old.load
            self._apply_plan()
        return self.proc

    def reset(self) -> None:
        if self.proc is not None:
            self.proc.reset()
        self.last, self.last_t, self._t_last = None, NAN, -math.inf

    # ---- inputs ----------------------------------------------------------------------------
    def home(self) -> tuple[float, float]:
        return self._nav_home if all(map(math.isfinite, self._nav_home)) else self._home

    def on_plan(self, sample: PlanSample, t_s: float) -> None:
        self._plan_in, self._plan_t = sample, stamp_or(sample.stamp_s, t_s)
        self._apply_plan()

    def _apply_plan(self) -> None:
        if self.proc is None or self._plan_in is None:
            return
        sample = self._plan_in
        plan = plan_with_home(sample.plan, self.home()) if sample.plan.legs else sample.plan
        el = sample.active_leg_elapsed_s
        self.proc.set_plan(plan, int(sample.active_leg), el if math.isfinite(el) else 0.0,
                           self._plan_t)

    def on_navigation(self, sample: NavigationSample, t_s: float) -> None:
        home = (sample.home_latitude_deg, sample.home_longitude_deg)
        if all(map(math.isfinite, home)) and home != self._nav_home:
            self._nav_home = home
            self._apply_plan()           # waypoints relative to the new home
        if self.proc is None:
            return
        n, e = local_from_latlon(self.home(), sample.latitude_deg, sample.longitude_deg)
        self.proc.set_navigation(stamp_or(sample.stamp_s, t_s), n, e, sample.altitude_m,
                                 sample.wind_north_mps, sample.wind_east_mps, sample.wind_std_mps,
                                 int(sample.mission_current_item))

    def on_flight(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float) -> None:
        self._climb = climb_rate_mps
        if self.proc is not None:
            self.proc.set_flight(airspeed_mps, altitude_m)

    def on_power(self, t_s: float, measured_w: float, model_w: float) -> None:
        if self.proc is not None:
            self.proc.on_power(t_s, measured_w, model_w, self._climb)

    # ---- output ----------------------------------------------------------------------------
    def step(self, t_s: float, powertrain, battery: Callable[[], BatteryEstimate | None],
             reserve_soc: float, present_power_w: float, end: Endurance | None
             ) -> Forecast | None:
        """Every forecast_period_s: a new forecast (returned) of the pack ``battery()`` gives
        (None: not valid; asked only then); always: ``end`` (the endurance record being built)
        told which forecast it carries and, for plan / learnt load, its endurance and bounds
        from the latest forecast (aged to t_s). A forced endurance output (rejected sample,
        staleness) does not force a forecast, so its rate stays bounded under bad input."""
        fp = self._processor(powertrain)
        out = None
        if t_s < self._t_last:           # time went back: start the period over
            self._t_last = -math.inf
        if t_s - self._t_last >= self.p.forecast_period_s - 1e-9:
            self._t_last = t_s
            bat = battery() if fp is not None else None
            if fp is not None and bat is not None:
                self.last = fp.forecast(t_s, bat, reserve_soc, present_power_w)
                self.last_t = t_s
                out = Forecast(t_s, self.last)
            else:                        # said, at the same rate, not silent
                why = "no powertrain model (aircraft configuration missing)" if fp is None \
                    else "battery estimate not valid"
                out = Forecast(t_s, ForecastOutput(status_text=why))
        if end is not None:
            self._fill_endurance(end, t_s)
        return out

    def _fill_endurance(self, end: Endurance, t_s: float) -> None:
        o = self.last
        if o is None or not o.valid or not end.valid or \
                not math.isfinite(self.last_t) or t_s - self.last_t > \
                2.0 * self.p.forecast_period_s:
            end.forecast = "present_power"
            return
        if o.forecast == "present_power":
            # the node's own endurance; the range at the forecast's ground speed (the
            # present airspeed averaged over all tracks in the wind: the direction ahead is
            # unknown), not endurance x the present ground speed (a headwind leg would be
            # assumed for the rest of the flight)
            end.forecast = "present_power"
            v = o.range_m / o.time_to_reserve_s if o.time_to_reserve_s > 0.0 else NAN
            if math.isfinite(v):
                for key, t_key in (("range_m", "endurance_s"),
                                   ("range_lower_m", "endurance_lower_s"),
                                   ("range_upper_m", "endurance_upper_s")):
                    setattr(end, key, getattr(end, t_key) * v)
            return
        age = max(0.0, t_s - self.last_t)
        end.forecast = o.forecast
        end.endurance_s = max(0.0, o.time_to_reserve_s - age)
        end.endurance_lower_s = max(0.0, o.time_to_reserve_lower_s - age)
        end.endurance_upper_s = max(0.0, o.time_to_reserve_upper_s - age)
        if math.isfinite(o.power_w):
            end.power_draw_w = o.power_w
        end.limit = o.limit if o.limit in ("reserve_soc", "cutoff_voltage") else end.limit
        # range from the forecast (plan legs / learnt load with the wind triangle), aged
        # like the times; not endurance x present ground speed
        for key, t_key in (("range_m", "time_to_reserve_s"),
                           ("range_lower_m", "time_to_reserve_lower_s"),
                           ("range_upper_m", "time_to_reserve_upper_s")):
            rng, t_f = getattr(o, key), getattr(o, t_key)
            if math.isfinite(rng):
                setattr(end, key, rng * max(0.0, t_f - age) / t_f if t_f > 0.0 else 0.0)
        end.bound_sigma = z_of(o.bound_coverage)
