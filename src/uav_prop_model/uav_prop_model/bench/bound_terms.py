"""Where the forecast bounds' width comes from, term by term, against the truth (issue 13; no ROS).

The time-to-reserve sigma (:mod:`uav_prop_model.forecast.uncertainty`) is the sum of terms
of var(dQ) / I^2: the charge (SOC) error, the capacity error, the resistance error, their
correlations and the load, plus the numerical floor (dt/2)^2. For every forecast of the
plan estimators this diagnostic records

* each term's share of sigma_T^2 (mean over the forecasts) and the coverage the bound would
  have without it (ablation: what the term buys);
* for a truth of the filter's own circuit (``gong``: every prior draw, the ``*_nominal``,
  ``*_fade``, ``*_plus30`` scenarios ...) the TRUE error of each source against the sigma
  the bounds give it, as an RMS z-score (1 = calibrated, << 1 = that term is too wide):
  the usable charge above the reserve Q (truth: k_c C_max (SOC - reserve) of the truth pack;
  its sigma the charge + capacity + correlation terms), the capacity alone (true k_c over
  the estimate's), the resistance alone (true R_dc over the estimate's) and the charge error
  once the capacity's share Q e_c is taken out;
* the PIT histogram of the time and the coverage.

    python -m uav_prop_model.bench.bound_terms --filter adaptive --n 8
    python -m uav_prop_model.bench.bound_terms --scenarios dynamic_nominal,dynamic_real_pack
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from ..forecast import uncertainty as unc
from .plan_aware import PLAN_EST, PLAN_FIXED_EST, run_forecasts

__all__ = ["TERMS", "TermLog", "run_terms"]

TERMS = ("charge", "capacity", "resistance", "charge_capacity", "charge_resistance",
         "capacity_resistance", "load", "dt_floor")


def _time_terms(out) -> dict[str, float] | None:
    """sigma_T^2's terms [s^2] of one forecast (None when it has no finite bound)."""
    src, traj = out.sources, out.trajectory
    if src is None or traj is None:
        return None
    i = traj.limit_current_a
    if not (i > 0.0) or not math.isfinite(traj.limit_charge_c):
        return None
    t = {k: v / i ** 2 for k, v in src.charge_var_terms(out.usable_c,
                                                         traj.limit_charge_c).items()}
    t["dt_floor"] = (0.5 * src.dt_s) ** 2
    return t


