"""The way home and the point of no return (ROS-free).

Return from a point (north, east from home, altitude, circuit state): a straight track to
home at the return airspeed (best range with the wind, :mod:`.best_speeds`) in level flight
at the altitude of that point; ground speed from the wind triangle (:mod:`.wind`), time =
distance / ground speed, battery power from the powertrain (:class:`.power_model.PowerModel`)
plus the learnt bias, charge from the circuit: the current for that power at the start
state and at the state after one exponential step over the whole return, averaged
(predictor-corrector). The final descent and landing are not modelled (the aircraft
arrives over home at altitude; the descent draws less than level flight).

Point of no return along a forecast trajectory (:class:`.plan_forecast.PlanForecastResult`,
plan or constant load): at every sample k the margin

    m_k = q_b,k - q_return,k - q_b(reserve)      [C]

is the charge left above the reserve after turning home at t_k; the PNR is where m crosses
zero (linear interpolation), 0 if it is already negative now, inf if it never does within
the trajectory. A trajectory without positions (loiter, no plan) uses the present position
throughout.

Its bounds: the margin's 1-sigma s_k at every sample (SOC, capacity and resistance with
their correlations as for every forecast, :meth:`.uncertainty.Sources.charge_var_c2`; the
load and resistance terms on the charge drawn until t_k *and* on the return charge; the
wind: a ground-speed error of ``wind_std_mps`` changes the return charge by
q_return x sigma_w / V_g), and the interval of a nominal ``coverage`` from where the
margin's quantiles cross zero: lower = where m_k - z s_k does, upper = where m_k + z s_k
does (z of the coverage). Along a plan the margin does not shrink at one rate -- it shrinks
fast flying away and hardly at all on the way back -- so the linearisation s / (rate at the
crossing) gave an interval of the local slope: 175 s wide where the margin's own uncertainty
moved the PNR by 130 s (the fixed filter on dynamic_sensor_noise_bias, coverage 18 %).
The 1-sigma published is (upper - lower) / 2z; where a quantile never crosses within the
trajectory, that side falls back to the linearised s / rate. Plus the step floor dt/2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..battery.circuit import PowerLimitError
from .uncertainty import Sources, z_of
from .wind import bearing_rad, ground_speed_mps

__all__ = ["ReturnCost", "PointOfNoReturn", "return_cost", "point_of_no_return",
           "point_of_no_return_bounds"]

NAN = math.nan


@dataclass(frozen=True)
class ReturnCost:
    distance_m: float = NAN
    ground_speed_mps: float = NAN
    time_s: float = NAN
    energy_j: float = NAN
    charge_c: float = NAN
    power_w: float = NAN


def return_cost(circuit, state, power_model, north_m: float, east_m: float, altitude_m: float,
                airspeed_mps: float, wind=(0.0, 0.0), extra_w: float = 0.0) -> ReturnCost:
    """Time, energy and charge to fly home from (north_m, east_m) at ``airspeed_mps``."""
    dist = math.hypot(north_m, east_m)
    if not math.isfinite(dist):
        return ReturnCost()
    if dist < 1.0:
        return ReturnCost(dist, NAN, 0.0, 0.0, 0.0, NAN)
    gs = ground_speed_mps(airspeed_mps, bearing_rad(-north_m, -east_m), *wind)
    if not math.isfinite(gs):
        return ReturnCost(dist)
    t = dist / gs
    p = power_model.battery_power_w(airspeed_mps, 0.0, altitude_m, circuit.soc(state)) + extra_w
    try:
        i0 = circuit.current_for_power(state, p)
        x1 = circuit.step_scalar(*state, i0, t)
        i1 = circuit.current_for_power(x1, p)
    except PowerLimitError:
        return ReturnCost(dist, gs, t, p * t, math.inf, p)
    return ReturnCost(dist, gs, t, p * t, 0.5 * (i0 + i1) * t, p)


@dataclass(frozen=True)
class PointOfNoReturn:
    """PNR time from now [s] (0: turn now; inf: never within the trajectory), its 1-sigma
    and the bounds of the nominal coverage [s], and the return cost from here."""

    t_s: float = NAN
    sigma_s: float = NAN
    lower_s: float = NAN
    upper_s: float = NAN
    here: ReturnCost = ReturnCost()


def point_of_no_return(traj, circuit, power_model, reserve_soc: float, airspeed_mps: float,
                       src: Sources, wind=(0.0, 0.0), wind_std_mps: float = 0.0,
                       present_position=(NAN, NAN), extra_w: float = 0.0, stride: int = 1
                       ) -> tuple[float, float, ReturnCost]:
    """(PNR time from now [s], its 1-sigma [s], the return cost from here) along ``traj``
    (:func:`point_of_no_return_bounds` for the bounds)."""
    r = point_of_no_return_bounds(traj, circuit, power_model, reserve_soc, airspeed_mps, src,
                                  wind, wind_std_mps, present_position, extra_w, stride)
    return r.t_s, r.sigma_s, r.here


def point_of_no_return_bounds(traj, circuit, power_model, reserve_soc: float,
                              airspeed_mps: float, src: Sources, wind=(0.0, 0.0),
                              wind_std_mps: float = 0.0, present_position=(NAN, NAN),
                              extra_w: float = 0.0, stride: int = 1, coverage: float = 0.9
                              ) -> PointOfNoReturn:
    """The PNR along ``traj`` with its bounds of nominal ``coverage`` (module docstring)."""
    z = z_of(coverage)
    q_res = float(circuit.initial_state(reserve_soc)[0])
    usable0 = traj.states[0][0] - q_res if traj.states else NAN
    floor = 0.5 * src.dt_s
    here = ReturnCost()
    n = len(traj.t_s)
    idx = list(range(0, n, max(1, stride)))
    if idx and idx[-1] != n - 1:
        idx.append(n - 1)
    prev = None                     # (t, m, s_m, drawn)
    t_pnr = sig_lin = NAN
    cross = {-1: NAN, 1: NAN}       # where m - z s (-1: lower) and m + z s (+1: upper) cross 0
    for k in idx:
        pn, pe = traj.north_m[k], traj.east_m[k]
        if not (math.isfinite(pn) and math.isfinite(pe)):
            pn, pe = present_position
        rc = return_cost(circuit, traj.states[k], power_model, pn, pe, traj.altitude_m[k],
                         airspeed_mps, wind, extra_w)
        if k == 0:
            here = rc
        if not math.isfinite(rc.charge_c):   # no return possible from here (power limit)
            if math.isnan(t_pnr):
                return PointOfNoReturn(here=here)
            break                            # after the PNR: the upper bound falls back
        t = traj.t_s[k]
        m = traj.states[k][0] - rc.charge_c - q_res
        s_m = _margin_sigma(src, usable0, traj.charge_c[k], rc, wind_std_mps)
        for side in (-1, 1):
            v = m + side * z * s_m
            if math.isnan(cross[side]) and v <= 0.0:
                if prev is None:
                    cross[side] = 0.0
                else:
                    vp = prev[1] + side * z * prev[2]
                    cross[side] = prev[0] + vp / (vp - v) * (t - prev[0]) if vp > v else t
        if math.isnan(t_pnr) and m <= 0.0:
            if prev is None:
                t_pnr = 0.0
            else:
                tp, mp, _, qp = prev
                f = mp / (mp - m)
                t_pnr = tp + f * (t - tp)
                rate = (mp - m) / (t - tp)
                drawn = qp + f * (traj.charge_c[k] - qp)
                s_x = _margin_sigma(src, usable0, drawn, rc, wind_std_mps)
                sig_lin = s_x / rate if rate > 0.0 else NAN
        if math.isfinite(t_pnr) and math.isfinite(cross[1]):
            break
        prev = (t, m, s_m, traj.charge_c[k])
    if math.isnan(t_pnr):
        return PointOfNoReturn(math.inf, NAN, cross[-1] if math.isfinite(cross[-1]) else NAN,
                               math.inf, here)
    lo, hi = cross[-1], cross[1]
    if not math.isfinite(lo):
        lo = max(0.0, t_pnr - z * sig_lin) if math.isfinite(sig_lin) else NAN
    if not math.isfinite(hi):
        hi = t_pnr + z * sig_lin if math.isfinite(sig_lin) else NAN
    lo, hi = min(lo, t_pnr), max(hi, t_pnr)
    if math.isfinite(lo) and math.isfinite(hi):
        lo, hi = max(0.0, lo - z * floor), hi + z * floor
        sig = (hi - lo) / (2.0 * z)
    else:
        sig = math.hypot(sig_lin, floor) if math.isfinite(sig_lin) else NAN
    return PointOfNoReturn(t_pnr, sig, lo, hi, here)


def _margin_sigma(src: Sources, usable_c: float, drawn_c: float, rc: ReturnCost,
                  wind_std: float) -> float:
    """1-sigma [C] of the margin after turning home having drawn ``drawn_c``."""
    var = src.charge_var_c2(usable_c, drawn_c + rc.charge_c)
    if rc.ground_speed_mps > 0.0:
        var += (rc.charge_c * wind_std / rc.ground_speed_mps) ** 2
    return math.sqrt(max(var, 0.0))
