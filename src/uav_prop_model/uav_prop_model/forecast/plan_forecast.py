"""Forecast along the remaining plan: the powertrain and the battery circuit integrated
over the legs ahead, from the estimated battery state (ROS-free).

For each leg (:class:`~.plan.TimedLeg`) in steps of at most ``dt_s`` (legs end exactly on
their boundaries):

1. battery power P = the powertrain's battery power for the leg's airspeed and climb rate
   at the mid-step altitude (:meth:`Powertrain.solve`, which includes the configured
   payload, with the ESC at the voltage of the present SOC; :class:`PowerModel`, cached on
   a 10 m x 0.5 % SOC grid) x ``load_scale`` + the leg's planned payload + ``bias_w`` (the
   measured-minus-model power learnt in flight, :mod:`.load_forecast`);
2. the battery current for P at the circuit state (``BatteryCircuit.current_for_power``),
   one step of the circuit's own exponential integrator (``BatteryCircuit.step_scalar``)
   with it, the current re-evaluated at the end state and the step redone with the mean
   (predictor-corrector, as ``endurance.forward_endurance``);
3. the reserve SOC and the cut-off voltage are located inside the step by linear
   interpolation (q_b is linear in time within a step).

The circuit is the pack *as estimated*: for the adaptive filter the aged circuit at the
estimated capacity/resistance scales with its charge state, so SOC, RC voltages, capacity
and resistance all enter. After the plan's last leg, the last leg's flight condition is held
(altitude frozen at the plan end) until the reserve -- the endurance beyond the plan, so
``time_to_reserve_s`` is always a time (inf only with no load). Integration stops at the
cut-off voltage (the pack cannot go on), the power limit, or ``horizon_s``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..aerodynamics import FlightCondition
from ..battery import BatteryCircuit, PowerLimitError
from .plan import TimedLeg

__all__ = ["PowerModel", "PlanForecastResult", "integrate_plan"]

NAN = math.nan
LIMIT_RESERVE, LIMIT_CUTOFF, LIMIT_POWER, LIMIT_HORIZON = (
    "reserve_soc", "cutoff_voltage", "power_limit", "horizon")


class PowerModel:
    """Battery power [W] of a flight condition from the powertrain, cached.

    The powertrain's battery state enters only through the ESC's input voltage, so the solve
    is made at a rested nominal pack of the (bucketed) SOC; the cache key is (airspeed,
    climb rate, altitude / ``altitude_step_m``, SOC / ``soc_step``).
    """

    def __init__(self, powertrain, altitude_step_m: float = 10.0, soc_step: float = 0.005,
                 max_entries: int = 20000):
        self.powertrain = powertrain
        self.h_step = float(altitude_step_m)
        self.s_step = float(soc_step)
        self.max_entries = int(max_entries)
        self._cache: dict = {}
        self.solves = 0

    def battery_power_w(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
                        soc: float) -> float:
        """Battery power incl. the configured payload (NaN if the chain cannot be solved)."""
        kh = round(altitude_m / self.h_step)
        ks = round(min(max(soc, 0.0), 1.0) / self.s_step)
        key = (round(airspeed_mps, 2), round(climb_rate_mps, 3), kh, ks)
        p = self._cache.get(key)
        if p is None:
            pt = self.powertrain
            try:
                op = pt.solve(FlightCondition(key[0], key[1], kh * self.h_step),
                              pt.battery.initial_state(ks * self.s_step))
                p = float(op.battery_power_w)
                if not math.isfinite(p):
                    p = NAN
            except (ValueError, ArithmeticError):
                p = NAN
            self.solves += 1
            if len(self._cache) >= self.max_entries:
                self._cache.clear()
            self._cache[key] = p
        return p


@dataclass
class PlanForecastResult:
    """Trajectory samples (from now, t = 0) and what they mean; SI units, NaN = unknown."""

    t_s: list = field(default_factory=list)
    soc: list = field(default_factory=list)
    voltage_v: list = field(default_factory=list)
    current_a: list = field(default_factory=list)
    charge_c: list = field(default_factory=list)     # charge drawn since now [C]
    altitude_m: list = field(default_factory=list)
    north_m: list = field(default_factory=list)
    east_m: list = field(default_factory=list)
    leg: list = field(default_factory=list)
    states: list = field(default_factory=list)       # circuit states (q_b, q_cp, q_cs)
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

    def at(self, t_s: float) -> int:
        """Index of the last sample at or before ``t_s``."""
        import bisect
        return max(0, bisect.bisect_right(self.t_s, t_s) - 1)


def integrate_plan(legs: list[TimedLeg], circuit: BatteryCircuit, state, power: PowerModel,
                   reserve_soc: float, *, bias_w: float = 0.0, load_scale: float = 1.0,
                   dt_s: float = 5.0, horizon_s: float = 6 * 3600.0,
                   v_cutoff_v: float | None = None, continue_after_plan: bool = True
                   ) -> PlanForecastResult:
    """Integrate the powertrain and ``circuit`` over ``legs`` from ``state`` (see module)."""
    c = circuit
    v_cut = c.v_cutoff_v if v_cutoff_v is None else float(v_cutoff_v)
    r = PlanForecastResult()
    qb, qcp, qcs = (float(v) for v in state)
    cmax = c.params.c_max_c
    q_res = float(c.initial_state(reserve_soc)[0])
    soc_of = c.soc
    plan_s = sum(tl.duration_s for tl in legs)
    r.plan_remaining_s = plan_s
    steps: list[tuple[TimedLeg, float, float, bool]] = []   # (leg, start in leg, h, held)
    for tl in legs:
        n = max(1, math.ceil(tl.duration_s / dt_s - 1e-9)) if tl.duration_s > 0.0 else 0
        for k in range(n):
            steps.append((tl, k * tl.duration_s / n, tl.duration_s / n, False))
    t = 0.0
    q_drawn = 0.0
    energy = 0.0
    x = (qb, qcp, qcs)
    last = legs[-1] if legs else None

    def record(leg_i, alt, pos, v, i):
        r.t_s.append(t)
        r.soc.append(soc_of(x))
        r.voltage_v.append(v)
        r.current_a.append(i)
        r.charge_c.append(q_drawn)
        r.altitude_m.append(alt)
        r.north_m.append(pos[0])
        r.east_m.append(pos[1])
        r.leg.append(leg_i)
        r.states.append(x)

    def held_steps():
        h_end = last.altitude_m(last.duration_s)
        held = TimedLeg(last.index, math.inf, last.airspeed_mps, last.climb_rate_mps, h_end,
                        last.payload_power_w)
        while True:
            yield held, 0.0, dt_s, True

    import itertools
    it = iter(steps)
    if continue_after_plan and last is not None:
        it = itertools.chain(steps, held_steps())
    first = True
    plan_done = not steps
    if plan_done:
        r.landing_soc, r.landing_charge_c = soc_of(x), 0.0
    for tl, t_in, h, held in it:
        if held and not plan_done:
            plan_done = True
        if t >= horizon_s:
            r.limit = r.limit or LIMIT_HORIZON
            break
        if plan_done and r.limit:
            break
        h = min(h, horizon_s - t)
        alt = tl.start_altitude_m if held else tl.altitude_m(t_in + 0.5 * h)
        pos = (tl.start_north_m, tl.start_east_m) if held else tl.position_m(t_in)
        p = power.battery_power_w(tl.airspeed_mps, tl.climb_rate_mps, alt, soc_of(x))
        p = p * load_scale + tl.payload_power_w + bias_w
        if not math.isfinite(p):
            raise ValueError(f"leg {tl.index}: the powertrain has no solution at "
                             f"{tl.airspeed_mps:g} m/s, climb {tl.climb_rate_mps:g} m/s, "
                             f"{alt:.0f} m")
        try:
            i0 = c.current_for_power(x, p)
        except PowerLimitError:
            r.limit = r.limit or LIMIT_POWER
            break
        if first:
            record(tl.index, tl.altitude_m(t_in) if not held else alt, pos, c.terminal_voltage_v(
                x, i0), i0)
            first = False
            if x[0] <= q_res:          # already at/below the reserve
                _limit(r, LIMIT_RESERVE, 0.0, tl.index, i0, 0.0, 0.0, held)
                r.mean_power_w = p
        if p <= 0.0 and plan_done:
            r.limit = r.limit or "no_load"
            r.time_to_reserve_s = math.inf
            break
        xa = c.step_scalar(*x, i0, h)
        try:
            i1 = c.current_for_power(xa, p)
            im = 0.5 * (i0 + i1)
            xn = c.step_scalar(*x, im, h)
            i1 = c.current_for_power(xn, p)
        except PowerLimitError:
            r.limit = r.limit or LIMIT_POWER
            break
        v0 = c.terminal_voltage_v(x, i0)
        v1 = c.terminal_voltage_v(xn, i1)
        dq = x[0] - xn[0]
        if not r.limit and xn[0] <= q_res < x[0]:
            f = (x[0] - q_res) / dq
            _limit(r, LIMIT_RESERVE, t + f * h, tl.index, i0 + f * (i1 - i0), q_drawn + f * dq,
                   energy + f * p * h, held)
        if v1 < v_cut <= v0 and r.limit != LIMIT_CUTOFF:
            f = (v0 - v_cut) / (v0 - v1)
            if not r.limit:
                _limit(r, LIMIT_CUTOFF, t + f * h, tl.index, i0 + f * (i1 - i0),
                       q_drawn + f * dq, energy + f * p * h, held)
            if not held:
                r.cutoff_reached = True
                r.limit_leg = r.limit_leg if r.limit_leg >= 0 else tl.index
            if not plan_done:   # the pack cannot go on: the plan ends here
                t += f * h
                q_drawn += f * dq
                x = tuple(a + f * (b - a) for a, b in zip(x, xn))
                record(tl.index, alt, pos, v_cut, i0 + f * (i1 - i0))
                r.landing_soc, r.landing_voltage_v, r.landing_charge_c = soc_of(x), v_cut, q_drawn
                plan_done = True
            break
        x = xn
        t += h
        q_drawn += dq
        energy += p * h
        record(tl.index, alt, tl.position_m(t_in + h) if not held else pos, v1, i1)
        if not held and not plan_done and abs(t - plan_s) < 1e-6:
            r.landing_soc, r.landing_voltage_v, r.landing_charge_c = soc_of(x), v1, q_drawn
            plan_done = True
            if not continue_after_plan:
                break
    if not math.isfinite(r.landing_soc) and r.t_s:
        r.landing_soc, r.landing_voltage_v, r.landing_charge_c = \
            r.soc[-1], r.voltage_v[-1], r.charge_c[-1]
    if r.limit in (LIMIT_RESERVE, LIMIT_CUTOFF):
        r.reserve_reached = r.reserve_reached or (
            r.limit == LIMIT_RESERVE and r.time_to_reserve_s <= plan_s + 1e-6)
    if not math.isfinite(r.time_to_reserve_s) and r.limit in (LIMIT_POWER, LIMIT_HORIZON):
        r.time_to_reserve_s = t
    return r


def _limit(r: PlanForecastResult, kind: str, t: float, leg: int, i: float, q: float,
           e_j: float, held: bool) -> None:
    r.limit, r.time_to_reserve_s = kind, t
    r.limit_current_a, r.limit_charge_c = i, q
    r.mean_power_w = e_j / t if t > 0.0 else NAN
    if not held:
        r.limit_leg = leg