class TermLog:
    """Per-estimator collection of the terms, the truths and the source z-scores."""

    def __init__(self, params, coverage: float = unc.NOMINAL_COVERAGE):
        self.c0 = params.c_max_c                 # the configured pack's C_max [C]
        from ..battery.circuit import BatteryCircuit
        self.r0 = BatteryCircuit(params).dc_resistance_ohm(0.5)
        self.coverage = coverage
        self.rows: dict[str, list] = {}
        self.truth_pack = None                   # (k_c, k_r) of a gong truth, else None
        self.scenario = ""

    def observe(self, name: str, out, bat, truth: dict) -> None:
        if name not in (PLAN_EST, PLAN_FIXED_EST) or not out.valid:
            return
        terms = _time_terms(out)
        if terms is None:
            return
        row = {"terms": terms, "pred": out.time_to_reserve_s, "sig": out.time_to_reserve_sigma_s,
               "true": truth["remaining_s"], "lo": out.time_to_reserve_lower_s,
               "hi": out.time_to_reserve_upper_s, "scenario": self.scenario,
               "load_rel": out.load_rel_sigma}
        if out.power_w > 0.0 and out.load_rel_sigma > 0.0:   # any truth: its power demand
            row["z_l"] = (truth["mean_power_w"] / out.power_w - 1.0) / out.load_rel_sigma
        if self.truth_pack is not None:
            kc, kr = self.truth_pack
            src = out.sources
            kc_est = bat.circuit.params.c_max_c / self.c0
            kr_est = bat.circuit.dc_resistance_ohm(0.5) / self.r0
            q_true = kc * self.c0 * (truth["soc"] - self.reserve)
            e_c = kc / kc_est - 1.0
            t = src.charge_var_terms(out.usable_c, 0.0)
            sig_q = math.sqrt(max(t["charge"] + t["capacity"] + t["charge_capacity"], 0.0))
            row["z_Q"] = (q_true - out.usable_c) / sig_q if sig_q > 0 else math.nan
            row["z_c"] = e_c / src.capacity_rel if src.capacity_rel > 0 else math.nan
            row["z_r"] = (kr / kr_est - 1.0) / src.resistance_rel \
                if src.resistance_rel > 0 else math.nan
            row["z_q"] = (q_true - out.usable_c - out.usable_c * e_c) / src.sigma_qb_c \
                if src.sigma_qb_c > 0 else math.nan
        self.rows.setdefault(name, []).append(row)

    def summary(self, by_scenario: bool = False) -> dict:
        """Per estimator (and scenario, ``by_scenario``): shares, ablations, z-scores."""
        groups: dict = {}
        for name, rows in self.rows.items():
            for r in rows:
                key = (name, r["scenario"]) if by_scenario else name
                groups.setdefault(key, []).append(r)
        res = {}
        z = unc.z_of(self.coverage)
        for name, rows in groups.items():
            var = np.array([sum(r["terms"].values()) for r in rows])
            share = {k: float(np.mean([r["terms"][k] for r in rows] / var)) for k in TERMS}
            logerr = np.array([math.log(r["true"] / r["pred"]) if r["pred"] > 0.0
                               else math.inf for r in rows])
            pred = np.array([r["pred"] for r in rows])

            def cover_without(drop):
                sig = np.sqrt(np.maximum(
                    [sum(v for k, v in r["terms"].items() if k not in drop) for r in rows],
                    0.0))
                s = np.array([unc.log_sigma(p, g) for p, g in zip(pred, sig)])
                return float(np.mean(np.abs(logerr) <= z * s))

            true = np.array([r["true"] for r in rows])
            lo = np.array([r["lo"] for r in rows])
            hi = np.array([r["hi"] for r in rows])
            sig_t = np.array([r["sig"] for r in rows])
            out = {"points": len(rows), "coverage": cover_without(()),
                   "miss_low": float(np.mean(true < lo)), "miss_high": float(np.mean(true > hi)),
                   "gauss_coverage": float(np.mean(np.abs(true - pred) <= z * sig_t)),
                   "gauss_miss_low": float(np.mean(true < pred - z * sig_t)),
                   "share": share,
                   "coverage_without": {k: cover_without((k,)) for k in TERMS},
                   "log_err_rms": float(np.sqrt(np.mean(logerr ** 2))),
                   "log_sigma_rms": float(np.sqrt(np.mean(
                       [unc.log_sigma(r["pred"], r["sig"]) ** 2 for r in rows]))),
                   "pit_hist": np.histogram([unc.pit_time(r["true"], r["pred"], r["sig"])
                                             for r in rows], bins=10,
                                            range=(0.0, 1.0))[0].tolist()}
            out["load_rel_mean"] = float(np.mean([r["load_rel"] for r in rows]))
            for key in ("z_Q", "z_c", "z_r", "z_q", "z_l"):
                v = np.array([r[key] for r in rows if key in r], float)
                v = v[np.isfinite(v)]
                if v.size:
                    out[key + "_rms"] = float(np.sqrt(np.mean(v ** 2)))
                    out[key + "_mean"] = float(np.mean(v))
            res[name] = out
        return res


