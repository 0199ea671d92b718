"""The forecast section of docs/bench.md (issue 13): targets, per-scenario table, PIT
histograms and CRPS, the load-forecast choice. Reads ``results[scenario][estimator]`` as
written by :mod:`.plan_aware`."""
from __future__ import annotations

import math

import numpy as np

from ..forecast.uncertainty import NOMINAL_COVERAGE
from .markdown import figure, percent
from .plan_aware import LEARNT_EST, PLAN_EST, PLAN_FIXED_EST

TARGETS = {"plan_median": 0.05, "plan_p90": 0.10, "no_plan_median": 0.25,
           "no_plan_median_every": 0.10,
           "landing_soc_err": 0.02, "pnr_err": 0.05, "coverage": (0.80, 0.97)}


def forecast_section(doc: dict) -> str:
    res = doc["results"]
    scns = [s for s in res if PLAN_EST in res[s]]
    if not scns:
        return ""
    L = _intro() + _targets(res, scns) + _per_scenario(res, scns) + _priors_note() \
        + _calibration(res, scns) + _load_candidates(res, scns)
    return "\n".join(L) + "\n"


def _intro() -> list[str]:
    L = ["## Forecast along the plan, learnt load, way home (issue 13)", ""]
    L.append("Estimators (bench/plan_aware.py): `plan` = the mission's plan through "
             "`forecast.processor.ForecastProcessor` on the adaptive filter (the node's default "
             "`adapt_parameters: true`); `plan_fixed` = the same on the fixed-parameter "
             "BatteryEKF; `learnt` = no plan, the learnt load. Endurance = time to the truth's "
             "20 % reserve; bounds of nominal coverage "
             f"{100 * NOMINAL_COVERAGE:.0f} % (the time log-normal around the forecast with "
             "the forecast's sigma, `forecast/uncertainty.py`: the battery's charge, capacity "
             "and resistance errors from one covariance with their correlations -- the "
             "adaptive filter's P, the fixed filter's consider priors and sensitivity -- and "
             "the learnt load sigma; PIT and CRPS of that distribution); landing SOC = SOC "
             "at the plan end (truth flown there without stopping; n/a where the truth is "
             "empty before it); PNR = the truth's point of no return (its pack flown home "
             "at the best-range airspeed with the wind from the turn point, bisection).")
    L.append("")
    return L


