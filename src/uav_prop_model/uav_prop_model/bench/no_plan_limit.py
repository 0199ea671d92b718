"""What any endurance forecast without the plan can know on the dynamic mission (issue 13).

``python -m uav_prop_model.bench.no_plan_limit``: the dynamic mission's truth reaches the
reserve during its 22 m/s return (the mission itself, not the bench's post-mission tail:
the reserve comes before the mission ends). Until the return starts, the measured past is
the same as that of a *counterfactual* flight that goes on at the mission's 14 m/s cruise
power instead. A forecast made from the past alone gives one number x for both; with true
remaining times T1 (the return) and T2 (the cruise), max(|x - T1|/T1, |x - T2|/T2) >=
(T2 - T1)/(T2 + T1) (equality at x = 2 T1 T2 / (T1 + T2)): that is the smallest error any
no-plan forecast can guarantee on the pair at that moment (0 once the return has begun).

Printed: the return's share of the remaining energy and time, that lower bound (median, p90
over the bench's evaluation points), and the learnt-load estimator of :mod:`.plan_aware` on
both flights (its candidates too), so a forecast good on one and bad on the other shows; on
the mission, by phase (before the return, during it: :func:`phase_summary`), the load the
forecast assumed against the truth's mean power ahead, its error, the load sigma it claimed
and its bound coverage -- where the error comes from and whether the bounds said so.
"""
from __future__ import annotations

import math

import numpy as np

from .scenarios import DT_S, all_scenarios, mission_profile, simulate_truth

__all__ = ["minimax_relative_error", "cruise_instead_of_dash", "phase_summary",
           "no_plan_limit"]


def minimax_relative_error(t1_s: float, t2_s: float) -> float:
    """Smallest max relative error of one forecast for two possible true times [s]."""
    if not (t1_s > 0.0 and t2_s > 0.0):
        return math.nan
    return abs(t2_s - t1_s) / (t1_s + t2_s)


def cruise_instead_of_dash(profile: dict, dash_airspeed_mps: float = 20.0,
                           cruise_window_s: tuple[float, float] = (450.0, 550.0)) -> tuple:
    """(the profile with every sample from the first one above ``dash_airspeed_mps`` on
    flown at the median power and airspeed of ``cruise_window_s`` instead, index of the
    dash start)."""
    t, p = profile["t_s"], profile["power_w"]
    fast = profile["airspeed_mps"] > dash_airspeed_mps
    if not fast.any():
        raise ValueError("the profile has no dash")
    k = int(np.argmax(fast))
    win = (t >= cruise_window_s[0]) & (t < cruise_window_s[1])
    out = {key: np.array(v, float).copy() for key, v in profile.items()}
    out["power_w"][k:] = float(np.median(p[win]))
    out["airspeed_mps"][k:] = float(np.median(profile["airspeed_mps"][win]))
    return out, k


def phase_summary(rows: list[dict], t_split_s: float) -> dict:
    """Forecasts (dicts of ``t_s``, ``true_s``, ``pred_s``, ``lower_s``, ``upper_s``,
    ``power_w``, ``true_power_w``, ``load_rel_sigma``) split at ``t_split_s``: per phase
    (``before``, ``after``) the number of forecasts, the median of the load forecast and of
    the truth's mean power ahead [W], the relative error (pred - true)/true (median of its
    absolute value, its median signed), the median claimed load sigma and the bound
    coverage (NaN where a phase has no forecast)."""
    out = {}
    for key, sel in (("before", lambda t: t < t_split_s), ("after", lambda t: t >= t_split_s)):
        r = [x for x in rows if sel(x["t_s"]) and x["true_s"] > 0.0]
        if not r:
            out[key] = {"n": 0, **{k: math.nan for k in (
                "power_w", "true_power_w", "err_abs_median", "err_signed_median",
                "load_rel_sigma", "coverage")}}
            continue
        err = np.array([(x["pred_s"] - x["true_s"]) / x["true_s"] for x in r])
        out[key] = {"n": len(r),
                    "power_w": float(np.median([x["power_w"] for x in r])),
                    "true_power_w": float(np.median([x["true_power_w"] for x in r])),
                    "err_abs_median": float(np.median(np.abs(err))),
                    "err_signed_median": float(np.median(err)),
                    "load_rel_sigma": float(np.median([x["load_rel_sigma"] for x in r])),
                    "coverage": float(np.mean([x["lower_s"] <= x["true_s"] <= x["upper_s"]
                                               for x in r]))}
    return out


def _observer(rows: list[dict]):
    from .plan_aware import LEARNT_EST

    def observe(name, o, _bat, truth):
        if name == LEARNT_EST:
            rows.append({"t_s": truth["t_s"], "true_s": truth["remaining_s"],
                         "pred_s": o.time_to_reserve_s, "lower_s": o.time_to_reserve_lower_s,
                         "upper_s": o.time_to_reserve_upper_s, "power_w": o.power_w,
                         "true_power_w": truth["mean_power_w"],
                         "load_rel_sigma": o.load_rel_sigma})
    return observe