def run_terms(scenarios, log=print, by_scenario: bool = False) -> dict:
    """Run the plan estimators on ``scenarios`` and summarise the terms (module docstring)."""
    from ..battery.chemistry import BatteryParams
    from ..filters import EstimatorConfig
    from ..propulsion.powertrain import Powertrain
    from .settings import load_bench_config
    from .scenarios import RESERVE_SOC, mission_profile

    params = BatteryParams.from_yaml()
    ekf_cfg = EstimatorConfig.from_yaml()
    bs, adaptive_cfg, _ = load_bench_config()
    powertrain = Powertrain.from_config()
    tl = TermLog(params)
    tl.reserve = RESERVE_SOC
    profiles = {}
    for scn in scenarios:
        tl.scenario = scn.name
        tl.truth_pack = (scn.capacity_scale, scn.resistance_scale) if scn.truth == "gong" \
            else None
        prof = profiles.setdefault(scn.mission, mission_profile(scn.mission))
        run_forecasts(scn, params, prof, bs, ekf_cfg, adaptive_cfg, powertrain,
                      with_pnr=False, observe=tl.observe)
        log(f"  {scn.name}: {scn.description}")
    if by_scenario:
        for (name, scn), o in tl.summary(by_scenario=True).items():
            zs = " ".join(f"{k} {o[k + '_rms']:.2f}" for k in ("z_Q", "z_q", "z_c", "z_r",
                                                                "z_l") if k + "_rms" in o)
            zs += f" load_rel {o['load_rel_mean']:.3f}"
            log(f"  {scn:28s} {name:20s} cover {100 * o['coverage']:5.1f} %  rms log err "
                f"{o['log_err_rms']:.4f} sigma {o['log_sigma_rms']:.4f}  {zs}")
    res = tl.summary()
    for name, o in res.items():
        log(f"{name}: {o['points']} forecasts, coverage {100 * o['coverage']:.1f} % (below "
            f"{100 * o['miss_low']:.1f}, above {100 * o['miss_high']:.1f}; a Gaussian interval "
            f"{100 * o['gauss_coverage']:.1f}, below {100 * o['gauss_miss_low']:.1f}), "
            f"PIT {' '.join(map(str, o['pit_hist']))}; rms log error {o['log_err_rms']:.4f} "
            f"vs rms log sigma {o['log_sigma_rms']:.4f}")
        log("  term                 share of sigma_T^2   coverage without it")
        for k in TERMS:
            log(f"  {k:20s} {100 * o['share'][k]:8.1f} %        "
                f"{100 * o['coverage_without'][k]:6.1f} %")
        zs = [f"{k} {o[k + '_rms']:.2f} (mean {o[k + '_mean']:+.2f})"
              for k in ("z_Q", "z_q", "z_c", "z_r", "z_l") if k + "_rms" in o]
        zs.append(f"mean load sigma {o['load_rel_mean']:.3f}")
        if zs:
            log("  true source error / its sigma, rms: " + "; ".join(zs))
    return res


def main(argv=None) -> None:
    from ..battery.chemistry import BatteryParams
    from ..filters import EstimatorConfig
    from .prior_draws import draw_scenarios
    from .settings import load_bench_config
    from .scenarios import all_scenarios, plan_scenarios

    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.bound_terms",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--filter", choices=("adaptive", "fixed"), default="adaptive",
                    help="prior draws of this filter's priors")
    ap.add_argument("--n", type=int, default=8, help="number of packs drawn")
    ap.add_argument("--mission", default="dynamic")
    ap.add_argument("--scenarios", default=None,
                    help="comma-separated bench scenarios instead of prior draws")
    ap.add_argument("--per-scenario", action="store_true", help="a line per scenario too")
    a = ap.parse_args(argv)
    if a.scenarios:
        want = [s.strip() for s in a.scenarios.split(",") if s.strip()]
        known = {s.name: s for s in all_scenarios() + plan_scenarios()}
        unknown = sorted(set(want) - set(known))
        if unknown:
            raise SystemExit(f"unknown scenario(s): {unknown}")
        scns = [known[n] for n in want]
    else:
        _, adaptive_cfg, _ = load_bench_config()
        scns = draw_scenarios(a.filter, a.n, a.mission, EstimatorConfig.from_yaml(),
                              adaptive_cfg, BatteryParams.from_yaml())
    run_terms(scns, by_scenario=a.per_scenario)


if __name__ == "__main__":
    main()
