"""Are the forecast bounds calibrated over the packs their priors describe? (issue 13; no ROS)

A bench scenario is ONE pack. Where it sits at the filter's prior mean (every ``*_nominal``:
the truth is battery.yaml's pack, no sensor offset), the battery part of the forecast sigma
-- the capacity the filter has not learnt yet, the voltage offset it cannot tell from SOC --
is a prior the truth does not exercise, and a bound that keeps that promise over-covers
there (100 %). Its 90 % is a statement about the packs the priors describe. This module
checks exactly that: ``n`` truth packs drawn from the filter's own stated priors, each flown
on one mission with the filter and its forecast (:func:`.plan_aware.run_forecasts`, the plan
estimators), and the coverage pooled over the draws.

Draws (seeded, reproducible), per filter, from what that filter assumes:

* ``adaptive`` (``AdaptiveBatteryEKF``): capacity k_c ~ N(1, ``initial_capacity_scale_sigma``),
  voltage-sensor offset ~ N(0, ``initial_voltage_bias_sigma_per_cell_v`` x cells), resistance
  k_r = exp(N(0, 0.3)) (inside its prior 1 +/- 1, which is deliberately wide);
* ``fixed`` (``BatteryEKF``): k_c ~ N(1, ``consider_capacity_rel_std``), k_r =
  exp(N(0, ``consider_resistance_rel_std``)); no voltage offset (the fixed filter has no such
  state: a draw it does not model would test the model, not its bounds).

    python -m uav_prop_model.bench.prior_draws --filter fixed --n 80 --mission dynamic

How many draws. One pack's error is one persistent offset through its flight (its capacity,
its sensor offset), so a pack is covered at nearly every point or at none: the pooled
coverage is in effect the fraction of ``n`` packs inside, with a binomial spread. The report
gives its 95 % Wilson interval over the ``n`` packs (12 draws all inside: 76-100 %, no
evidence of over-width), the misses below and above the bound (5 % each for a calibrated
central interval), and the RMS of z = ln(truth / forecast) / s over all forecasts (1 if the
log-normal sigma s is calibrated; it uses the size of every error, not just inside/outside).
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from ..battery.chemistry import BatteryParams
from ..filters import EstimatorConfig
from ..forecast import uncertainty as unc
from .plan_aware import PLAN_EST, PLAN_FIXED_EST, run_forecasts
from .settings import load_bench_config
from .scenarios import Scenario, Sensors, mission_profile

__all__ = ["draw_scenarios", "run_draws", "wilson_interval"]

K_R_LOG_SIGMA = 0.3


def draw_scenarios(filter_name: str, n: int, mission: str, ekf_cfg, adaptive_cfg,
                   params: BatteryParams, seed: int = 13) -> list[Scenario]:
    """``n`` truth packs from ``filter_name``'s priors (module docstring)."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        if filter_name == "adaptive":
            kc = rng.normal(1.0, adaptive_cfg.initial_capacity_scale_sigma)
            kr = math.exp(rng.normal(0.0, K_R_LOG_SIGMA))
            bv = rng.normal(0.0, adaptive_cfg.initial_voltage_bias_sigma_per_cell_v
                            * params.cells_series)
        elif filter_name == "fixed":
            kc = rng.normal(1.0, ekf_cfg.consider_capacity_rel_std)
            kr = math.exp(rng.normal(0.0, ekf_cfg.consider_resistance_rel_std))
            bv = 0.0
        else:
            raise ValueError(f"filter must be 'adaptive' or 'fixed', got {filter_name!r}")
        out.append(Scenario(name=f"{mission}_prior_{filter_name}_{i}", mission=mission,
                            variant="prior_draw", capacity_scale=float(kc),
                            resistance_scale=float(kr),
                            sensors=Sensors(voltage_bias_v=float(bv)),
                            description=f"k_c {kc:.3f}, k_r {kr:.2f}, offset {bv:+.3f} V"))
    return out


