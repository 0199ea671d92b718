"""Run the benchmark: scenarios x estimators, metrics, speed, results.json, table, docs.

Metrics per scenario and estimator (``results[<scenario>][<estimator>]``):

* ``soc_rmse``: RMS of SOC_est - SOC_true [fraction] over every 10 Hz sample from 120 s
  until the truth reaches the reserve (the ProgPy UKF's estimate is held between its updates).
* ``endurance_err_median`` / ``endurance_err_p90`` (headline): |predicted - true| / true
  remaining time, predicted = what the estimator would tell the operator
  (``operator_remaining_s``), evaluated every ``eval_period_s`` from 300 s while the true
  remaining time is at least ``min_true_remaining_s`` (the relative error is
  ill-conditioned in the last minute). True remaining = t_reserve - t, t_reserve = when the
  truth SOC reaches 0.2 (the truth keeps flying at the last segment's power past the mission
  end if needed). Ours, open loop, coulomb counting, ProgPy UKF: the estimator node's method
  -- constant-power discharge of the circuit from the estimator's state
  (``battery.endurance.endurance_quasi_steady``) at the node's endurance power
  (``forecast.endurance_power.EndurancePower`` with the powertrain, node defaults: level-flight
  power at the present airspeed/altitude solved every ``OUTPUT_PERIOD_S`` with the estimator's
  state, low-passed with ``ENDURANCE_POWER_TAU_S``); PX4-style: (SOC - 0.2) C / I_avg(50 s).
  This includes the load-forecast error (a present-load method cannot foresee the dynamic
  mission's 22 m/s return).
* ``endurance_err_median_common_load`` / ``endurance_err_p90_common_load``: battery
  estimation alone -- ONE load forecast common to all estimators: the planned current
  profile of the mission (nominal powertrain simulation; after its end, its last current)
  consumes the estimator's remaining usable charge (SOC_est - 0.2) x C_est from now on; the
  predicted time is when it is used up. (C_est: configured 26 400 C, the adaptive filter's
  k_c x 26 400 C, ProgPy's CMax.) For the nominal pack this is ~0 by construction.
* ``voltage_rmse_v``: one-step-ahead predicted terminal voltage vs the measured one [V]
  (after 120 s; NaN for coulomb counting, which has no voltage model; PX4-style: its RLS
  prediction OCV - R I; ProgPy UKF: at its 1 Hz updates).
* ``cpu_us_per_update``: median over 100-sample blocks of (block wall time / updates in it),
  an update being one sample for the 10 Hz estimators and one 1 Hz estimate for the UKF.
  ``cpu_us_per_flight_s`` = CPU per second of flight.
"""
from __future__ import annotations

import gc
import json
import math
import statistics
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from ..filters import AdaptiveConfig, EstimatorConfig
from ..report.metrics import json_safe
from .estimators import ESTIMATOR_NAMES, UkfSettings, build_estimators
from .plan_aware import run_forecasts
from .settings import BenchSettings, load_bench_config
from .speed import measure_speed
from .scenarios import (DT_S, RESERVE_SOC, all_scenarios, estimator_params, mission_profile,
                        plan_scenarios, simulate_truth)

ENDURANCE_POWER_TAU_S = 30.0   # estimator node defaults (estimation/estimator_params.py PARAMS
OUTPUT_PERIOD_S = 0.5          # endurance_power_tau_s, output_period_s)

TARGETS = {
    "soc_rmse_max": 0.01,
    "endurance_err_median_max": 0.03,
    "endurance_vs_px4_factor_min": 3.0,
    "cpu_vs_ukf_factor_min": 10.0,
    "ekf_us_max": 30.0,      # issue 25: the default filter's step (adapt_parameters: true)
    "solve_us_max": 100.0,
    "mission_x_realtime_min": 5000.0,
}