def _targets(res: dict, scns: list[str]) -> list[str]:
    T = TARGETS
    lo, hi = T["coverage"]
    dn = "dynamic_nominal"
    rows = [("dynamic mission, with the plan: median <= 5 %, p90 <= 10 %",
             f"plan {percent(figure(res, dn, PLAN_EST, 'endurance_err_median'))} / "
             f"{percent(figure(res, dn, PLAN_EST, 'endurance_err_p90'))} %; plan_fixed "
             f"{percent(figure(res, dn, PLAN_FIXED_EST, 'endurance_err_median'))} / "
             f"{percent(figure(res, dn, PLAN_FIXED_EST, 'endurance_err_p90'))} %",
             figure(res, dn, PLAN_EST, "endurance_err_median") <= T["plan_median"]
             and figure(res, dn, PLAN_EST, "endurance_err_p90") <= T["plan_p90"]),
            ("dynamic mission, no plan: median <= 25 % and below PX4-style",
             f"learnt {percent(figure(res, dn, LEARNT_EST, 'endurance_err_median'))} % vs "
             "PX4-style "
             f"{percent(figure(res, dn, 'px4_style', 'endurance_err_median'))} %",
             figure(res, dn, LEARNT_EST, "endurance_err_median") <= T["no_plan_median"]
             and figure(res, dn, LEARNT_EST, "endurance_err_median")
             < figure(res, dn, "px4_style", "endurance_err_median"))]
    learnt = {s: figure(res, s, LEARNT_EST, "endurance_err_median") for s in scns}
    over = {s: v for s, v in learnt.items() if not v <= T["no_plan_median_every"]}
    rows.append(("no plan, every scenario: median <= 10 % (issue 24; except a load change "
                 "no one could foresee: `no_plan_limit` for the dynamic return; each miss "
                 "with the same discharge at the truth's mean power ahead, an oracle: `load` "
                 "when that is within 10 %, else `battery`)",
                 f"{len(learnt) - len(over)}/{len(learnt)}; above: " + (", ".join(
                     f"{s} {percent(v)} ({_cause(res, s, T['no_plan_median_every'])})"
                     for s, v in over.items()) or "none"), not over))
    for est in (PLAN_EST, PLAN_FIXED_EST):
        land = {s: figure(res, s, est, "landing_soc_err") for s in scns}
        land = {s: v for s, v in land.items() if math.isfinite(v)}
        ok = [s for s, v in land.items() if v <= T["landing_soc_err"]]
        rows.append((f"landing SOC error <= 2 points from 5 min ({est}, largest)",
                     f"{len(ok)}/{len(land)}; " + ", ".join(
                         f"{s} {percent(v)}" for s, v in land.items() if s not in ok),
                     len(ok) == len(land)))
    for est in (PLAN_EST, PLAN_FIXED_EST):
        pnr = {s: figure(res, s, est, "pnr_err_median") for s in scns}
        pnr = {s: v for s, v in pnr.items() if math.isfinite(v)}
        rows.append((f"PNR time error <= 5 % ({est}, median; p90)", "; ".join(
            f"{s} {percent(v)} % (p90 {percent(figure(res, s, est, 'pnr_err_p90'))} %, coverage "
            f"{percent(figure(res, s, est, 'pnr_coverage'), f='.0f')} %)" for s, v in pnr.items())
            or "n/a", bool(pnr) and all(v <= T["pnr_err"] for v in pnr.values())))
    for est in (PLAN_EST, PLAN_FIXED_EST, LEARNT_EST):
        cov = {s: figure(res, s, est, "bound_coverage") for s in scns}
        ok = [s for s, v in cov.items() if lo <= v <= hi]
        rows.append((f"bound coverage 80-97 % on every scenario ({est})",
                     f"{len(ok)}/{len(cov)}; below: " + (", ".join(
                         f"{s} {percent(v, f='.0f')}" for s, v in cov.items() if v < lo) or "none")
                     + "; above: " + (", ".join(
                         f"{s} {percent(v, f='.0f')}" for s, v in cov.items() if v > hi) or "none"),
                     len(ok) == len(cov)))
    L = ["| target | measured | met? |", "|---|---|---|"]
    L += [f"| {a} | {b} | {'yes' if c else 'NO'} |" for a, b, c in rows]
    L.append("")
    return L


