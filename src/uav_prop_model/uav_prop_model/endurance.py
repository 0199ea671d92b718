"""Remaining endurance and range of the battery (Gong & Verstraete 2015, Figs. 15 and 21).

Two estimators:

* :func:`paper_endurance_s` -- as the paper: the usable charge above the reserve SOC
  divided by the present current (equivalently, the usable energy at the present voltage
  divided by the present power)::

      t_end = (SOC - SOC_res) * C_max / I,     I = P / V_t           (0 at/below reserve)

  It ignores that the voltage falls as the pack empties (so at constant power the current
  rises); at constant current it is exact up to the parasitic current.

* :func:`forward_endurance` -- simulates the equivalent circuit forward at the present
  constant power (or constant current) until the first of: SOC reaches the reserve, the
  terminal voltage falls below the cut-off (default ``v_cutoff_per_cell_v * cells_series``),
  the requested power exceeds what the pack can deliver (V_p^2/(4 R_i)), or a horizon.
  Steps are coarse and adaptive: dt = clip(dSOC_step * C_max / |I|, dt_min, dt_max)
  (defaults 1 % SOC per step, 5-30 s) with the exact exponential RC integration of
  :meth:`BatteryCircuit.step_scalar`. At constant power each step is a predictor-corrector
  (current from the start state, step, current from the end state, re-step with the mean
  current). The last step is cut to land on the limit: for the reserve exactly (q_b is
  linear in time within a step), for the cut-off by linear interpolation of V_t.

Range = endurance x ground speed (:func:`range_m`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .battery import BatteryCircuit, PowerLimitError

__all__ = ["EnduranceResult", "paper_endurance_s", "forward_endurance", "forward_endurance_s",
           "range_m"]

LIMIT_RESERVE = "reserve_soc"
LIMIT_CUTOFF = "cutoff_voltage"
LIMIT_POWER = "power_limit"
LIMIT_HORIZON = "horizon"
LIMIT_NO_LOAD = "no_load"


@dataclass(frozen=True)
class EnduranceResult:
    """Outcome of a forward endurance simulation.

    endurance_s: time [s] until ``limit``; limit: one of ``reserve_soc``, ``cutoff_voltage``,
    ``power_limit``, ``horizon``, ``no_load`` (non-positive load: inf); final_soc [-] and
    final_voltage_v [V] at that time; steps: number of macro steps taken.
    """

    endurance_s: float
    limit: str
    final_soc: float
    final_voltage_v: float
    steps: int


def paper_endurance_s(soc: float, capacity_c: float, *, power_w: float | None = None,
                      voltage_v: float | None = None, current_a: float | None = None,
                      reserve_soc: float = 0.2) -> float:
    """Paper-style remaining endurance [s]: (SOC - SOC_res) * C_max / I.

    Give either ``current_a`` [A], or ``power_w`` [W] with the present terminal
    ``voltage_v`` [V] (I = P/V). Returns 0 at/below the reserve and inf for I <= 0.
    ``capacity_c`` is C_max [C] of eq. 5.
    """
    if current_a is None:
        if power_w is None or voltage_v is None:
            raise ValueError("give current_a, or power_w and voltage_v")
        current_a = power_w / voltage_v
    if soc <= reserve_soc:
        return 0.0
    if current_a <= 0.0:
        return math.inf
    return (soc - reserve_soc) * capacity_c / current_a


def forward_endurance(circuit: BatteryCircuit, x, power_w: float | None = None,
                      reserve_soc: float = 0.2, *, current_a: float | None = None,
                      v_cutoff_v: float | None = None, dsoc_per_step: float = 0.01,
                      dt_min_s: float = 5.0, dt_max_s: float = 30.0,
                      horizon_s: float = 86400.0) -> EnduranceResult:
    """Forward-simulate the circuit at constant ``power_w`` [W] (or ``current_a`` [A]).

    ``x`` is the present circuit state (qb_c, qcp_c, qcs_c) [C]. See the module docstring
    for the stopping rules and the step control.
    """
    c = circuit
    if (power_w is None) == (current_a is None):
        raise ValueError("give exactly one of power_w or current_a")
    v_cut = c.v_cutoff_v if v_cutoff_v is None else float(v_cutoff_v)
    qb, qcp, qcs = float(x[0]), float(x[1]), float(x[2])
    cmax, ri = c._cmax, c._ri
    q_res = c._qb_of_soc(reserve_soc)
    const_p = power_w is not None
    load = float(power_w if const_p else current_a)
    vp = c._vp(qb, qcp, qcs)

    def current(vp_: float) -> float:
        return c.current_for_power_vp(vp_, load) if const_p else load

    def result(t: float, limit: str, qb_: float, v_: float, n: int) -> EnduranceResult:
        return EnduranceResult(t, limit, c._soc_of_qb(qb_), v_, n)

    try:
        i0 = current(vp)
    except PowerLimitError:
        return result(0.0, LIMIT_POWER, qb, vp, 0)
    v0 = vp - i0 * ri
    if qb <= q_res:
        return result(0.0, LIMIT_RESERVE, qb, v0, 0)
    if v0 < v_cut:
        return result(0.0, LIMIT_CUTOFF, qb, v0, 0)
    if load <= 0.0:
        return result(math.inf, LIMIT_NO_LOAD, qb, v0, 0)

    step = c.step_scalar
    t = 0.0
    n = 0
    dq_step = dsoc_per_step * cmax
    while t < horizon_s:
        dt = min(max(dq_step / i0, dt_min_s), dt_max_s, horizon_s - t)
        nb, ncp, ncs = step(qb, qcp, qcs, i0, dt)
        i_use = i0
        if const_p:
            try:
                i1 = current(c._vp(nb, ncp, ncs))
            except PowerLimitError:
                i1 = None
            if i1 is not None:
                i_use = 0.5 * (i0 + i1)
                nb, ncp, ncs = step(qb, qcp, qcs, i_use, dt)
        n += 1
        vp1 = c._vp(nb, ncp, ncs)
        try:
            i1 = current(vp1)
        except PowerLimitError:
            return result(t + dt, LIMIT_POWER, nb, vp1, n)
        v1 = vp1 - i1 * ri
        if nb <= q_res:  # q_b is linear in time within the step
            frac = (qb - q_res) / (qb - nb)
            v_end = v0 + frac * (v1 - v0)
            if v_end < v_cut:  # cut-off reached first within this step
                frac_v = (v0 - v_cut) / (v0 - v1)
                return result(t + frac_v * dt, LIMIT_CUTOFF, qb + frac_v * (nb - qb), v_cut, n)
            return result(t + frac * dt, LIMIT_RESERVE, q_res, v_end, n)
        if v1 < v_cut:
            frac_v = (v0 - v_cut) / (v0 - v1)
            return result(t + frac_v * dt, LIMIT_CUTOFF, qb + frac_v * (nb - qb), v_cut, n)
        t += dt
        qb, qcp, qcs, i0, v0 = nb, ncp, ncs, i1, v1
    return result(t, LIMIT_HORIZON, qb, v0, n)


def forward_endurance_s(circuit: BatteryCircuit, x, power_w: float | None = None,
                        reserve_soc: float = 0.2, **kwargs) -> float:
    """Seconds of :func:`forward_endurance` (see there for the keyword arguments)."""
    return forward_endurance(circuit, x, power_w, reserve_soc, **kwargs).endurance_s


def range_m(endurance_s: float, speed_mps: float) -> float:
    """Remaining range [m] = endurance [s] x speed [m/s] (still air: use ground speed)."""
    return endurance_s * speed_mps


def _benchmark() -> None:  # pragma: no cover
    import statistics
    import time

    from .battery import BatteryParams

    c = BatteryCircuit(BatteryParams.from_yaml())
    x = c.initial_state(1.0)
    for _ in range(3):
        forward_endurance(c, x, 100.0)
    runs = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(200):
            r = forward_endurance(c, x, 100.0)
        runs.append((time.perf_counter() - t0) / 200 * 1e6)
    print(f"forward_endurance from SOC 1.0 at 100 W: {r.endurance_s:.0f} s ({r.limit}, "
          f"{r.steps} steps), median {statistics.median(runs):.0f} us per call")


if __name__ == "__main__":  # pragma: no cover
    _benchmark()