# ---- one scenario -------------------------------------------------------------------------------
def _forecast_times(cum_q: np.ndarray, k: int, q_rem: float, dt: float) -> float:
    """Time [s] for the planned current from sample k to consume q_rem [C]."""
    if q_rem <= 0.0:
        return 0.0
    target = cum_q[k] + q_rem
    j = int(np.searchsorted(cum_q, target))
    if j >= len(cum_q):
        return math.inf
    q0, q1 = cum_q[j - 1], cum_q[j]
    return ((j - 1) + (target - q0) / (q1 - q0) - k) * dt


def run_scenario(scn, params: BatteryParams, profile: dict, ekf_cfg: EstimatorConfig,
                 adaptive_cfg: AdaptiveConfig, ukf: UkfSettings, bs: BenchSettings,
                 names=ESTIMATOR_NAMES, max_duration_s: float | None = None,
                 keep_traces: bool = False, powertrain=None) -> dict:
    if powertrain is None:
        from ..propulsion.powertrain import Powertrain
        powertrain = Powertrain.from_config()
    fl = _Flight(scn, params, profile, bs, max_duration_s)
    circuit = BatteryCircuit(estimator_params(scn, params))
    ests = build_estimators(circuit, ekf_cfg, adaptive_cfg, ukf, scn.assumed_soc0, names)
    out = {}
    traces = {}
    for name, e in ests.items():
        run = _fly_estimator(name, e, fl, powertrain, bs)
        out[name] = _estimator_metrics(name, e, run, fl, bs)
        if keep_traces:
            traces[name] = {"soc": run["soc"], "vpred": run["vpred"]}
    data = fl.data
    meta = {"t_reserve_s": fl.t_res, "samples": fl.n, "duration_s": float(fl.t[-1]),
            "mission_duration_s": data["mission_duration_s"],
            "truth_extended_past_mission": bool(data["extended_past_mission"]),
            "endurance_eval_points": len(fl.eval_k), "seed": scn.seed,
            "description": scn.description}
    if keep_traces:
        meta["traces"] = traces
        meta["truth"] = data
    return {"estimators": out, "meta": meta}


class _Flight:
    """One scenario's truth and measured samples, the plan's flight condition and current
    (the common load forecast), and the evaluation points, shared by all estimators."""

    def __init__(self, scn, params: BatteryParams, profile: dict, bs: BenchSettings,
                 max_duration_s: float | None):
        data = self.data = simulate_truth(scn, params, profile)
        self.t_res = data["t_reserve_s"]
        n = len(data["t_s"])
        if max_duration_s is not None:
            n = min(n, int(round(max_duration_s / DT_S)) + 1)
        self.n = n
        self.t = data["t_s"][:n]
        # plain Python floats: numpy scalars would slow every estimator's float arithmetic
        self.im = data["current_meas_a"][:n].tolist()
        self.vm = data["voltage_meas_v"][:n].tolist()
        self.vm_arr = np.array(self.vm)
        self.soc_true = data["soc_true"][:n]
        # planned current profile (common forecast), extended at its last value
        i_plan = profile["current_a"]
        tail = np.full(int(6 * 3600 / DT_S), i_plan[-1])
        self.cum_q = np.concatenate([[0.0], np.cumsum(np.concatenate([i_plan, tail]) * DT_S)])
        # flight condition of the plan (held at its last value past the mission end), for
        # the node's level-flight endurance power; measured V x I as the "actual" power
        self.n_plan = len(profile["airspeed_mps"])
        self.v_air = profile["airspeed_mps"].tolist()
        self.alt = profile["altitude_m"].tolist()
        self.p_meas = [self.vm[k] * self.im[k] for k in range(n)]
        self.t_l = self.t.tolist()
        self.eval_k = bs.eval_points(self.t, self.t_res)
        self.true_rem = {k: self.t_res - self.t[k] for k in self.eval_k}


