"""The no-plan forecast's load: one constant battery power, as a power model and as a
two-sample trajectory of the constant-power discharge, and the node's present-power
endurance with its bounds from the same battery estimate the forecasts use (ROS-free)."""
from __future__ import annotations

import math

from ..battery.circuit import BatteryCircuit
from ..battery.endurance import endurance_quasi_steady
from .battery_estimate import BatteryEstimate
from .plan_forecast import PlanForecastResult

__all__ = ["ConstantPower", "constant_power_result", "present_power_endurance"]

NAN = math.nan


class ConstantPower:
    """PowerModel-compatible constant battery power (learnt / present load)."""

    def __init__(self, power_w: float):
        self.power_w = float(power_w)

    def battery_power_w(self, *_args) -> float:
        return self.power_w


def constant_power_result(c: BatteryCircuit, state, power_w: float, reserve_soc: float,
                          horizon_s: float, ground_speed_mps: float = NAN
                          ) -> PlanForecastResult:
    """Constant-power discharge (``endurance.endurance_quasi_steady``) as a trajectory of two
    samples (0 and 1 s, so that ``energy_over_j(h)`` = P h and ``distance_at_m(t)`` =
    ``ground_speed_mps`` t) with the limit figures the bounds need."""
    res = endurance_quasi_steady(c, [tuple(state)], power_w, reserve_soc,
                                 horizon_s=horizon_s)[0]
    r = PlanForecastResult()
    i0 = c.current_for_power(state, power_w)
    r.t_s, r.states, r.charge_c = [0.0, 1.0], [tuple(state)] * 2, [0.0, 0.0]
    r.energy_j = [0.0, power_w]         # constant power: E(h) = P h
    r.distance_m = [0.0, ground_speed_mps]
    r.start_current_a, r.start_voltage_v = i0, c.terminal_voltage_v(state, i0)
    r.altitude_m, r.north_m, r.east_m = [NAN] * 2, [NAN] * 2, [NAN] * 2
    r.time_to_reserve_s, r.limit, r.mean_power_w = res.endurance_s, res.limit, power_w
    r.limit_current_a = power_w / res.final_voltage_v if res.final_voltage_v > 0.0 else NAN
    r.limit_charge_c = state[0] - float(c.initial_state(res.final_soc)[0])
    r.range_m = r.distance_at_m(r.time_to_reserve_s)
    return r


def present_power_endurance(bat: BatteryEstimate, power_w: float, power_lo_w: float,
                            power_hi_w: float, reserve_soc: float, k_sigma: float,
                            soc_floor: float = 0.0):
    """(result at the estimate's charge and ``power_w``, lower bound [s], upper bound [s]) of
    the constant-power discharge of the pack **as the forecasts see it**
    (:func:`~.battery_estimate.battery_estimate_of`: the adaptive filter's capacity moved
    toward the data when prior and data conflict), so the endurance does not jump when a
    forecast takes over: lower bound from charge - k sigma at ``power_hi_w``, upper from
    charge + k sigma at ``power_lo_w`` (sigma: the estimate's SOC sigma and the voltage
    calibration floor ``soc_floor``, in quadrature), both widened by -/+ k x its capacity
    sigma (endurance is proportional to the usable capacity). One quasi-steady evaluation
    (``endurance.endurance_quasi_steady``, which falls back to the forward simulation where
    the approximation does not hold)."""
    c = bat.circuit
    qb, qcp, qcs = bat.state
    lo_q, hi_q = c.charge_at_soc(0.0), c.charge_at_soc(1.0)
    dq = k_sigma * math.hypot(bat.soc_sigma, soc_floor) * (hi_q - lo_q)
    res, lo, hi = endurance_quasi_steady(
        c, ((qb, qcp, qcs), (min(max(qb - dq, lo_q), hi_q), qcp, qcs),
            (min(max(qb + dq, lo_q), hi_q), qcp, qcs)), (power_w, power_hi_w, power_lo_w),
        reserve_soc)
    widen = k_sigma * bat.capacity_rel_std
    return (res, min(lo.endurance_s * max(0.0, 1.0 - widen), res.endurance_s),
            max(hi.endurance_s * (1.0 + widen), res.endurance_s))