def run_draws(filter_name: str = "fixed", n: int = 80, mission: str = "dynamic",
              log=print) -> dict:
    """Coverage of the time to reserve and of the landing SOC per draw and pooled."""
    from ..propulsion.powertrain import Powertrain

    params = BatteryParams.from_yaml()
    ekf_cfg = EstimatorConfig.from_yaml()
    bs, adaptive_cfg, _ = load_bench_config()
    powertrain = Powertrain.from_config()
    profile = mission_profile(mission)
    est = PLAN_EST if filter_name == "adaptive" else PLAN_FIXED_EST
    rows, zs, side = [], [], []

    def observe(name, out, _bat, truth):
        if name != est or not math.isfinite(out.time_to_reserve_lower_s):
            return
        t, pred = truth["remaining_s"], out.time_to_reserve_s
        side.append(-1 if t < out.time_to_reserve_lower_s else
                    (1 if t > out.time_to_reserve_upper_s else 0))
        s = unc.log_sigma(pred, out.time_to_reserve_sigma_s)
        if pred > 0.0 and s > 0.0:
            zs.append(math.log(t / pred) / s)

    for scn in draw_scenarios(filter_name, n, mission, ekf_cfg, adaptive_cfg, params):
        t0 = time.perf_counter()
        r = run_forecasts(scn, params, profile, bs, ekf_cfg, adaptive_cfg, powertrain,
                          with_pnr=False, observe=observe)[est]
        rows.append((scn, r))
        log(f"  {scn.description:36s} time cover {100 * r['bound_coverage']:5.1f} %, error "
            f"median {100 * r['endurance_err_median']:5.1f} %; landing SOC cover "
            f"{100 * r.get('landing_soc_coverage', math.nan):5.1f} %  "
            f"({time.perf_counter() - t0:.0f} s)")
    w = np.array([r["eval_points"] for _, r in rows], float)
    cov = np.array([r["bound_coverage"] for _, r in rows], float)
    land = np.array([r.get("landing_soc_coverage", math.nan) for _, r in rows], float)
    ok = np.isfinite(land)
    pooled = {"filter": filter_name, "mission": mission, "draws": n,
              "time_coverage": float(np.sum(w * cov) / np.sum(w)),
              "landing_soc_coverage": float(np.sum(w[ok] * land[ok]) / np.sum(w[ok]))
              if ok.any() else math.nan,
              "pit_hist": np.sum([r["pit_hist"] for _, r in rows], axis=0).tolist(),
              "miss_below": float(np.mean(np.array(side) < 0)) if side else math.nan,
              "miss_above": float(np.mean(np.array(side) > 0)) if side else math.nan,
              "log_z_rms": float(np.sqrt(np.mean(np.square(zs)))) if zs else math.nan}
    pooled["time_coverage_ci95"] = wilson_interval(pooled["time_coverage"], n)
    lo, hi = pooled["time_coverage_ci95"]
    log(f"pooled over {n} draws ({filter_name}, {mission}): time to reserve coverage "
        f"{100 * pooled['time_coverage']:.1f} % (95 % over {n} packs: {100 * lo:.0f}-"
        f"{100 * hi:.0f} %; below {100 * pooled['miss_below']:.1f} %, above "
        f"{100 * pooled['miss_above']:.1f} %; rms ln(truth/forecast)/s "
        f"{pooled['log_z_rms']:.2f}), landing SOC coverage "
        f"{100 * pooled['landing_soc_coverage']:.1f} % (nominal 90 %); PIT "
        f"{' '.join(str(int(v)) for v in pooled['pit_hist'])}")
    return pooled


def wilson_interval(p: float, n: int, z: float = unc.z_of(0.95)) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``p`` observed over ``n`` independent units
    (here: packs, module docstring)."""
    if not (n > 0) or not math.isfinite(p):
        return math.nan, math.nan
    d = 1.0 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z / d * math.sqrt(max(p * (1.0 - p), 0.0) / n + z * z / (4 * n * n))
    return max(0.0, c - h), min(1.0, c + h)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.prior_draws",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--filter", choices=("adaptive", "fixed"), default="fixed")
    ap.add_argument("--n", type=int, default=80, help="number of packs drawn (module "
                    "docstring: 12 cannot tell 90 %% from 99 %%)")
    ap.add_argument("--mission", default="dynamic")
    a = ap.parse_args(argv)
    run_draws(a.filter, a.n, a.mission)


if __name__ == "__main__":
    main()