def _per_scenario(res: dict, scns: list[str]) -> list[str]:
    L = []
    L.append("Per scenario (endurance median / p90 [%], bound coverage [%], landing SOC error "
             "largest [points]; PX4-style median for reference):")
    L.append("")
    L.append("| scenario | plan | plan cov | plan land | plan_fixed | fixed cov | fixed land | "
             "learnt | learnt cov | px4 |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for s in scns:
        cells = []
        for est in (PLAN_EST, PLAN_FIXED_EST):
            cells += [f"{percent(figure(res, s, est, 'endurance_err_median'))} / "
                      f"{percent(figure(res, s, est, 'endurance_err_p90'))}",
                      percent(figure(res, s, est, "bound_coverage"), f=".0f"),
                      percent(figure(res, s, est, "landing_soc_err"), f=".2f")]
        cells += [f"{percent(figure(res, s, LEARNT_EST, 'endurance_err_median'))} / "
                  f"{percent(figure(res, s, LEARNT_EST, 'endurance_err_p90'))}",
                  percent(figure(res, s, LEARNT_EST, "bound_coverage"), f=".0f"),
                  percent(figure(res, s, "px4_style", "endurance_err_median"))]
        L.append(f"| {s} | " + " | ".join(cells) + " |")
    L.append("")
    after = [s for s in scns if math.isfinite(figure(res, s, PLAN_EST,
                                                   "endurance_err_median_after_payload"))]
    for s in after:
        def after_payload(est, key, f=".1f"):
            return percent(figure(res, s, est, key + "_after_payload"), f=f)
        L.append(f"`{s}`: once the unplanned payload has been on for a minute, plan "
                 f"{after_payload(PLAN_EST, 'endurance_err_median')} / "
                 f"{after_payload(PLAN_EST, 'endurance_err_p90')} % "
                 f"(coverage {after_payload(PLAN_EST, 'bound_coverage', '.0f')}"
                 f" %), plan_fixed "
                 f"{after_payload(PLAN_FIXED_EST, 'endurance_err_median')} / "
                 f"{after_payload(PLAN_FIXED_EST, 'endurance_err_p90')} %; "
                 "before it, no forecast can know it (the PIT's lowest bin).")
        L.append("")
    return L


def _priors_note() -> list[str]:
    L = []
    L.append("A scenario is one pack: where it sits at the filter's prior mean (the "
             "`*_nominal` ones) the battery part of the sigma is a prior the truth does not "
             "exercise, and an honest bound over-covers there. What the nominal coverage "
             "promises -- 90 % over the packs the priors describe -- is measured by "
             "`python -m uav_prop_model.bench.prior_draws --filter fixed|adaptive` (truth "
             "packs drawn from each filter's own priors, coverage pooled over the draws, with "
             "its 95 % interval over the packs: a pack is covered everywhere or nowhere, so "
             "12 packs cannot tell 90 % from 99 %); which term of the sigma does what, and "
             "each source's true error against its sigma: "
             "`python -m uav_prop_model.bench.bound_terms` (README: the figures).")
    L.append("")
    return L


def _calibration(res: dict, scns: list[str]) -> list[str]:
    L = []
    L.append("**Calibration** (all scenarios pooled): PIT histogram, 10 bins from 0 to 1 "
             "(flat = calibrated; a hump in the middle = bounds too wide; mass at the ends = "
             "too narrow or biased), and the mean CRPS relative to the true remaining time:")
    L.append("")
    L.append("| estimator | PIT histogram (counts) | CRPS / true remaining |")
    L.append("|---|---|---|")
    for est in (PLAN_EST, PLAN_FIXED_EST, LEARNT_EST):
        h = np.sum([res[s][est]["pit_hist"] for s in scns], axis=0)
        crps = np.nanmean([figure(res, s, est, "crps_rel_mean") for s in scns])
        L.append(f"| {est} | {' '.join(str(int(v)) for v in h)} | {percent(crps)} % |")
    L.append("")
    return L


def _load_candidates(res: dict, scns: list[str]) -> list[str]:
    T = TARGETS
    L = []
    cands = {}
    for s in scns:
        for k, v in res[s][LEARNT_EST].get("load_candidates", {}).items():
            cands.setdefault(k, []).append(v)
    if cands:
        med = {k: float(np.nanmedian(v)) for k, v in cands.items()}
        best = min(med, key=med.get)
        chosen = res[scns[0]][LEARNT_EST].get("load_forecast", "?")
        L.append("**Load forecast without a plan, by measured accuracy** (each candidate's "
                 "endurance median error per scenario, constant-power discharge at it from "
                 "the adaptive filter's state; the median over the scenarios chooses):")
        L.append("")
        L.append("| candidate | median over scenarios | worst scenario | scenarios <= 25 % | "
                 "scenarios below PX4-style |")
        L.append("|---|---|---|---|---|")
        px = {s: figure(res, s, "px4_style", "endurance_err_median") for s in scns}
        for k, v in sorted(med.items(), key=lambda kv: kv[1]):
            per = {s: res[s][LEARNT_EST].get("load_candidates", {}).get(k, math.nan)
                   for s in scns}
            worst = max(per, key=lambda s: per[s] if math.isfinite(per[s]) else -1.0)
            L.append(f"| `{k}` | {percent(v)} % | {percent(per[worst])} % ({worst}) | "
                     f"{sum(1 for x in per.values() if x <= T['no_plan_median'])}/{len(per)} | "
                     f"{sum(1 for s, x in per.items() if x < px[s])}/{len(per)} |")
        L.append("")
        L.append(f"Best: `{best}`; the node's `no_plan_forecast` default: `{chosen}`. What "
                 "any forecast without the plan can know on the dynamic mission (the same "
                 "past as a flight going on at 14 m/s cruise instead of the 22 m/s return; "
                 "the smallest error one forecast can guarantee on both, and the learnt load "
                 "on both): `python -m uav_prop_model.bench.no_plan_limit`.")
        L.append("")
    return L


def _cause(res: dict, scn: str, limit: float) -> str:
    """A no-plan miss's cause: the learnt load (the oracle at the truth's mean power ahead
    within ``limit``) or the battery estimate; the learnt load's error against that power."""
    oracle = figure(res, scn, LEARNT_EST, "oracle_err_median")
    load = figure(res, scn, LEARNT_EST, "load_err_median")
    if not math.isfinite(oracle):
        return "oracle n/a"
    return (f"{'load' if oracle <= limit else 'battery'}: oracle {percent(oracle)}, "
            f"load off by {percent(load)}")