def _fly_estimator(name: str, e, fl: _Flight, powertrain, bs: BenchSettings) -> dict:
    """Every sample through estimator ``e``, timed in blocks of ``eval_period_s``; at the
    evaluation points its common-load and operator-facing predictions."""
    from ..forecast.endurance_power import EndurancePower

    n, im, vm, t_l = fl.n, fl.im, fl.vm, fl.t_l
    out_every = max(1, int(round(OUTPUT_PERIOD_S / DT_S)))
    block = int(round(bs.eval_period_s / DT_S))
    eval_set = set(fl.eval_k)
    soc = np.empty(n)
    vpred = np.full(n, np.nan)
    blocks_us = []
    pred, pred_op = [], []
    step = e.step
    ep = EndurancePower(powertrain, ENDURANCE_POWER_TAU_S)
    uses_power = name != "px4_style"
    k = 0
    while k < n:
        k1 = min(k + block, n)
        u0 = e.updates
        t0 = time.perf_counter()
        for j in range(k, k1):
            vpred[j] = step(im[j], vm[j], DT_S)
            soc[j] = e.soc
        el = time.perf_counter() - t0
        du = e.updates - u0
        if du > 0 and k1 - k == block:
            blocks_us.append(el / du * 1e6)
        if uses_power:   # the node's endurance power (not timed: not the estimator)
            for j in range(k, k1):
                ep.update_actual(fl.p_meas[j], t_l[j])
                if j % out_every == 0:
                    jj = min(j, fl.n_plan - 1)
                    ep.update_flight(fl.v_air[jj], fl.alt[jj], e.nominal_state(), t_l[j])
        kk = k1 - 1
        if kk in eval_set:
            q_rem = max(e.soc - RESERVE_SOC, 0.0) * e.capacity_c
            pred.append(_forecast_times(fl.cum_q, kk, q_rem, DT_S))
            p_nom = ep.powers(True)[0] if uses_power else math.nan
            try:
                pred_op.append(e.operator_remaining_s(RESERVE_SOC, p_nom, math.nan))
            except Exception:  # a failed prediction counts as 0 s
                pred_op.append(0.0)
        k = k1
    return {"soc": soc, "vpred": vpred, "blocks_us": blocks_us, "pred": pred,
            "pred_op": pred_op}


def _estimator_metrics(name: str, e, run: dict, fl: _Flight, bs: BenchSettings) -> dict:
    """The metrics of the module docstring for one estimator's run."""
    t, soc, pred, pred_op = fl.t, run["soc"], run["pred"], run["pred_op"]
    tr = np.array([fl.true_rem[kk] for kk in fl.eval_k])  # eval points are block ends
    m = t >= bs.soc_rmse_start_s
    err_soc = soc[m] - fl.soc_true[m]
    vp = run["vpred"][m]
    vmask = np.isfinite(vp)
    v_rmse = float(np.sqrt(np.mean((vp[vmask] - fl.vm_arr[m][vmask]) ** 2))) if vmask.any() \
        else math.nan
    rel = np.abs(np.array(pred) - tr) / tr if len(pred) == len(tr) and len(tr) else \
        np.array([])
    relo = np.abs(np.nan_to_num(np.array(pred_op, float), nan=0.0) - tr) / tr \
        if len(pred_op) == len(tr) and len(tr) else np.array([])
    blocks_us = run["blocks_us"]
    cpu = statistics.median(blocks_us) if blocks_us else math.nan
    ups = e.updates / max(t[-1], DT_S)
    res = {
        "soc_rmse": float(np.sqrt(np.mean(err_soc ** 2))) if m.any() else math.nan,
        "soc_err_final": float(soc[-1] - fl.soc_true[-1]),
        "endurance_err_median": float(np.median(relo)) if relo.size else math.nan,
        "endurance_err_p90": float(np.percentile(relo, 90)) if relo.size else math.nan,
        "endurance_err_median_common_load": float(np.median(rel)) if rel.size else math.nan,
        "endurance_err_p90_common_load": float(np.percentile(rel, 90)) if rel.size
        else math.nan,
        "voltage_rmse_v": v_rmse,
        "cpu_us_per_update": cpu,
        "cpu_us_per_flight_s": cpu * ups if math.isfinite(cpu) else math.nan,
        "updates": int(e.updates),
        "update_rate_hz": ups,
    }
    if name == "uav_prop_ekf_adaptive":
        res["capacity_scale_final"] = e.f.capacity_scale
        res["resistance_scale_final"] = e.f.resistance_scale
    return res


