"""Fixed-step mission simulation through the powertrain, recording every component.

At each step k (t_k = k dt, k = 0 .. floor(duration/dt)):
  flight_k = mission.sample(t_k); (x_{k+1}, op_k) = powertrain.step(x_k, flight_k, dt),
i.e. the operating point is solved at the start-of-step battery state and its current held
over the step (the battery's exponential integrator is exact for constant current). The last
step is shortened to end exactly at the mission duration.

Endurance/range remaining at every step (``battery/endurance.py``), both at the present battery
power draw P_k (paper: "based on the state of charge of the battery and the power draw at that
moment in time") and reserve SOC 0.2 (paper: endurance set to 0 at 20 % SOC):
  * ``endurance_paper_s``: the paper method (:func:`~..battery.endurance.paper_endurance_s`)
  * ``endurance_forward_s``: forward simulation of the circuit at constant P_k
    (:func:`~..battery.endurance.forward_endurance_s`)
  * ``range_*_m``: endurance x airspeed (still air, :func:`~..battery.endurance.range_m`)
  * ``actual_remaining_s``: mission duration - t (what the paper compares against).

Returns a dict of equal-length numpy arrays (SI units, names carry the unit).
"""
from __future__ import annotations

import math

import numpy as np

from ..battery.endurance import forward_endurance_s, paper_endurance_s, range_m
from ..forecast.mission import Mission
from ..propulsion.powertrain import Powertrain

FIELDS = (
    "t_s", "altitude_m", "airspeed_mps", "climb_rate_mps", "segment_index",
    "cl", "cd", "drag_n", "thrust_required_n", "density_kgpm3",
    "prop_rpm", "prop_advance_ratio", "prop_ct", "prop_cp", "prop_thrust_n", "prop_torque_nm",
    "prop_shaft_power_w", "prop_efficiency",
    "motor_voltage_v", "motor_current_a", "motor_power_in_w", "motor_power_out_w",
    "motor_efficiency",
    "esc_power_setting", "esc_duty", "esc_efficiency", "esc_input_power_w", "esc_input_current_a",
    "battery_current_a", "battery_voltage_v", "battery_power_w", "battery_ocv_v", "soc",
    "overall_efficiency", "saturated",
    "endurance_paper_s", "endurance_forward_s", "range_paper_m", "range_forward_m",
    "actual_remaining_s",
)


def simulate(mission: Mission, powertrain: Powertrain | None = None, dt_s: float = 1.0,
             initial_soc: float = 1.0, reserve_soc: float = 0.2,
             endurance: bool = True) -> dict[str, np.ndarray]:
    """Run ``mission`` at fixed ``dt_s``; see module docstring for the recorded arrays."""
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s!r}")
    pt = powertrain if powertrain is not None else Powertrain.from_config()
    bat = pt.battery
    cmax = bat.params.c_max_c
    x = pt.initial_state(initial_soc)
    dur = mission.duration_s
    n = int(math.floor(dur / dt_s + 1e-9)) + 1
    rec = {k: np.empty(n) for k in FIELDS}
    t = 0.0
    payload0 = pt.payload_power_w
    for k in range(n):
        t = min(k * dt_s, dur)
        fc = mission.sample(t)
        h = min(dt_s, dur - t)
        # a segment's planned payload power adds to the configured one
        pt.payload_power_w = payload0 + mission.segment_at(t).payload_power_w
        op = pt.solve(fc, x)
        a, p, m, e = op.aero, op.propeller, op.motor, op.esc
        rec["t_s"][k] = t
        rec["altitude_m"][k] = fc.altitude_m
        rec["airspeed_mps"][k] = fc.airspeed_mps
        rec["climb_rate_mps"][k] = fc.climb_rate_mps
        rec["segment_index"][k] = mission.segment_index(t)
        rec["cl"][k], rec["cd"][k], rec["drag_n"][k] = a.cl, a.cd, a.drag_n
        rec["thrust_required_n"][k], rec["density_kgpm3"][k] = a.thrust_required_n, a.density_kgpm3
        rec["prop_rpm"][k], rec["prop_advance_ratio"][k] = p.rpm, p.advance_ratio
        rec["prop_ct"][k], rec["prop_cp"][k] = p.ct, p.cp
        rec["prop_thrust_n"][k], rec["prop_torque_nm"][k] = p.thrust_n, p.torque_nm
        rec["prop_shaft_power_w"][k], rec["prop_efficiency"][k] = p.shaft_power_w, p.efficiency
        rec["motor_voltage_v"][k], rec["motor_current_a"][k] = m.voltage_v, m.current_a
        rec["motor_power_in_w"][k], rec["motor_power_out_w"][k] = m.power_in_w, m.power_out_w
        rec["motor_efficiency"][k] = m.efficiency
        rec["esc_power_setting"][k], rec["esc_duty"][k] = e.power_setting, e.duty
        rec["esc_efficiency"][k], rec["esc_input_power_w"][k] = e.efficiency, e.input_power_w
        rec["esc_input_current_a"][k] = e.input_current_a
        rec["battery_current_a"][k] = op.battery_current_a
        rec["battery_voltage_v"][k] = op.battery_voltage_v
        rec["battery_power_w"][k] = op.battery_power_w
        rec["battery_ocv_v"][k] = bat.open_circuit_voltage_v(x)
        rec["soc"][k] = op.soc
        rec["overall_efficiency"][k] = op.overall_efficiency
        rec["saturated"][k] = float(op.saturated)
        if endurance:
            e_p = paper_endurance_s(op.soc, cmax, current_a=op.battery_current_a,
                                    reserve_soc=reserve_soc)
            e_f = forward_endurance_s(bat, x, op.battery_power_w, reserve_soc)
        else:
            e_p = e_f = math.nan
        rec["endurance_paper_s"][k] = e_p
        rec["endurance_forward_s"][k] = e_f
        rec["range_paper_m"][k] = range_m(e_p, fc.airspeed_mps)
        rec["range_forward_m"][k] = range_m(e_f, fc.airspeed_mps)
        rec["actual_remaining_s"][k] = dur - t
        if h > 0.0:
            x = np.array(bat.step_scalar(float(x[0]), float(x[1]), float(x[2]),
                                         op.battery_current_a, h))
    pt.payload_power_w = payload0
    rec["final_state"] = x
    rec["final_soc"] = np.array(bat.soc(x))
    rec["final_voltage_v"] = np.array(bat.terminal_voltage_v(x, rec["battery_current_a"][-1]))
    return rec
