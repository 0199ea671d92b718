"""The no-plan forecast's load: one constant battery power, as a power model and as a
two-sample trajectory of the constant-power discharge (ROS-free)."""
from __future__ import annotations

import math

from ..battery.circuit import BatteryCircuit
from ..battery.endurance import endurance_quasi_steady
from .plan_forecast import PlanForecastResult

__all__ = ["ConstantPower", "constant_power_result"]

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
