"""The way home and the point of no return (ROS-free).

Return from a point (north, east from home, altitude, circuit state): a straight track to
home at the return airspeed (best range with the wind, :mod:`.best_speeds`) in level flight
at the altitude of that point; ground speed from the wind triangle (:mod:`.wind`), time =
distance / ground speed, battery power from the powertrain (:class:`.plan_forecast.PowerModel`)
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

Its 1-sigma: the margin's uncertainty (SOC, capacity and resistance with their correlations
as for every forecast, :meth:`.uncertainty.Sources.charge_var_c2`; the load and resistance
terms on the charge drawn until t_k *and* on the return charge; the wind: a ground-speed
error of ``wind_std_mps`` changes the return charge by q_return x sigma_w / V_g) divided by
the rate at which the margin shrinks at the crossing, plus the step floor dt/2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..battery.circuit import PowerLimitError
from .uncertainty import Sources
from .wind import bearing_rad, ground_speed_mps

__all__ = ["ReturnCost", "return_cost", "point_of_no_return"]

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


def point_of_no_return(traj, circuit, power_model, reserve_soc: float, airspeed_mps: float,
                       src: Sources, wind=(0.0, 0.0), wind_std_mps: float = 0.0,
                       present_position=(NAN, NAN), extra_w: float = 0.0, stride: int = 1
                       ) -> tuple[float, float, ReturnCost]:
    """(PNR time from now [s], its 1-sigma [s], the return cost from here) along ``traj``."""
    q_res = float(circuit.initial_state(reserve_soc)[0])
    usable0 = traj.states[0][0] - q_res if traj.states else NAN
    prev = None
    here = ReturnCost()
    n = len(traj.t_s)
    idx = list(range(0, n, max(1, stride)))
    if idx and idx[-1] != n - 1:
        idx.append(n - 1)
    for k in idx:
        pn, pe = traj.north_m[k], traj.east_m[k]
        if not (math.isfinite(pn) and math.isfinite(pe)):
            pn, pe = present_position
        rc = return_cost(circuit, traj.states[k], power_model, pn, pe, traj.altitude_m[k],
                         airspeed_mps, wind, extra_w)
        if k == 0:
            here = rc
        if not math.isfinite(rc.charge_c):
            return NAN, NAN, here
        m = traj.states[k][0] - rc.charge_c - q_res
        if k == 0 and m <= 0.0:
            return 0.0, _sigma(src, usable0, traj.charge_c[0], rc, wind_std_mps, None), here
        if m <= 0.0 and prev is not None:
            tp, mp, rcp, qp = prev
            f = mp / (mp - m)
            t_pnr = tp + f * (traj.t_s[k] - tp)
            rate = (mp - m) / (traj.t_s[k] - tp)
            drawn = qp + f * (traj.charge_c[k] - qp)
            sig = _sigma(src, usable0, drawn, rc, wind_std_mps, rate)
            return t_pnr, sig, here
        prev = (traj.t_s[k], m, rc, traj.charge_c[k])
    return math.inf, NAN, here


def _sigma(src: Sources, usable_c: float, drawn_c: float, rc: ReturnCost, wind_std: float,
           rate: float | None) -> float:
    var = src.charge_var_c2(usable_c, drawn_c + rc.charge_c)
    if rc.ground_speed_mps > 0.0:
        var += (rc.charge_c * wind_std / rc.ground_speed_mps) ** 2
    if rate is None or not rate > 0.0:
        return NAN
    return math.sqrt(var / rate ** 2 + (0.5 * src.dt_s) ** 2)
