"""Best-endurance and best-range airspeeds from the live model (ROS-free).

On a grid of airspeeds (``v_min``..``v_max``, step ``step_mps``) the powertrain is solved
for level flight at the present altitude and SOC (:class:`.power_model.PowerModel`, cached;
points that stall or saturate the propeller/ESC/battery are skipped); the battery power is
that plus the learnt measured-minus-model bias. Then, refined by a parabola through the best grid
point and its neighbours:

* best endurance: the airspeed of minimum battery power P(V);
* best range: the airspeed of maximum ground speed per watt, V_g(V)/P(V), with V_g from the
  wind triangle along ``track_rad`` (NaN track: still air, V_g = V).

The endurance/range each would give: the constant-power discharge of the pack as estimated
to the reserve (``endurance.endurance_quasi_steady``), range = that x V_g.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..battery.endurance import endurance_quasi_steady
from .wind import ground_speed_mps

__all__ = ["BestSpeeds", "best_speeds", "level_power_curve"]

NAN = math.nan


@dataclass(frozen=True)
class BestSpeeds:
    best_endurance_airspeed_mps: float = NAN
    best_endurance_power_w: float = NAN
    best_endurance_s: float = NAN
    best_range_airspeed_mps: float = NAN
    best_range_power_w: float = NAN
    best_range_ground_speed_mps: float = NAN
    best_range_m: float = NAN


def level_power_curve(power_model, altitude_m: float, soc: float, v_min: float = 8.0,
                      v_max: float = 30.0, step_mps: float = 0.5, extra_w: float = 0.0):
    """[(airspeed, battery power)] of level flight on the grid (usable points only)."""
    out = []
    n = int(round((v_max - v_min) / step_mps))
    for k in range(n + 1):
        v = v_min + k * step_mps
        p, usable = power_model.point(v, 0.0, altitude_m, soc)
        if usable:
            out.append((v, p + extra_w))
    return out


def _refine(xs, ys, k: int) -> float:
    """Vertex of the parabola through points k-1, k, k+1 (clamped to their span)."""
    if k <= 0 or k >= len(xs) - 1:
        return xs[k]
    x0, x1, x2 = xs[k - 1], xs[k], xs[k + 1]
    y0, y1, y2 = ys[k - 1], ys[k], ys[k + 1]
    den = (x0 - x1) * (x0 - x2) * (x1 - x2)
    a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den
    b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den
    if a == 0.0:
        return x1
    return min(max(-b / (2.0 * a), x0), x2)


def _interp(curve, v: float) -> float:
    for (va, pa), (vb, pb) in zip(curve, curve[1:]):
        if va <= v <= vb:
            return pa + (pb - pa) * (v - va) / (vb - va)
    return curve[0][1] if v < curve[0][0] else curve[-1][1]


def best_speeds(power_model, altitude_m: float, soc: float, circuit=None, circuit_state=None,
                reserve_soc: float = 0.2, track_rad: float = NAN, wind=(0.0, 0.0),
                extra_w: float = 0.0, v_min: float = 8.0, v_max: float = 30.0,
                step_mps: float = 0.5) -> BestSpeeds:
    """See the module docstring. ``power_model``: a :class:`.power_model.PowerModel`;
    ``circuit``/``circuit_state``: the pack as estimated, for the endurance figures."""
    curve = level_power_curve(power_model, altitude_m, soc, v_min, v_max, step_mps, extra_w)
    if len(curve) < 3:
        return BestSpeeds()
    vs = [v for v, _ in curve]
    ps = [p for _, p in curve]
    k = min(range(len(ps)), key=ps.__getitem__)
    v_e = _refine(vs, ps, k)
    p_e = _interp(curve, v_e)

    def gs(v):
        return ground_speed_mps(v, track_rad, *wind) if math.isfinite(track_rad) else v

    # maximise V_g/P  <=>  minimise P/V_g (NaN ground speed: not flyable on this track)
    cost = [p / gs(v) if gs(v) > 0.0 else math.inf for v, p in curve]
    if not any(math.isfinite(c) for c in cost):
        return BestSpeeds(v_e, p_e)
    kr = min(range(len(cost)), key=cost.__getitem__)
    v_r = _refine(vs, cost, kr) if all(math.isfinite(c) for c in cost[max(kr - 1, 0):kr + 2]) \
        else vs[kr]
    p_r = _interp(curve, v_r)
    g_r = gs(v_r)
    end_e = end_r = NAN
    if circuit is not None and circuit_state is not None:
        res = endurance_quasi_steady(circuit, [tuple(circuit_state)] * 2, [p_e, p_r],
                                     reserve_soc)
        end_e, end_r = res[0].endurance_s, res[1].endurance_s
    return BestSpeeds(v_e, p_e, end_e, v_r, p_r, g_r, end_r * g_r)