def no_plan_limit(scenario: str = "dynamic_nominal", with_estimator: bool = True) -> dict:
    from ..battery.chemistry import BatteryParams

    params = BatteryParams.from_yaml()
    scn = next(s for s in all_scenarios() if s.name == scenario)
    prof = mission_profile(scn.mission)
    cf, k_dash = cruise_instead_of_dash(prof)
    d1, d2 = simulate_truth(scn, params, prof), simulate_truth(scn, params, cf)
    t1, t2, t_dash = d1["t_reserve_s"], d2["t_reserve_s"], float(prof["t_s"][k_dash])
    e1 = np.concatenate([[0.0], np.cumsum(d1["power_w"]) * DT_S])
    k_res = int(t1 / DT_S)
    ev = np.arange(299.9, t1 - 60.0, 10.0)
    bound, share_e, share_t = [], [], []
    for t in ev:
        k = int(round(t / DT_S))
        bound.append(minimax_relative_error(t1 - t, t2 - t) if t < t_dash else 0.0)
        rem = e1[k_res] - e1[k]
        share_e.append((e1[k_res] - e1[max(k, k_dash)]) / rem if rem > 0.0 else math.nan)
        share_t.append((t1 - max(t, t_dash)) / (t1 - t))
    out = {"t_reserve_s": t1, "t_reserve_counterfactual_s": t2, "dash_start_s": t_dash,
           "mission_end_s": float(prof["t_s"][-1]), "eval_t_s": ev.tolist(),
           "dash_energy_share": share_e, "dash_time_share": share_t,
           "minimax_bound_median": float(np.median(bound)),
           "minimax_bound_p90": float(np.percentile(bound, 90))}
    if with_estimator:
        from ..filters import EstimatorConfig
        from ..propulsion.powertrain import Powertrain
        from .plan_aware import LEARNT_EST, run_forecasts
        from .settings import load_bench_config

        bs, adaptive, _ = load_bench_config()
        ekf, pt = EstimatorConfig.from_yaml(), Powertrain.from_config()
        for key, p in (("mission", prof), ("counterfactual", cf)):
            rows: list[dict] = []
            r = run_forecasts(scn, params, p, bs, ekf, adaptive, pt, with_pnr=False,
                              observe=_observer(rows))[LEARNT_EST]
            out[key] = {"endurance_err_median": r["endurance_err_median"],
                        "endurance_err_p90": r["endurance_err_p90"],
                        "bound_coverage": r["bound_coverage"],
                        "load_candidates": r["load_candidates"],
                        "phases": phase_summary(rows, t_dash)}
    return out


def main() -> int:
    r = no_plan_limit()
    print(f"truth reserve {r['t_reserve_s']:.0f} s (mission end {r['mission_end_s']:.0f} s); "
          f"the 22 m/s return from {r['dash_start_s']:.0f} s; flown at 14 m/s cruise "
          f"instead: reserve {r['t_reserve_counterfactual_s']:.0f} s")
    for t in (300.0, 1000.0, 1500.0, 1900.0):
        i = int(np.argmin(np.abs(np.array(r["eval_t_s"]) - t)))
        print(f"  t = {t:.0f} s: the return is {100 * r['dash_energy_share'][i]:.0f} % of the "
              f"energy and {100 * r['dash_time_share'][i]:.0f} % of the time still ahead")
    lo_med, lo_p90 = 100 * r["minimax_bound_median"], 100 * r["minimax_bound_p90"]
    print(f"no-plan lower bound (minimax over the pair): median {lo_med:.1f} %, "
          f"p90 {lo_p90:.1f} %")
    for key in ("mission", "counterfactual"):
        m = r[key]
        cands = ", ".join(f"{k} {100 * v:.1f}" for k, v in m["load_candidates"].items())
        print(f"learnt load on the {key}: median {100 * m['endurance_err_median']:.1f} %, p90 "
              f"{100 * m['endurance_err_p90']:.1f} %, coverage {100 * m['bound_coverage']:.0f}"
              f" % (candidates, median %: {cands})")
    for flight, key, what in (("mission", "before", "mission, before the return"),
                              ("mission", "after", "mission, during the return"),
                              ("counterfactual", "before", "counterfactual, same past")):
        p = r[flight]["phases"][key]
        print(f"  {what} ({p['n']} forecasts): load {p['power_w']:.1f} W vs the truth's mean "
              f"power ahead {p['true_power_w']:.1f} W; error median {100 * p['err_abs_median']:.1f}"
              f" % (signed {100 * p['err_signed_median']:+.1f} %), load sigma claimed "
              f"{100 * p['load_rel_sigma']:.0f} %, coverage {100 * p['coverage']:.0f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
