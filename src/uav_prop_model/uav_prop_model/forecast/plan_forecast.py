"""Forecast along the remaining plan: the powertrain and the battery circuit integrated
over the legs ahead, from the estimated battery state (ROS-free).

For each leg (:class:`~.plan.TimedLeg`) in steps of at most ``dt_s`` (legs end exactly on
their boundaries):

1. battery power P = the powertrain's battery power for the leg's airspeed and climb rate
   at the mid-step altitude (:meth:`Powertrain.solve`, which includes the configured
   payload, with the ESC at the voltage of the present SOC; :class:`.power_model.PowerModel`,
   cached on a 10 m x 0.5 % SOC grid) x ``load_scale`` + the leg's planned payload + ``bias_w`` (the
   measured-minus-model power learnt in flight, :mod:`.load_forecast`);
2. the battery current for P at the circuit state (``BatteryCircuit.current_for_power``),
   one step of the circuit's own exponential integrator (``BatteryCircuit.step_scalar``;
   :func:`~uav_prop_model.battery.kernel.step_charges_at_node`, the node voltage carried
   along) with it, the current re-evaluated at the end state and the step redone with the
   mean (predictor-corrector, as ``endurance.forward_endurance``);
3. the reserve SOC and the cut-off voltage are located inside the step by linear
   interpolation (q_b is linear in time within a step).

The circuit is the pack *as estimated*: for the adaptive filter the aged circuit at the
estimated capacity/resistance scales with its charge state, so SOC, RC voltages, capacity
and resistance all enter. After the plan's last leg, its flight condition is held in level
flight (airspeed, bank and payload; at the plan end's altitude and position: a final climb,
descent or landing does not go on for ever) until the reserve -- the endurance beyond the
plan, so ``time_to_reserve_s`` is always a time (inf only with no load) -- in steps of
``held_dt_s`` (the node's ``forecast_held_dt_s``, 30 s; also an open loiter at one
altitude, below): one flight condition, a slowly changing current, a step exact for the RC
pairs at constant current; a step that would pass the reserve or the cut-off is redone at
``dt_s``, which locates the limit as along the plan (the shared ArduCopter log: time to
reserve within 0.14 s of ~2 500 s of the 5 s steps', in a fifth of the time). The ground distance flown
(``distance_m``, ``range_m`` until the limit) uses each leg's wind-triangle ground speed
along its track, and for legs without a track (a loiter, no waypoint, the held leg after
the plan) the airspeed averaged over all tracks in ``wind``
(:func:`.wind.mean_ground_speed_mps`). Integration stops at the cut-off voltage
(the pack cannot go on), the power limit, or ``horizon_s``. An open loiter (a leg of
infinite duration, :func:`~.plan.resolve`) is flown until the reserve, where the plan then
ends (landing SOC = the reserve SOC, ``plan_remaining_s`` inf).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from ..battery.circuit import BatteryCircuit, PowerLimitError
from ..battery.kernel import step_charges_at_node
from .plan import TimedLeg
from .wind import mean_ground_speed_mps

__all__ = ["PlanForecastResult", "integrate_plan"]

NAN = math.nan
LIMIT_RESERVE, LIMIT_CUTOFF, LIMIT_POWER, LIMIT_HORIZON = (
    "reserve_soc", "cutoff_voltage", "power_limit", "horizon")


@dataclass
class PlanForecastResult:
    """Trajectory samples (from now, t = 0) and what they mean; SI units, NaN = unknown.
    The samples are what the point of no return needs (time, charge drawn, circuit state,
    altitude, position); the figures at the start, the plan end and the limit are scalars."""

    t_s: list = field(default_factory=list)
    charge_c: list = field(default_factory=list)     # charge drawn since now [C]
    energy_j: list = field(default_factory=list)     # battery energy drawn since now [J]
    altitude_m: list = field(default_factory=list)
    north_m: list = field(default_factory=list)
    east_m: list = field(default_factory=list)
    states: list = field(default_factory=list)       # circuit states (q_b, q_cp, q_cs)
    distance_m: list = field(default_factory=list)   # ground distance flown since now [m]
    start_voltage_v: float = NAN
    start_current_a: float = NAN
    plan_remaining_s: float = NAN
    landing_soc: float = NAN
    landing_voltage_v: float = NAN
    landing_charge_c: float = NAN
    reserve_reached: bool = False                    # within the plan
    cutoff_reached: bool = False                     # within the plan
    limit_leg: int = -1
    time_to_reserve_s: float = NAN                   # along the plan, then the held last leg
    limit: str = ""
    limit_current_a: float = NAN
    limit_charge_c: float = NAN
    mean_power_w: float = NAN                        # mean battery power until the limit
    range_m: float = NAN                             # ground distance flown until the limit

    def distance_at_m(self, t_s: float) -> float:
        """Ground distance [m] flown ``t_s`` from now along the trajectory (beyond its last
        sample at the last step's speed; NaN without distances)."""
        ts, d = self.t_s, self.distance_m
        if len(d) != len(ts) or len(ts) < 2 or not math.isfinite(t_s):
            return NAN
        t_s = max(t_s, 0.0)
        if t_s >= ts[-1]:
            v = (d[-1] - d[-2]) / (ts[-1] - ts[-2]) if ts[-1] > ts[-2] else 0.0
            return d[-1] + (t_s - ts[-1]) * v
        k = bisect.bisect_right(ts, t_s) - 1
        return d[k] + (d[k + 1] - d[k]) * (t_s - ts[k]) / (ts[k + 1] - ts[k])

    def energy_over_j(self, h_s: float) -> float:
        """Battery energy the forecast expects over the next ``h_s`` (beyond the last sample
        at the mean power so far; NaN without two samples)."""
        ts, e = self.t_s, self.energy_j
        if len(ts) < 2 or ts[-1] <= 0.0:
            return NAN
        if h_s >= ts[-1]:
            return e[-1] + (h_s - ts[-1]) * e[-1] / ts[-1]
        k = bisect.bisect_right(ts, h_s) - 1
        return e[k] + (e[k + 1] - e[k]) * (h_s - ts[k]) / (ts[k + 1] - ts[k])


def _steps(legs: list[TimedLeg], dt_s: float, continue_after_plan: bool, held_dt_s: list):
    """(leg, time into the leg at the step start, step length, held after the plan); a
    flight condition held until the caller stops (after the plan, an open loiter at one
    altitude) steps ``held_dt_s[0]``, which the caller may shorten as it goes."""
    for tl in legs:
        if math.isinf(tl.duration_s):  # an open loiter: steps until the caller stops
            t_in = 0.0
            while True:
                h = held_dt_s[0] if tl.climb_rate_mps == 0.0 else dt_s
                yield tl, t_in, h, False
                t_in += h
        n = max(1, math.ceil(tl.duration_s / dt_s - 1e-9)) if tl.duration_s > 0.0 else 0
        for k in range(n):
            yield tl, k * tl.duration_s / n, tl.duration_s / n, False
    if continue_after_plan and legs:
        last = legs[-1]      # level at the plan end (its altitude, its position), as flown
        end_n, end_e = last.position_m(last.duration_s)
        held = TimedLeg(last.index, math.inf, last.airspeed_mps, 0.0,
                        last.altitude_m(last.duration_s), last.payload_power_w,
                        start_north_m=end_n, start_east_m=end_e,
                        bank_angle_rad=last.bank_angle_rad)
        while True:
            yield held, 0.0, held_dt_s[0], True


def integrate_plan(legs: list[TimedLeg], circuit: BatteryCircuit, state, power,
                   reserve_soc: float, *, bias_w: float = 0.0, load_scale: float = 1.0,
                   dt_s: float = 5.0, horizon_s: float = 6 * 3600.0,
                   v_cutoff_v: float | None = None, continue_after_plan: bool = True,
                   wind: tuple[float, float] | None = None,
                   held_dt_s: float | None = None) -> PlanForecastResult:
    """Integrate the powertrain and ``circuit`` over ``legs`` from ``state`` (see module);
    ``held_dt_s``: the step of a flight condition held until the limit (after the plan, an
    open loiter at one altitude; default ``dt_s``, never below it)."""
    c = circuit
    v_cut = c.v_cutoff_v if v_cutoff_v is None else float(v_cutoff_v)
    r = PlanForecastResult()
    x = tuple(float(v) for v in state)
    q_res = float(c.initial_state(reserve_soc)[0])
    soc_of, cur_of, vt_of = c.soc, c.current_for_power_vp, c.terminal_voltage_of_node_v
    vp = c.internal_voltage_v(x)       # V_p of x, carried along with x (computed once)
    plan_s = sum(tl.duration_s for tl in legs)
    r.plan_remaining_s = plan_s
    t = q_drawn = energy = dist = 0.0
    gs_cache: dict = {}
    plan_done = not legs or plan_s <= 0.0
    if plan_done:
        r.landing_soc, r.landing_charge_c = soc_of(x), 0.0
    p_prev = i_prev = NAN
    v1 = NAN
    held_h = [max(dt_s, held_dt_s if held_dt_s is not None else dt_s)]
    for tl, t_in, h, held in _steps(legs, dt_s, continue_after_plan, held_h):
        plan_done = plan_done or held
        if plan_done and r.limit:
            break
        if t >= horizon_s:
            r.limit = r.limit or LIMIT_HORIZON
            break
        h = min(h, horizon_s - t)
        alt = tl.start_altitude_m if held else tl.altitude_m(t_in + 0.5 * h)
        p = _step_power(power, tl, alt, soc_of(x), load_scale, bias_w)
        try:
            i0 = i_prev if p == p_prev else cur_of(vp, p)
        except PowerLimitError:
            r.limit = r.limit or LIMIT_POWER
            break
        if not r.t_s:                  # the first sample: now
            _start(r, tl, t_in, held, x, p, i0, vt_of(vp, i0), plan_done, q_res, v_cut)
        if p <= 0.0 and plan_done:
            r.limit = r.limit or "no_load"
            r.time_to_reserve_s = math.inf
            break
        st, h = _step_short_at_limits(c, x, vp, i0, p, h, dt_s, q_res, v_cut, held_h)
        if st is None:
            r.limit = r.limit or LIMIT_POWER
            break
        xn, vpn, i1 = st
        p_prev, i_prev = p, i1
        v0, v1 = vt_of(vp, i0), vt_of(vpn, i1)
        dq = x[0] - xn[0]
        at_step = (t, h, tl.index, i0, i1, q_drawn, dq, energy, p, held)
        if not r.limit and xn[0] <= q_res < x[0]:
            _limit_in_step(r, LIMIT_RESERVE, (x[0] - q_res) / dq, *at_step)
        if v1 < v_cut <= v0:
            x = _cutoff_in_step(r, (v0 - v_cut) / (v0 - v1), at_step, plan_done, x, xn, soc_of,
                                v_cut)
            break
        x, vp = xn, vpn
        t += h
        q_drawn += dq
        energy += p * h
        dist += _cached_ground_speed(gs_cache, tl, held, wind) * h
        pos = (tl.start_north_m, tl.start_east_m) if held else tl.position_m(t_in + h)
        _sample(r, t, q_drawn, alt, x, energy, dist, pos)
        if r.limit and not plan_done and math.isinf(tl.duration_s):
            _land_at_loiter_end(r, reserve_soc, soc_of(x), v1)
            break
        if not held and not plan_done and abs(t - plan_s) < 1e-6:
            r.landing_soc, r.landing_voltage_v, r.landing_charge_c = soc_of(x), v1, q_drawn
            plan_done = True
            if not continue_after_plan:
                break
    _finish(r, soc_of(x) if r.t_s else NAN, v1, q_drawn, plan_s, t)
    return r


def _circuit_step(c: BatteryCircuit, x, vp: float, i0: float, p: float, h: float):
    """One predictor-corrector step of the circuit at power ``p`` (step 2 of the module
    docstring) from the state ``x`` whose node voltage is ``vp``: (end state, its node
    voltage, the current there)."""
    vp_of, cur_of = c.node_voltage_v, c.current_for_power_vp
    i1 = cur_of(vp_of(*step_charges_at_node(c, *x, vp, i0, h)), p)
    xn = step_charges_at_node(c, *x, vp, 0.5 * (i0 + i1), h)
    vpn = vp_of(*xn)
    return xn, vpn, cur_of(vpn, p)


def _circuit_step_or_none(c: BatteryCircuit, x, vp: float, i0: float, p: float, h: float):
    """:func:`_circuit_step`, or None where the pack cannot give ``p`` within the step."""
    try:
        return _circuit_step(c, x, vp, i0, p, h)
    except PowerLimitError:
        return None


def _step_short_at_limits(c: BatteryCircuit, x, vp: float, i0: float, p: float, h: float,
                          dt_s: float, q_res: float, v_cut: float, held_h: list):
    """(:func:`_circuit_step_or_none`, its length): a held step longer than ``dt_s`` that
    would pass the reserve, the cut-off or the power limit is redone at ``dt_s``, which
    locates the limit, and the held steps are ``dt_s`` from then on (``held_h``)."""
    st = _circuit_step_or_none(c, x, vp, i0, p, h)
    if h > dt_s and (st is None or st[0][0] <= q_res or
                     c.terminal_voltage_of_node_v(st[1], st[2]) < v_cut):
        held_h[0] = h = dt_s
        st = _circuit_step_or_none(c, x, vp, i0, p, h)
    return st, h


def _cutoff_in_step(r: PlanForecastResult, f: float, at_step: tuple, plan_done: bool, x, xn,
                    soc_of, v_cut: float):
    """The cut-off at fraction ``f`` of the step x -> xn (``at_step``: as
    :func:`_limit_in_step` takes it): the limit unless one came first, and within the plan
    the landing there (the pack cannot go on). Returns the state where the integration
    ends."""
    if not r.limit:
        _limit_in_step(r, LIMIT_CUTOFF, f, *at_step)
    if plan_done:
        return x
    q_drawn, dq = at_step[5], at_step[6]
    return _land_at_cutoff(r, at_step[2], x, xn, f, soc_of, v_cut, q_drawn + f * dq)


def _cached_ground_speed(cache: dict, tl: TimedLeg, held: bool, wind) -> float:
    """:func:`_ground_speed` once per leg (and once for the held leg after the plan)."""
    key = (tl.index, held)
    gs = cache.get(key)
    if gs is None:
        gs = cache[key] = _ground_speed(tl, wind)
    return gs


def _step_power(power, tl: TimedLeg, alt: float, soc: float, load_scale: float,
                bias_w: float) -> float:
    """Battery power [W] of one step (step 1 of the module docstring)."""
    p = power.battery_power_w(tl.airspeed_mps, tl.climb_rate_mps, alt, soc, tl.bank_angle_rad)
    p = p * load_scale + tl.payload_power_w + bias_w
    if not math.isfinite(p):
        raise ValueError(f"leg {tl.index}: the powertrain has no solution at "
                         f"{tl.airspeed_mps:g} m/s, climb {tl.climb_rate_mps:g} m/s, "
                         f"{alt:.0f} m")
    return p


def _sample(r: PlanForecastResult, t: float, q_drawn: float, alt: float, x, energy: float,
            dist: float, pos) -> None:
    r.t_s.append(t), r.charge_c.append(q_drawn), r.altitude_m.append(alt), r.states.append(x)
    r.energy_j.append(energy), r.distance_m.append(dist)
    r.north_m.append(pos[0]), r.east_m.append(pos[1])


def _start(r: PlanForecastResult, tl: TimedLeg, t_in: float, held: bool, x, p: float,
           i0: float, v0: float, plan_done: bool, q_res: float, v_cut: float) -> None:
    """The first sample (now), the start current and voltage, a limit reached already."""
    pos = tl.position_m(t_in) if not held else (tl.start_north_m, tl.start_east_m)
    _sample(r, 0.0, 0.0, tl.altitude_m(t_in), x, 0.0, 0.0, pos)
    r.start_current_a, r.start_voltage_v = i0, v0
    if plan_done:                      # nothing left of the plan: it lands now
        r.landing_voltage_v = r.start_voltage_v
    if x[0] <= q_res or r.start_voltage_v < v_cut:   # already at a limit
        _limit(r, LIMIT_RESERVE if x[0] <= q_res else LIMIT_CUTOFF, 0.0, tl.index, i0,
               0.0, 0.0, held)
        r.mean_power_w = p


def _land_at_cutoff(r: PlanForecastResult, leg: int, x, xn, f: float, soc_of, v_cut: float,
                    q_drawn: float):
    """The cut-off inside the plan at fraction ``f`` of the step x -> xn: the plan lands
    there. Returns the state there."""
    r.cutoff_reached = True
    if r.limit_leg < 0:
        r.limit_leg = leg
    x = tuple(a + f * (b - a) for a, b in zip(x, xn))
    r.landing_soc, r.landing_voltage_v = soc_of(x), v_cut
    r.landing_charge_c = q_drawn
    return x


def _land_at_loiter_end(r: PlanForecastResult, reserve_soc: float, soc_now: float,
                        v_now: float) -> None:
    """An open loiter ends at the reserve (or the cut-off): the plan lands there."""
    r.landing_soc = reserve_soc if r.limit == LIMIT_RESERVE else soc_now
    r.landing_voltage_v, r.landing_charge_c = v_now, r.limit_charge_c


def _finish(r: PlanForecastResult, soc_now: float, v_now: float, q_drawn: float,
            plan_s: float, t: float) -> None:
    """The landing where the integration ended before the plan did, the time of a power or
    horizon limit, the range until the limit."""
    if not math.isfinite(r.landing_soc) and r.t_s:
        r.landing_soc, r.landing_voltage_v, r.landing_charge_c = soc_now, v_now, q_drawn
    r.reserve_reached = r.limit == LIMIT_RESERVE and r.time_to_reserve_s <= plan_s + 1e-6
    if not math.isfinite(r.time_to_reserve_s) and r.limit in (LIMIT_POWER, LIMIT_HORIZON):
        r.time_to_reserve_s = t
    r.range_m = r.distance_at_m(r.time_to_reserve_s) if math.isfinite(r.time_to_reserve_s) \
        else NAN


def _ground_speed(tl: TimedLeg, wind) -> float:
    """Ground speed [m/s] on a leg: its wind-triangle speed along the track when known, else
    the horizontal airspeed averaged over all tracks in the wind (loiter, no waypoint)."""
    if math.isfinite(tl.ground_speed_mps):
        return tl.ground_speed_mps
    v_h = math.sqrt(max(tl.airspeed_mps ** 2 - tl.climb_rate_mps ** 2, 0.0))
    gs = mean_ground_speed_mps(v_h, *wind) if wind is not None else v_h
    return gs if math.isfinite(gs) else v_h


def _limit_in_step(r: PlanForecastResult, kind: str, f: float, t: float, h: float, leg: int,
                   i0: float, i1: float, q_drawn: float, dq: float, energy: float, p: float,
                   held: bool) -> None:
    """A limit at fraction ``f`` of the step from ``t`` (step 3 of the module docstring:
    linear inside the step)."""
    _limit(r, kind, t + f * h, leg, i0 + f * (i1 - i0), q_drawn + f * dq, energy + f * p * h,
           held)


def _limit(r: PlanForecastResult, kind: str, t: float, leg: int, i: float, q: float,
           e_j: float, held: bool) -> None:
    r.limit, r.time_to_reserve_s = kind, t
    r.limit_current_a, r.limit_charge_c = i, q
    r.mean_power_w = e_j / t if t > 0.0 else NAN
    if not held:
        r.limit_leg = leg
