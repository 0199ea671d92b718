"""All forecasts behind one call (ROS-free): what the estimator node and the bench use.

:class:`ForecastProcessor` holds the plan (and the progress along it), the navigation state
(position from home, altitude, wind) and the load learnt in flight. :meth:`forecast` takes
the estimated battery (:class:`BatteryEstimate`) and gives a :class:`ForecastOutput`: the
fields of ``uav_prop_msgs/PlanForecast`` plus the endurance the node publishes and which
forecast it came from:

* ``plan``: a plan is known -> the powertrain and the circuit integrated over the remaining
  legs (:mod:`.plan_forecast`), with the measured-minus-model bias added;
* ``learnt_load``: no plan, at least ``load_learn_s`` of flight -> constant-power discharge
  at the learnt load (:mod:`.load_forecast`, ``no_plan_forecast``, chosen on the bench);
* ``present_power``: neither -> the caller's present power (the node's filtered
  level-flight power) + bias.

Range = the ground distance flown along the forecast until the reserve (the plan's legs
with the wind triangle; without a plan, the present airspeed averaged over all tracks in the
wind: the direction ahead is unknown), not endurance x present ground speed.
Bounds of nominal coverage ``forecast_coverage`` (:mod:`.uncertainty`), the way home and the
point of no return (:mod:`.way_home`) at the best-range airspeed with the wind, and the best
speeds (:mod:`.best_speeds`). Settings: :class:`~.settings.ForecastSettings`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from . import uncertainty as unc
from .battery_estimate import BatteryEstimate
from .best_speeds import best_speeds
from .constant_power import ConstantPower, constant_power_result
from .load_forecast import LoadLearner, RealisedError
from .plan import Plan, PlanProgress, TimedLeg, resolve
from .plan_forecast import LIMIT_HORIZON, LIMIT_RESERVE, PlanForecastResult, integrate_plan
from .power_model import PowerModel
from .settings import ForecastSettings
from .way_home import point_of_no_return_bounds
from .wind import bearing_rad, mean_ground_speed_mps

__all__ = ["ForecastOutput", "ForecastProcessor"]

NAN = math.nan


@dataclass
class ForecastOutput:
    valid: bool = False
    status_text: str = ""
    forecast: str = ""                   # plan | learnt_load | present_power
    plan_name: str = ""
    active_leg: int = -1
    bound_coverage: float = NAN
    plan_remaining_s: float = NAN
    landing_soc: float = NAN
    landing_soc_lower: float = NAN
    landing_soc_upper: float = NAN
    landing_voltage_v: float = NAN
    reserve_reached: bool = False        # within the plan, at the time-to-reserve lower bound
    cutoff_reached: bool = False
    limit_leg: int = -1
    time_to_reserve_s: float = NAN
    time_to_reserve_lower_s: float = NAN
    time_to_reserve_upper_s: float = NAN
    home_distance_m: float = NAN
    return_airspeed_mps: float = NAN
    return_time_s: float = NAN
    return_energy_j: float = NAN
    point_of_no_return_s: float = NAN
    point_of_no_return_lower_s: float = NAN
    point_of_no_return_upper_s: float = NAN
    best_endurance_airspeed_mps: float = NAN
    best_endurance_s: float = NAN
    best_range_airspeed_mps: float = NAN
    best_range_m: float = NAN
    # what the endurance message uses
    range_m: float = NAN                 # ground distance until the reserve (forecast's)
    range_lower_m: float = NAN           # ... at the lower / upper time bound
    range_upper_m: float = NAN
    power_w: float = NAN                 # mean battery power of the forecast until the limit
    limit: str = ""
    time_to_reserve_sigma_s: float = NAN
    point_of_no_return_sigma_s: float = NAN
    load_rel_sigma: float = NAN
    bias_w: float = NAN
    trajectory: PlanForecastResult | None = None
    sources: unc.Sources | None = None   # the bounds' uncertainty sources (diagnostics)
    usable_c: float = NAN                # charge above the reserve the bounds used [C]


class ForecastProcessor:
    def __init__(self, powertrain, settings: ForecastSettings | None = None):
        self.s = settings or ForecastSettings()
        self.powertrain = powertrain
        # a hover leg (airspeed 0) is flown at 0 m/s by a vehicle that hovers
        self.defaults = replace(self.s.defaults, hovers=bool(getattr(powertrain, "hovers",
                                                                     False)))
        self.power = PowerModel(powertrain) if powertrain is not None else None
        self.load = LoadLearner(self.s.window_s, self.s.load_bias_tau_s,
                                min_rel_sigma=self.s.min_load_rel_sigma)
        self.progress = PlanProgress()
        self.plan_note = ""
        self.nav = None            # (t, north, east, altitude, wind_n, wind_e, wind_std, item)
        self.altitude_m = NAN
        self.airspeed_mps = NAN
        self._soc = 0.5            # the last forecast's SOC (the climb power's ESC voltage)
        self._best = None          # (t, key, BestSpeeds): recomputed every best_speeds_period_s
        # each forecast's accuracy, measured in flight (load sigma of its bounds)
        self.realised = {k: RealisedError() for k in ("plan", "learnt_load", "present_power")}

    # ---- inputs --------------------------------------------------------------------------------
    def set_plan(self, plan: Plan | None, active_leg: int, elapsed_s: float, t_s: float) -> str:
        """New plan (None/no legs: clear; a plan without legs says why in its name, e.g.
        ``autopilot LOITER``: the autopilot is not flying its mission). Returns '' or why it
        was refused."""
        if plan is None or not plan.legs:
            self.progress.clear()
            self.plan_note = "" if plan is None else (
                f"no plan flown ({plan.name})" if plan.name else "plan cleared")
            return ""
        try:
            self.progress.set_plan(plan, active_leg, elapsed_s, t_s, self._altitude(plan),
                                   self._position(), self._wind(), self.defaults)
        except ValueError as exc:
            self.plan_note = f"plan refused: {exc}"
            return self.plan_note
        self.plan_note = ""
        return ""

    def set_navigation(self, t_s: float, north_m: float, east_m: float, altitude_m: float,
                       wind_north_mps: float, wind_east_mps: float, wind_std_mps: float = NAN,
                       mission_item: int = -1) -> None:
        self.nav = (t_s, north_m, east_m, altitude_m, wind_north_mps, wind_east_mps,
                    wind_std_mps, mission_item)
        if math.isfinite(altitude_m):
            self.altitude_m = altitude_m

    def set_flight(self, airspeed_mps: float, altitude_m: float) -> None:
        if math.isfinite(altitude_m):
            self.altitude_m = altitude_m
        if math.isfinite(airspeed_mps):
            self.airspeed_mps = airspeed_mps

    def on_power(self, t_s: float, measured_w: float, model_w: float,
                 climb_rate_mps: float = NAN) -> None:
        """A battery sample; the load learns its level-flight equivalent: the climb power at
        the last flight condition (:meth:`.PowerModel.climb_power_w`) taken out."""
        climb_w = NAN
        if self.power is not None and math.isfinite(climb_rate_mps) and climb_rate_mps != 0.0 \
                and math.isfinite(self.airspeed_mps) and math.isfinite(self.altitude_m):
            climb_w = self.power.climb_power_w(self.airspeed_mps, climb_rate_mps,
                                               self.altitude_m, self._soc)
        self.load.update(t_s, measured_w, model_w, climb_rate_mps, climb_w)

    def reset(self) -> None:
        self.load.reset()
        for r in self.realised.values():
            r.reset()

    # ---- helpers -------------------------------------------------------------------------------
    def _altitude(self, plan: Plan | None = None) -> float:
        if math.isfinite(self.altitude_m):
            return self.altitude_m
        return plan.start_altitude_m if plan is not None else 0.0

    def _position(self) -> tuple[float, float]:
        return (self.nav[1], self.nav[2]) if self.nav else (NAN, NAN)

    def _wind(self) -> tuple[float, float]:
        if self.nav and math.isfinite(self.nav[4]) and math.isfinite(self.nav[5]):
            return self.nav[4], self.nav[5]
        return 0.0, 0.0

    def _wind_std(self) -> float:
        if self.nav and math.isfinite(self.nav[6]):
            return self.nav[6]
        return self.s.wind_std_mps

    # ---- the forecast --------------------------------------------------------------------------
    def forecast(self, t_s: float, bat: BatteryEstimate, reserve_soc: float,
                 present_power_w: float = NAN) -> ForecastOutput:
        out = ForecastOutput(bound_coverage=self.s.forecast_coverage)
        if math.isfinite(bat.soc):
            self._soc = bat.soc
        try:
            self._forecast(out, t_s, bat, reserve_soc, present_power_w)
        except (ValueError, ArithmeticError) as exc:
            out.valid = False
            out.status_text = f"forecast failed: {exc}"
        return out

    def _forecast(self, out: ForecastOutput, t_s: float, bat: BatteryEstimate,
                  reserve_soc: float, present_power_w: float) -> None:
        notes = [self.plan_note] if self.plan_note else []
        bias = self.load.bias_w
        out.bias_w = bias
        energy = self.load.energy_j
        for r in self.realised.values():
            r.update(t_s, energy)
        plan = self.progress.plan
        pos, wind = self._position(), self._wind()
        h = self._altitude(plan)
        if plan is not None and reserve_soc is not None and math.isfinite(plan.reserve_soc):
            reserve_soc = plan.reserve_soc
        if plan is not None and self.power is not None:
            traj, pm, load_rel = self._along_plan(out, t_s, bat, reserve_soc, h, pos, wind)
        else:
            traj, pm, load_rel = self._without_plan(out, bat, reserve_soc, present_power_w, h,
                                                    pos, wind)
        out.trajectory = traj
        track = self.realised[out.forecast]
        measured = track.sigma(traj.time_to_reserve_s)
        if math.isfinite(measured):      # the flight has shown how good this forecast is:
            # it widens the prior (the spread of the load seen so far), never narrows it --
            # its few overlapping samples (every 30 s over 300-1200 s: a long horizon's are
            # about one independent error) may not yet have met a phase the flight shows
            load_rel = max(self.s.min_load_rel_sigma, load_rel, measured)
        track.offer(t_s, energy, traj.energy_over_j)
        out.load_rel_sigma = load_rel
        src = self._bounds(out, traj, bat, reserve_soc, load_rel)
        self._way_home(t_s, out, traj, bat, pm, reserve_soc, src, pos, wind, h, bias
                       if out.forecast == "plan" else 0.0)
        if out.limit == LIMIT_HORIZON:      # e.g. idling on the pad: a time, not an estimate
            notes.append(f"reserve not reached within the {self.s.horizon_s:.0f} s horizon at "
                         f"{out.power_w:.0f} W (time bounds unknown)")
        out.valid = math.isfinite(out.time_to_reserve_s)
        out.status_text = "; ".join(notes) if notes else "ok"

    def _along_plan(self, out: ForecastOutput, t_s: float, bat: BatteryEstimate,
                    reserve_soc: float, h: float, pos, wind):
        """The plan's remaining legs integrated (:func:`.plan_forecast.integrate_plan`) with
        the learnt bias: (trajectory, power model, load relative sigma)."""
        s, plan, bias = self.s, self.progress.plan, self.load.bias_w
        item = self.nav[7] if self.nav else -1
        leg, el = self.progress.at(t_s, item)
        legs = resolve(plan, leg, el, h, pos, wind, self.defaults)
        traj = integrate_plan(legs, bat.circuit, bat.state, self.power, reserve_soc,
                              bias_w=bias, dt_s=s.forecast_dt_s, horizon_s=s.horizon_s,
                              wind=wind, held_dt_s=s.forecast_held_dt_s)
        out.forecast, out.plan_name, out.active_leg = "plan", plan.name, leg
        out.plan_remaining_s = traj.plan_remaining_s
        bsig = self.load.bias_sigma_w()
        p_mean = traj.mean_power_w if math.isfinite(traj.mean_power_w) else NAN
        load_rel = s.min_load_rel_sigma
        if math.isfinite(bsig) and p_mean > 0.0:
            load_rel = max(load_rel, bsig / p_mean)
        return traj, self.power, load_rel

    def _without_plan(self, out: ForecastOutput, bat: BatteryEstimate, reserve_soc: float,
                      present_power_w: float, h: float, pos, wind):
        """Constant power: the learnt load (``no_plan_forecast``) once ``load_learn_s`` are
        flown, else the present power + bias: (trajectory, power model, load relative
        sigma)."""
        s, bias = self.s, self.load.bias_w
        name = s.no_plan_forecast
        p = NAN
        if self.load.flight_time_s >= s.load_learn_s:
            p = self.load.forecast(name)
            if name == "level":
                p += bias if math.isfinite(bias) else 0.0
            out.forecast = "learnt_load"
        if not math.isfinite(p):
            p = present_power_w + (bias if math.isfinite(bias) else 0.0)
            out.forecast = "present_power"
        if not math.isfinite(p):
            raise ValueError("no battery power known")
        pm = ConstantPower(p)
        va = self.airspeed_mps if math.isfinite(self.airspeed_mps) \
            else s.defaults.cruise_airspeed_mps
        if all(map(math.isfinite, pos)):     # a trajectory for the point of no return
            legs = [TimedLeg(-1, 0.0, va, 0.0, h, 0.0)]
            traj = integrate_plan(legs, bat.circuit, bat.state, pm, reserve_soc,
                                  dt_s=max(s.forecast_dt_s, 10.0), horizon_s=s.horizon_s,
                                  wind=wind, held_dt_s=s.forecast_held_dt_s)
        else:                                # the node's fast constant-power path
            traj = constant_power_result(bat.circuit, bat.state, p, reserve_soc, s.horizon_s,
                                         mean_ground_speed_mps(va, *wind))
        load_rel = self.load.relative_sigma(name) if out.forecast == "learnt_load" else 0.5
        return traj, pm, load_rel

    def _bounds(self, out: ForecastOutput, traj: PlanForecastResult, bat: BatteryEstimate,
                reserve_soc: float, load_rel: float) -> unc.Sources:
        """Time to reserve, range and (along the plan) landing SOC with their bounds of
        nominal coverage (:mod:`.uncertainty`); returns the uncertainty sources."""
        s, c = self.s, bat.circuit
        cmax = c.params.c_max_c
        src = unc.Sources(bat.soc_sigma * cmax, bat.capacity_rel_std, bat.resistance_rel_std,
                          load_rel, c.dc_resistance_ohm(bat.soc), traj.start_voltage_v,
                          traj.start_current_a, s.forecast_dt_s, bat.soc_capacity_corr,
                          bat.soc_resistance_corr, bat.capacity_resistance_corr)
        q_res = float(c.initial_state(reserve_soc)[0])
        usable = bat.state[0] - q_res
        out.sources, out.usable_c = src, usable
        out.time_to_reserve_s = traj.time_to_reserve_s
        out.limit = traj.limit
        out.power_w = traj.mean_power_w
        sig_t = unc.time_sigma_s(src, usable, traj.limit_charge_c, traj.limit_current_a)
        out.time_to_reserve_sigma_s = sig_t
        out.time_to_reserve_lower_s, out.time_to_reserve_upper_s = unc.time_interval(
            traj.time_to_reserve_s, sig_t, s.forecast_coverage)
        out.range_m = traj.range_m
        out.range_lower_m = traj.distance_at_m(out.time_to_reserve_lower_s)
        out.range_upper_m = traj.distance_at_m(out.time_to_reserve_upper_s)
        if out.forecast == "plan":
            out.landing_soc = traj.landing_soc
            out.landing_voltage_v = traj.landing_voltage_v
            sig_l = unc.landing_soc_sigma(src, traj.landing_charge_c, cmax)
            out.landing_soc_lower, out.landing_soc_upper = unc.interval(
                traj.landing_soc, sig_l, s.forecast_coverage)
            # "reserve not reached within the plan" only when the lower bound says so
            out.reserve_reached = traj.reserve_reached or (
                traj.limit == LIMIT_RESERVE
                and out.time_to_reserve_lower_s <= traj.plan_remaining_s)
            out.cutoff_reached = traj.cutoff_reached
            out.limit_leg = traj.limit_leg
        return src

    def _way_home(self, t_s, out, traj, bat, pm, reserve_soc, src, pos, wind, h, bias) -> None:
        if self.power is None:
            return
        track_home = bearing_rad(-pos[0], -pos[1]) if all(map(math.isfinite, pos)) and \
            math.hypot(*pos) > 1.0 else NAN
        key = (round(h / 20.0), round(bat.soc, 2), None if not math.isfinite(track_home)
               else round(track_home, 1), wind)
        cached = self._best
        if cached is not None and cached[1] == key and \
                t_s - cached[0] < self.s.best_speeds_period_s:
            bs = cached[2]
        else:
            bs = best_speeds(self.power, h, bat.soc, bat.circuit, bat.state, reserve_soc,
                             track_home, wind, self.load.bias_w if
                             math.isfinite(self.load.bias_w) else 0.0)
            self._best = (t_s, key, bs)
        out.best_endurance_airspeed_mps = bs.best_endurance_airspeed_mps
        out.best_endurance_s = bs.best_endurance_s
        out.best_range_airspeed_mps = bs.best_range_airspeed_mps
        out.best_range_m = bs.best_range_m
        if not (all(map(math.isfinite, pos)) or any(math.isfinite(v) for v in traj.north_m)):
            return
        va = bs.best_range_airspeed_mps
        if not math.isfinite(va):
            return
        out.return_airspeed_mps = va
        stride = max(1, int(round(10.0 / max(self.s.forecast_dt_s, 1e-3))))
        pnr = point_of_no_return_bounds(traj, bat.circuit, self.power, reserve_soc, va, src,
                                        wind, self._wind_std(), pos, bias, stride,
                                        self.s.forecast_coverage)
        here = pnr.here
        out.home_distance_m = here.distance_m
        out.return_time_s = here.time_s
        out.return_energy_j = here.energy_j
        out.point_of_no_return_s = pnr.t_s
        out.point_of_no_return_sigma_s = pnr.sigma_s
        out.point_of_no_return_lower_s = pnr.lower_s
        out.point_of_no_return_upper_s = pnr.upper_s
