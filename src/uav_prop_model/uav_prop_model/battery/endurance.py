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

* :func:`endurance_quasi_steady` -- the fast path used by the estimator: the same answer as
  :func:`forward_endurance` (tested: within 0.5 % or 5 s, same limit) at a fraction of the
  cost, and several starting SOCs / powers (estimate and both bounds) from one vectorised
  evaluation. See its docstring for what is approximated; where the approximation does not
  hold it falls back to :func:`forward_endurance`.

Range = endurance x ground speed (:func:`range_m`) when there is no load forecast; the
estimator's range is the forecast's ground distance when there is one
(``estimation.forecast_hook``).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from .circuit import BatteryCircuit, PowerLimitError
from .discharge_table import DischargeTable, discharge_table
from .kernel import step_charges_at_node

__all__ = ["EnduranceResult", "paper_endurance_s", "forward_endurance", "forward_endurance_s",
           "endurance_quasi_steady", "range_m"]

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
    final_voltage_v [V] at that time; steps: number of macro steps taken (0 for the
    quasi-steady path); method: ``forward`` (:func:`forward_endurance`) or ``quasi_steady``
    (:func:`endurance_quasi_steady` without fallback).
    """

    endurance_s: float
    limit: str
    final_soc: float
    final_voltage_v: float
    steps: int
    method: str = "forward"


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


def limit_at_start(c: BatteryCircuit, qb: float, vp: float, current, load: float,
                   q_res: float, v_cut: float, method: str = "forward"):
    """(result, I_0, V_t0): the stopping rules (module docstring) at the start, for the charge
    ``qb`` [C] on Cb, the node voltage ``vp`` [V], ``current`` (the current [A] of a node
    voltage) and the ``load`` [W or A]; result None if none has been reached yet."""
    def stop(t: float, limit: str, v: float) -> EnduranceResult:
        return EnduranceResult(t, limit, c.soc_at_charge(qb), v, 0, method)

    try:
        i0 = current(vp)
    except PowerLimitError:
        return stop(0.0, LIMIT_POWER, vp), math.nan, math.nan
    v0 = c.terminal_voltage_of_node_v(vp, i0)
    if qb <= q_res:
        return stop(0.0, LIMIT_RESERVE, v0), i0, v0
    if v0 < v_cut:
        return stop(0.0, LIMIT_CUTOFF, v0), i0, v0
    if load <= 0.0:
        return stop(math.inf, LIMIT_NO_LOAD, v0), i0, v0
    return None, i0, v0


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
    cmax = c.capacity_c
    q_res = c.charge_at_soc(reserve_soc)
    const_p = power_w is not None
    load = float(power_w if const_p else current_a)

    current = c.current_for_power_vp if const_p else lambda vp_, load_: load_

    def result(t: float, limit: str, qb_: float, v_: float, n: int) -> EnduranceResult:
        return EnduranceResult(t, limit, c.soc_at_charge(qb_), v_, n)

    vp0 = c.node_voltage_v(qb, qcp, qcs)
    done, i0, v0 = limit_at_start(c, qb, vp0, lambda vp_: current(vp_, load), load, q_res,
                                  v_cut)
    if done is not None:
        return done

    step, vp_of, vt_of = step_charges_at_node, c.node_voltage_v, c.terminal_voltage_of_node_v
    t = 0.0
    n = 0
    dq_step = dsoc_per_step * cmax
    while t < horizon_s:           # vp0: the node voltage at the step's start (computed once)
        dt = min(max(dq_step / i0, dt_min_s), dt_max_s, horizon_s - t)
        nb, ncp, ncs = step(c, qb, qcp, qcs, vp0, i0, dt)
        i_use = i0
        if const_p:
            try:
                i1 = current(vp_of(nb, ncp, ncs), load)
            except PowerLimitError:
                i1 = None
            if i1 is not None:
                i_use = 0.5 * (i0 + i1)
                nb, ncp, ncs = step(c, qb, qcp, qcs, vp0, i_use, dt)
        n += 1
        vp1 = vp_of(nb, ncp, ncs)
        try:
            i1 = current(vp1, load)
        except PowerLimitError:
            return result(t + dt, LIMIT_POWER, nb, vp1, n)
        v1 = vt_of(vp1, i1)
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
        qb, qcp, qcs, i0, v0, vp0 = nb, ncp, ncs, i1, v1, vp1
    return result(t, LIMIT_HORIZON, qb, v0, n)


# ---- quasi-steady fast path -----------------------------------------------------------------
_QS_MAX_POWER_FRAC = 0.5   # beyond 4 R_tot P / V_oc^2 = this: fall back (near collapse)
_QS_MIN_TAUS = 5.0         # endurance shorter than this many RC time constants: fall back
_QS_MAX_TRANSIENT = 0.05   # RC transient correction larger than this fraction: fall back


def endurance_quasi_steady(circuit: BatteryCircuit, states, powers, reserve_soc: float = 0.2,
                           *, v_cutoff_v: float | None = None,
                           horizon_s: float = 86400.0) -> list[EnduranceResult]:
    """Endurance at constant power, quasi-steady: the fast path of :func:`forward_endurance`.

    ``states``: sequence of circuit states (qb_c, qcp_c, qcs_c); ``powers``: one power [W]
    per state (or one float for all). Returns one :class:`EnduranceResult` per state, with
    the same stopping rules and limits as :func:`forward_endurance`.

    What is approximated. At constant power the RC branches settle within seconds
    (tau_cp ~ 3.5-6 s, tau_s ~ 25 s) against a discharge of minutes to hours, so the discharge
    is quasi-steady: both branches carry their steady-state voltage R i_b and the current
    follows from the SOC alone::

        V_oc(s) I - R_tot(s) I^2 = P,  R_tot = R_i + R_s + R_cp(s),  V_oc = q_b/C_b(s)
        I(s) = 2P / (V_oc + sqrt(V_oc^2 - 4 R_tot P)),  V_t(s) = P / I(s)
        t(s0 -> s1) = integral_{s1}^{s0} C_max ds / (I(s) + V_oc(s)/R_p)

    The integral is the cumulative trapezoid on a fixed SOC grid (step 0.0025, tables of
    V_oc, R_tot built once per circuit, :mod:`.discharge_table`), so all states at one power
    cost one vectorised pass; the end is the reserve SOC or, if V_t(s) falls below the cut-off
    first, the (linearly interpolated) SOC where V_t(s) = cut-off. The present RC charges enter as a first-order
    transient correction: their deviation delta from the steady state decays with tau, which
    changes the drawn charge by (delta_cp tau_cp + delta_cs tau_s) dI/dV_p and the endurance
    by minus that over the present current. Neglected: the lag of the RC voltages behind
    their slowly drifting steady state, the parasitic current's dependence on the RC
    voltages, second-order transient terms.

    Falls back to :func:`forward_endurance` (result ``method: forward``) where that does not
    hold: power above half the quasi-steady maximum V_oc^2/(4 R_tot) anywhere on the way,
    endurance shorter than 5 RC time constants, a transient correction above 5 %, the
    cut-off reached during the initial transient, a SOC outside the tables' valid range,
    non-finite input.
    """
    c = circuit
    tab = discharge_table(c)
    v_cut = c.v_cutoff_v if v_cutoff_v is None else float(v_cutoff_v)
    states = [(float(x[0]), float(x[1]), float(x[2])) for x in states]
    if isinstance(powers, (int, float)):
        powers = [float(powers)] * len(states)
    out: list[EnduranceResult | None] = [None] * len(states)
    q_res = c.charge_at_soc(reserve_soc)
    rows: dict[float, list[int]] = {}
    for n, ((qb, qcp, qcs), p) in enumerate(zip(states, powers)):
        p = float(p)
        if not (math.isfinite(p) and math.isfinite(qb) and math.isfinite(qcp)
                and math.isfinite(qcs)):
            continue                    # fallback below
        out[n], _, _ = limit_at_start(c, qb, c.node_voltage_v(qb, qcp, qcs),
                                      lambda vp: c.current_for_power_vp(vp, p), p, q_res,
                                      v_cut, "quasi_steady")
        if out[n] is None and tab.s_lo <= reserve_soc and c.soc_at_charge(qb) <= tab.s_hi:
            rows.setdefault(p, []).append(n)
    for p, idx in rows.items():
        _qs_row(c, tab, p, idx, states, reserve_soc, v_cut, horizon_s, out)
    for n, r in enumerate(out):
        if r is None:
            out[n] = forward_endurance(c, states[n], powers[n], reserve_soc, v_cutoff_v=v_cut,
                                       horizon_s=horizon_s)
    return out


def _qs_row(c: BatteryCircuit, tab: DischargeTable, p: float, idx: list[int], states,
            reserve_soc: float, v_cut: float, horizon_s: float, out: list) -> None:
    """The states ``idx`` at one power ``p`` [W] of :func:`endurance_quasi_steady`: one
    cumulative trapezoid over the tables, then each state's point into ``out`` (None where it
    falls back)."""
    k_lo = tab.index(reserve_soc)
    k_hi = tab.index(max(c.soc_at_charge(states[n][0]) for n in idx)) + 1
    sl = slice(k_lo, k_hi + 1)
    if tab.load_max_from[k_lo] * p > _QS_MAX_POWER_FRAC:
        return                          # near the power limit (from the reserve up): fallback
    voc = tab.voc[sl]
    vt = 0.5 * (voc + np.sqrt(tab.voc2[sl] - tab.rtot4[sl] * p))
    f = c.capacity_c / (p / vt + tab.ip[sl])          # s per unit SOC
    cum = np.empty(k_hi - k_lo + 1)
    cum[0] = 0.0
    ((f[1:] + f[:-1]) * (0.5 * tab.h)).cumsum(out=cum[1:])
    low = vt < v_cut
    below = low.nonzero()[0].tolist() if low.any() else []   # nodes (relative) below cut-off
    min_t = _QS_MIN_TAUS * tab.tau_max_from[k_lo]
    for n in idx:
        out[n] = _qs_point(c, tab, p, states[n], reserve_soc, v_cut, horizon_s, k_lo,
                           tab.s, cum, vt, below, min_t)


def _lerp(arr, k: int, frac: float) -> float:
    return float(arr[k] + frac * (arr[k + 1] - arr[k]))


def _qs_point(c: BatteryCircuit, tab: DischargeTable, p: float, x, reserve_soc: float,
              v_cut: float, horizon_s: float, k_lo: int, s_grid, cum, vt, below,
              min_t: float) -> EnduranceResult | None:
    """One state on a power row of :func:`endurance_quasi_steady` (None: fall back)."""
    qb, qcp, qcs = x
    h = tab.h
    s0 = c.soc_at_charge(qb)
    k0 = tab.index(s0)
    f0 = (s0 - s_grid[k0]) / h
    t0 = _lerp(cum, k0 - k_lo, f0)
    kr = tab.index(reserve_soc)
    fr = (reserve_soc - s_grid[kr]) / h
    s_end, k_end, f_end, limit = reserve_soc, kr, fr, LIMIT_RESERVE
    if below:
        j = bisect.bisect_right(below, k0 - k_lo + 1)
        if j:
            j = below[j - 1]            # last node (relative, <= s0's + 1) below the cut-off
            if j >= k0 - k_lo + 1 or (j == k0 - k_lo and _lerp(vt, j, f0) < v_cut):
                return None             # quasi-steady V_t at s0 already below: transient case
            fc = (v_cut - vt[j]) / (vt[j + 1] - vt[j])
            s_c = float(s_grid[k_lo + j] + fc * h)
            if s_c > reserve_soc:
                s_end, k_end, f_end, limit = s_c, k_lo + j, float(fc), LIMIT_CUTOFF
    t_qs = t0 - _lerp(cum, k_end - k_lo, f_end)
    # transient of the present RC charges (first order)
    ri, rs = c.r_i_ohm, c.r_s_ohm
    voc0 = c.ocv_at_soc_v(s0)
    rcp0 = c.polarization_resistance_ohm(s0)
    ccp0 = c.polarization_capacitance_f(s0)
    d0 = voc0 * voc0 - 4.0 * (ri + rs + rcp0) * p
    if d0 <= 0.0:
        return None
    vtq = 0.5 * (voc0 + math.sqrt(d0))
    iq = p / vtq
    vpq = vtq + ri * iq
    dq = ((qcp / ccp0 - rcp0 * iq) * rcp0 * ccp0
          + (qcs / c.c_s_f - rs * iq) * c.tau_s_s) * iq / (vpq - 2.0 * ri * iq)
    dt_tr = -dq / (iq + voc0 / c.r_p_ohm)
    t_end = t_qs + dt_tr
    if t_qs < min_t or abs(dt_tr) > _QS_MAX_TRANSIENT * t_qs:
        return None
    if t_end >= horizon_s:
        # SOC where the horizon is reached: cum is increasing in s
        target = t0 - horizon_s + dt_tr
        m = int(np.searchsorted(cum, target)) - 1
        m = min(max(m, 0), len(cum) - 2)
        fm = (target - cum[m]) / (cum[m + 1] - cum[m])
        return EnduranceResult(horizon_s, LIMIT_HORIZON, float(s_grid[k_lo + m] + fm * h),
                               _lerp(vt, m, fm), 0, "quasi_steady")
    v_end = v_cut if limit == LIMIT_CUTOFF else _lerp(vt, k_end - k_lo, f_end)
    return EnduranceResult(t_end, limit, s_end, v_end, 0, "quasi_steady")


def forward_endurance_s(circuit: BatteryCircuit, x, power_w: float | None = None,
                        reserve_soc: float = 0.2, **kwargs) -> float:
    """Seconds of :func:`forward_endurance` (see there for the keyword arguments)."""
    return forward_endurance(circuit, x, power_w, reserve_soc, **kwargs).endurance_s


def range_m(endurance_s: float, speed_mps: float) -> float:
    """Remaining range [m] = endurance [s] x speed [m/s] (still air: use ground speed)."""
    return endurance_s * speed_mps


def _benchmark() -> None:  # pragma: no cover
    """``python -m uav_prop_model.battery.endurance``: the battery's hot-path timings
    (step_scalar, forward_endurance, endurance_quasi_steady; the filters' step is
    ``ekf_us`` of ``make bench``, :mod:`uav_prop_model.bench.speed`)."""
    import statistics
    import time

    from .chemistry import BatteryParams

    def med(fn, n, reps=7):
        fn()
        runs = []
        for _ in range(reps):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            runs.append((time.perf_counter() - t0) / n * 1e6)
        return statistics.median(runs)

    c = BatteryCircuit(BatteryParams.from_yaml())
    x = c.initial_state(1.0)
    r = forward_endurance(c, x, 100.0)
    print(f"battery step_scalar (floats)          : "
          f"{med(lambda: c.step_scalar(2e4, 10.0, 50.0, 10.0, 0.1), 20000):7.2f} us")
    t_us = med(lambda: forward_endurance(c, x, 100.0), 200)
    print(f"forward_endurance SOC 1 -> 0.2, 100 W : {t_us:7.0f} us ({r.endurance_s:.0f} s, "
          f"{r.limit}, {r.steps} steps)")
    xs = [x, x - np.array([500.0, 0.0, 0.0]), x]
    print(f"endurance_quasi_steady, 3 states      : "
          f"{med(lambda: endurance_quasi_steady(c, xs, 100.0), 300):7.1f} us (with bounds)")


if __name__ == "__main__":  # pragma: no cover
    _benchmark()
