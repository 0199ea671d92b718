"""The electrical tail every power chain shares: motors -> ESCs -> battery (Gong & Verstraete
2015, Fig. 7 steps 5-6; the equations are the ESC's (esc.py, eq. 11) and the battery
circuit's (battery/circuit.py), only solved together here).

``count`` identical motors, each with its own ESC, draw from one battery through its terminal
voltage V_t; the battery current I solves

    I = (count * P_esc,in(V_t, P_m) + P_payload) / V_t,   V_t = V_p(x) - I R_i

a small fixed point, because eta_esc depends on V_t: each pass solves V_t(I) I = P exactly
for the current (``BatteryCircuit.current_for_power_vp``) and re-evaluates the ESC at the new
V_t; it converges to < 1e-6 V in 2-3 passes (d eta_esc / dV ~ PTF/V^2 ~ 0.015 /V). When the
battery cannot deliver the power at all, the current of the largest power V_p/(2 R_i) is
used and ``power_limited`` is set. The fixed-wing chain has count = 1 (its operations, and so
its results, are exactly those it had before this tail was shared).
"""
from __future__ import annotations

from typing import NamedTuple

from ..battery.circuit import BatteryCircuit, PowerLimitError

__all__ = ["ElectricTail", "solve_electric_tail", "esc_flags", "chain_flags"]

_FP_TOL_V = 1e-6
_FP_MAX_ITER = 6
_FIRST_GUESS_ESC_EFFICIENCY = 0.83      # only the fixed point's starting current


class ElectricTail(NamedTuple):
    esc: object                 # EscPoint of one ESC
    battery_current_a: float    # positive discharging
    battery_voltage_v: float    # terminal voltage = ESC input voltage
    power_limited: bool         # the battery cannot deliver the power


def solve_electric_tail(esc_model, bat: BatteryCircuit, battery_state, motor_power_w: float,
                        motor_voltage_v: float, motor_current_a: float, payload_power_w: float,
                        count: int = 1) -> ElectricTail:
    """Battery current and terminal voltage for ``count`` motors each taking
    ``motor_power_w`` (>= 0) at ``motor_voltage_v`` / ``motor_current_a`` through its ESC,
    plus the payload (module docstring)."""
    p_m, i_m, payload = motor_power_w, motor_current_a, payload_power_w
    vp = bat.internal_voltage_v(battery_state)
    i_b = (count * p_m / _FIRST_GUESS_ESC_EFFICIENCY + payload) / vp
    v_t = bat.terminal_voltage_of_node_v(vp, i_b)
    power_limited = False
    esc = None
    for _ in range(_FP_MAX_ITER):
        if v_t <= 0.0:
            power_limited = True
            break
        esc = esc_model.operating_point(v_t, p_m, motor_voltage_v, i_m)
        p_b = count * esc.input_power_w + payload
        try:
            i_b = bat.current_for_power_vp(vp, p_b)
        except PowerLimitError:
            power_limited = True
            i_b = vp / (2.0 * bat.r_i_ohm)     # the current of the largest power
            v_t = bat.terminal_voltage_of_node_v(vp, i_b)
            esc = esc_model.operating_point(v_t, p_m, motor_voltage_v, i_m)
            break
        v_new = bat.terminal_voltage_of_node_v(vp, i_b)
        if abs(v_new - v_t) < _FP_TOL_V:
            v_t = v_new
            break
        v_t = v_new
    if esc is None:  # battery collapsed (V_p <= 0): report at a nominal 1 mV
        v_t = 1e-3
        esc = esc_model.operating_point(v_t, p_m, motor_voltage_v, i_m)
    return ElectricTail(esc, i_b, v_t, power_limited)


def chain_flags(prop, esc_model, esc, motor_current_a: float, power_limited: bool,
                terminal_v: float, cutoff_v: float, flags: list[str], stall: bool = False
                ) -> bool:
    """Append every chain's flags to ``flags`` in one order (propeller saturated, the ESC's
    limits, battery power limit, propeller rpm / advance ratio extrapolated, stall, battery
    below cut-off); True when the point is saturated (propeller, ESC or battery)."""
    sat = bool(prop.saturated)
    if sat:
        flags.append("propeller_saturated")
    sat = esc_flags(esc_model, esc, motor_current_a, flags) or sat
    if power_limited:
        sat = True
        flags.append("battery_power_limit")
    if prop.rpm_extrapolated:
        flags.append("prop_rpm_extrapolated")
    if prop.j_extrapolated:
        flags.append("prop_j_extrapolated")
    if stall:
        flags.append("stall")
    if terminal_v < cutoff_v:
        flags.append("battery_below_cutoff")
    return sat


def esc_flags(esc_model, esc, motor_current_a: float, flags: list[str]) -> bool:
    """Append the ESC's saturation reasons to ``flags``; True when it is saturated."""
    if not esc.saturated:
        return False
    if esc.duty > esc_model.max_duty:
        flags.append("esc_voltage_limit")
    if motor_current_a > esc_model.max_current_a:
        flags.append("esc_current_limit")
    return True