# ---- the whole bench ----------------------------------------------------------------------------
def run_bench(out_dir: Path, quick: bool = False, log=print, progress=None,
              only: list[str] | None = None) -> dict:
    """``progress``: called as ``progress(steps_done, steps)`` after each scenario and once
    at the end (the speed is measured first, before the scenarios fill the heap). ``only``:
    scenario names to run (all if None; an unknown name is a ValueError listing the known
    ones)."""
    t_start = time.perf_counter()
    params = BatteryParams.from_yaml()
    ekf_cfg = EstimatorConfig.from_yaml()
    bs, adaptive_cfg, ukf = load_bench_config()
    if quick:
        scns = all_scenarios(missions=("docile",), variants=("nominal", "sensor_noise_bias"))
        max_dur = 420.0
    else:
        scns = all_scenarios() + plan_scenarios()
        max_dur = None
    if only is not None:
        known = {s.name for s in all_scenarios() + plan_scenarios()}
        unknown = sorted(set(only) - known)
        if unknown:
            raise ValueError(f"unknown scenario(s) {unknown}; known: {sorted(known)}")
        scns = [s for s in all_scenarios() + plan_scenarios() if s.name in only]
    from ..propulsion.powertrain import Powertrain

    powertrain = Powertrain.from_config()
    profiles = {}
    results, meta = {}, {}
    step = progress or (lambda done, total: None)
    # Speed first, in a small heap: measured after the scenarios, the processor's figure
    # fell from ~370x to 34x because every garbage collection then walked the bench's
    # accumulated results; a node runs in a process of its own.
    docile = all_scenarios(missions=("docile",), variants=("nominal",))[0]
    profiles["docile"] = mission_profile("docile")     # the scenarios reuse it
    docile_nominal = simulate_truth(docile, params, profiles["docile"],
                                    max_duration_s=max_dur)
    gc.collect()
    speed = measure_speed(params, ekf_cfg, adaptive_cfg, docile_nominal, quick)
    del docile_nominal
    for k, scn in enumerate(scns):
        if scn.mission not in profiles:
            profiles[scn.mission] = mission_profile(scn.mission)
        t0 = time.perf_counter()
        r = run_scenario(scn, params, profiles[scn.mission], ekf_cfg, adaptive_cfg, ukf, bs,
                         max_duration_s=max_dur, powertrain=powertrain)
        results[scn.name] = r["estimators"]
        # plan-aware and learnt-load forecasts (bench/plan_aware.py)
        results[scn.name].update(run_forecasts(scn, params, profiles[scn.mission], bs, ekf_cfg,
                                               adaptive_cfg, powertrain,
                                               max_duration_s=max_dur))
        meta[scn.name] = r["meta"]
        log(f"  {scn.name:28s} {time.perf_counter() - t0:6.1f} s  "
            f"(truth reserve at {r['meta']['t_reserve_s']:.0f} s)")
        step(k + 1, len(scns) + 1)
    step(len(scns) + 1, len(scns) + 1)
    wall = time.perf_counter() - t_start
    doc = {
        "schema": "uav_prop bench v1",
        "quick": quick,
        "results": results,
        "speed": speed,
        "scenarios": meta,
        "targets": TARGETS,
        "assessment": assess(results, speed),
        "settings": {"bench": asdict(bs), "adaptive_estimator": adaptive_cfg.as_dict(),
                     "progpy_ukf": asdict(ukf), "estimator_yaml": asdict(ekf_cfg),
                     "dt_s": DT_S, "reserve_soc": RESERVE_SOC,
                     "noise_tuned_on": bs.tuning_scenario},
        "wall_time_s": wall,
        "python": sys.version.split()[0],
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    # strict JSON: a figure that does not exist (NaN, e.g. coulomb counting's voltage RMSE) or
    # is unbounded (Inf) is null
    (out_dir / "results.json").write_text(json.dumps(json_safe(doc), indent=1, allow_nan=False))
    table = format_table(results, speed)
    (out_dir / "table.txt").write_text(table)
    return doc


def assess(results: dict, speed: dict) -> dict:
    """Targets vs measured values for uav_prop_ekf (and the adaptive variant)."""
    T = TARGETS
    out = {}
    for est in ("uav_prop_ekf", "uav_prop_ekf_adaptive"):
        rows = {}
        for scn, r in results.items():
            me, px, uk = r[est], r["px4_style"], r["progpy_ukf"]
            ratio_px4 = px["endurance_err_median"] / me["endurance_err_median"] \
                if me["endurance_err_median"] > 0 else math.inf
            cpu_ratio = uk["cpu_us_per_update"] / me["cpu_us_per_update"]
            rows[scn] = {
                "soc_rmse_ok": me["soc_rmse"] <= T["soc_rmse_max"],
                "endurance_median_ok": me["endurance_err_median"] <= T["endurance_err_median_max"],
                "endurance_vs_px4_factor": ratio_px4,
                "endurance_vs_px4_ok": ratio_px4 >= T["endurance_vs_px4_factor_min"],
                "cpu_vs_ukf_factor": cpu_ratio,
                "cpu_vs_ukf_ok": cpu_ratio >= T["cpu_vs_ukf_factor_min"]
                and me["soc_rmse"] <= uk["soc_rmse"],
            }
        out[est] = rows
    out["speed"] = {
        "ekf_us_ok": speed["ekf_adaptive_us"] <= T["ekf_us_max"],   # the default filter
        "solve_us_ok": speed["solve_us"] <= T["solve_us_max"],
        "mission_x_realtime_ok": speed["mission_x_realtime"] >= T["mission_x_realtime_min"],
    }
    return out


ABBREV = {"uav_prop_ekf": "ekf", "uav_prop_ekf_adaptive": "ekf_adapt",
          "uav_prop_plan": "plan", "uav_prop_learnt_load": "learnt",
          "paper_open_loop": "open_loop", "coulomb_counting": "coulomb",
          "px4_style": "px4", "progpy_ukf": "ukf"}


def _f(v, fmt):
    return "   nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def format_table(results: dict, speed: dict) -> str:
    lines = []
    hdr = (f"{'scenario':28s} {'estimator':10s} {'SOC rmse%':>9s} {'end med%':>8s} "
           f"{'end p90%':>8s} {'cl med%':>8s} {'cl p90%':>8s} {'V rmse mV':>9s} {'us/upd':>8s}")
    lines.append(hdr)
    lines.append("-" * len(hdr))
    for scn, r in results.items():
        for est, m in r.items():
            lines.append(
                f"{scn:28s} {ABBREV.get(est, est):10s} {_f(100 * m['soc_rmse'], '9.2f')} "
                f"{_f(100 * m['endurance_err_median'], '8.2f')} "
                f"{_f(100 * m['endurance_err_p90'], '8.2f')} "
                f"{_f(100 * m['endurance_err_median_common_load'], '8.2f')} "
                f"{_f(100 * m['endurance_err_p90_common_load'], '8.2f')} "
                f"{_f(1000 * m['voltage_rmse_v'], '9.1f')} {_f(m['cpu_us_per_update'], '8.1f')}")
        lines.append("")
    s = speed
    lines.append(f"speed: solve_us {s['solve_us']:.1f} (target <= 100) | ekf_us {s['ekf_us']:.1f} "
                 f"| adaptive (default) ekf_us {s['ekf_adaptive_us']:.1f} "
                 f"(<= {TARGETS['ekf_us_max']:g}) | "
                 "mission_x_realtime "
                 f"{s['mission_x_realtime']:.0f} (>= 5000; {s['mission_x_realtime_code_path']}) "
                 f"| BatteryEKF alone {s['mission_x_realtime_battery_ekf']:.0f}")
    return "\n".join(lines) + "\n"
