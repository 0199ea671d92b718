"""Is the published SOC sigma honest? |SOC error| <= 2 sigma on every bench scenario.

    python -m uav_prop_model.bench.sigma_coverage [--only docile] [--json out/x.json]
        [--calibration-std-v 0.02] [--max-duration S] [--filters uav_prop_ekf]

For each bench scenario (``bench.scenarios.all_scenarios``: the simulated truth with its own
pack, sensors and initial-SOC error) our two filters (``uav_prop_ekf`` = BatteryEKF,
``uav_prop_ekf_adaptive`` = AdaptiveBatteryEKF, as the bench builds them) are stepped on the
measured samples; at every output (0.5 s, as the node) the error against the true SOC is
compared with

* ``filter``: the filter's own SOC sigma,
* ``published``: what the estimator node publishes: ``faults.published_soc_sigma``, the very
  function ``PackFilter.soc_sigma`` (estimation/pack_filter.py) calls (the filter's sigma,
  which holds its NIS-mismatch floor and the fixed filter's consider terms, with the
  voltage-calibration floor ``faults.soc_sigma_floor`` at ``voltage_calibration_std_v``),
  and the SOC and sigma as the node shows them under discharge
  (:mod:`~uav_prop_model.estimation.discharge_hold`); test_fixed_sigma checks it
  against EstimatorProcessor's EnduranceEstimate.soc_std sample by sample.

Printed per scenario and filter: the share of outputs with |error| <= 2 sigma (all outputs,
and only those the node would flag valid: sigma <= 0.05), the median |error|/sigma. Target
(issue 12): >= 90 % on every scenario. Reports, does not tune anything.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from ..filters import EstimatorConfig
from .estimators import build_estimators
from .settings import load_bench_config
from .scenarios import (DT_S, all_scenarios, estimator_params, mission_profile,
                               simulate_truth)
from ..estimation.discharge_hold import DischargeHold
from ..estimation.estimator_params import PARAMS as NODE_PARAMS
from ..estimation.fault_checks import published_soc_sigma

FILTERS = ("uav_prop_ekf", "uav_prop_ekf_adaptive")
OUTPUT_PERIOD_S = 0.5
MAX_VALID_SOC_STD = 0.05
TARGET = 0.9


def coverage(err: np.ndarray, sig: np.ndarray) -> dict:
    z = np.abs(err) / np.maximum(sig, 1e-12)
    ok = sig <= MAX_VALID_SOC_STD
    return {"outputs": int(z.size), "within_2sigma": float(np.mean(z <= 2.0)) if z.size
            else math.nan,
            "valid_outputs": int(ok.sum()),
            "within_2sigma_valid": float(np.mean(z[ok] <= 2.0)) if ok.any() else math.nan,
            "median_err_over_sigma": float(np.median(z)) if z.size else math.nan,
            "max_abs_err": float(np.max(np.abs(err))) if z.size else math.nan}


def series(scn, filters=FILTERS, calibration_std_v: float = 0.02,
           max_duration_s: float | None = None, ekf_cfg: EstimatorConfig | None = None,
           profile: dict | None = None) -> dict:
    """Per filter name: arrays ``k`` (sample index, every output period), ``t_s``, ``soc``
    (as the node shows it), ``sigma_filter``, ``sigma_published`` (faults.published_soc_sigma
    and the node's discharge hold), ``soc_true``; and
    ``data`` (the simulated truth and measurements) under the key ``"_data"``."""
    params = BatteryParams.from_yaml()
    circuit = BatteryCircuit(estimator_params(scn, params))
    ekf_cfg = EstimatorConfig.from_yaml() if ekf_cfg is None else ekf_cfg
    _bs, acfg, ukf = load_bench_config()
    ocv = circuit.ocv_at_soc_v
    every = int(round(OUTPUT_PERIOD_S / DT_S))
    profile = mission_profile(scn.mission) if profile is None else profile
    data = simulate_truth(scn, params, profile, max_duration_s=max_duration_s)
    im, vm = data["current_meas_a"].tolist(), data["voltage_meas_v"].tolist()
    out: dict = {"_data": data}
    for name, e in build_estimators(circuit, ekf_cfg, acfg, ukf, scn.assumed_soc0,
                                    filters).items():
        rows, hold = [], DischargeHold()
        for k in range(len(im)):
            e.step(im[k], vm[k], DT_S)
            if not e.f.initialized:
                continue
            hold.draw(im[k] * DT_S)
            if k % every == 0:
                cap = getattr(e.f, "usable_capacity_c", circuit.params.c_max_c)
                sp = published_soc_sigma(e.f, ocv, calibration_std_v)
                soc, sp = hold.show(
                    e.soc, sp, k * DT_S, discharging=im[k] >= ekf_cfg.rest_current_threshold_a,
                    valid=sp <= MAX_VALID_SOC_STD, started_s=0.0, capacity_c=cap,
                    tau_s=circuit.tau_s_s, release_s=NODE_PARAMS["soc_hold_rest_s"].default)
                rows.append((k, soc, e.f.soc_sigma, sp))
        k, soc, sf, sp = (np.array(c) for c in zip(*rows))
        k = k.astype(int)
        out[name] = {"k": k, "t_s": k * DT_S, "soc": soc, "sigma_filter": sf,
                     "sigma_published": sp, "soc_true": data["soc_true"][k]}
    return out


def run(only: str = "", calibration_std_v: float = 0.02, max_duration_s: float | None = None,
        log=print, filters=FILTERS) -> dict:
    profiles: dict = {}
    out: dict = {}
    for scn in all_scenarios():
        if only and only not in scn.name:
            continue
        t0 = time.perf_counter()
        if scn.mission not in profiles:
            profiles[scn.mission] = mission_profile(scn.mission)
        ser = series(scn, filters, calibration_std_v, max_duration_s,
                     profile=profiles[scn.mission])
        res = {}
        for name in filters:
            r = ser[name]
            err = r["soc"] - r["soc_true"]
            res[name] = {"filter": coverage(err, r["sigma_filter"]),
                         "published": coverage(err, r["sigma_published"])}
        out[scn.name] = res
        log(f"  {scn.name:28s} " + "  ".join(
            f"{n}: {r['filter']['within_2sigma']:.0%}/{r['published']['within_2sigma']:.0%}"
            for n, r in res.items()) + f"  ({time.perf_counter() - t0:.0f} s)")
    return out


def format_table(res: dict) -> str:
    rows = ["| scenario | filter | within 2 sigma: filter sigma (valid only) | published "
            "sigma (valid only) | median abs(err)/sigma filter / published | max abs(err) |",
            "|---|---|---|---|---|---|"]
    for scn, by in res.items():
        for name, r in by.items():
            f, p = r["filter"], r["published"]
            rows.append(f"| {scn} | {name} | {f['within_2sigma']:.1%} "
                        f"({f['within_2sigma_valid']:.1%}) | {p['within_2sigma']:.1%} "
                        f"({p['within_2sigma_valid']:.1%}) | {f['median_err_over_sigma']:.2f} / "
                        f"{p['median_err_over_sigma']:.2f} | {f['max_abs_err']:.3f} |")
    return "\n".join(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.sigma_coverage",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="", help="scenarios whose name contains this")
    ap.add_argument("--calibration-std-v", type=float, default=0.02,
                    help="voltage calibration 1-sigma of the published floor [V]")
    ap.add_argument("--max-duration", type=float, default=None, metavar="S")
    ap.add_argument("--json", default="")
    ap.add_argument("--filters", default=",".join(FILTERS),
                    help=f"comma-separated subset of {','.join(FILTERS)}")
    a = ap.parse_args(argv)
    filters = tuple(f for f in a.filters.split(",") if f)
    bad = [f for f in filters if f not in FILTERS]
    if bad or not filters:
        ap.error(f"--filters: unknown {bad or 'empty'}; choose from {', '.join(FILTERS)}")
    res = run(a.only, a.calibration_std_v, a.max_duration, filters=filters)
    print(format_table(res))
    miss = [(s, n) for s, by in res.items() for n, r in by.items()
            if not r["published"]["within_2sigma"] >= TARGET]
    print(f"target |error| <= 2 sigma in >= {TARGET:.0%} of outputs: "
          + ("met on every scenario" if not miss else
             f"missed on {len(miss)} of {sum(len(b) for b in res.values())} (scenario, "
             f"filter): " + ", ".join(f"{s}/{n}" for s, n in miss)))
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
