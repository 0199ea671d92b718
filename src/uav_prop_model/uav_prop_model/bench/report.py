"""Markdown report of a bench run: targets beside measured values, the full table, notes."""
from __future__ import annotations

import math
from pathlib import Path

from .run import TARGETS, format_table

METHOD = """\
## What is compared, and how

One run (`make bench` = `python -m uav_prop_model.bench --out out/bench`) feeds the *same*
measured samples to every estimator. Code: `src/uav_prop_model/uav_prop_model/bench/`
(no ROS imports; the ROS `EstimatorProcessor` is only imported, guarded, for the
`mission_x_realtime` timing).

**Scenarios** (seeded from the scenario name; 10 Hz truth, dt = 0.1 s). Load: each mission is
simulated once through the powertrain (`simulation.simulate`, nominal pack); its battery power
is the demand every truth pack must deliver (an aged pack therefore draws its own current).
Each run spans take-off until the truth reaches the 20 % reserve; past the mission end the truth
keeps flying at the last segment's power (not needed in any scenario here: all reach the
reserve inside the mission). Variants, for `docile` and `dynamic`:
`nominal`; `soc_plus30` (pack at 0.7, configured initial SOC 1.0); `soc_minus30` (pack full,
configured 0.7); `capacity_fade10` (q_max, C_max, C_b x 0.9: same OCV(SOC), 10 % less charge);
`resistance_plus30` (R_i, R_s, R_cp x 1.3); `sensor_noise_bias` (10 mV, 0.1 A noise, +0.3 A
current bias); `progpy_truth` (NASA ProgPy `BatteryCircuit` per-cell model x 3 in series,
charges x 3.02 (2.18 Ah -> 6.6 Ah), capacitances x k/3, resistances x 3/k: 12.55 V full, but
0.12 ohm of DC resistance against the LiPo model's 0.018 ohm and 6.53 Ah usable instead of
7.33 Ah -- a different chemistry, i.e. a severe mismatch). Baseline sensors elsewhere:
5 mV / 0.05 A noise, 1 mV / 10 mA quantisation.

**Estimators**, all with the same prior knowledge (battery.yaml's circuit: 26 400 C usable,
its OCV curve, its resistances, the scenario's configured initial SOC):
`uav_prop_ekf` = `battery_ekf.BatteryEKF` (the class the estimator node's `EstimatorProcessor`
wraps; same numerics -- the processor adds message handling and outputs; accuracy is computed
on the class, speed on both); `uav_prop_ekf_adaptive` (`battery_ekf_adaptive.py`, 5-state:
+ capacity and resistance scales); `paper_open_loop` (circuit integrated with the measured
current from the configured SOC); `coulomb_counting`; `px4_style` (PX4's published algorithm
re-implemented: load-compensated voltage SOC through the cell OCV curve, RLS resistance,
fusion weight 0.03 (1 - SOC_v), time remaining from the 50 s average current; it initialises
from the voltage, as PX4 does, so it ignores the configured initial SOC); `progpy_ukf`
(ProgPy `UnscentedKalmanFilter` on `BatteryCircuit` configured for the pack from battery.yaml:
exact for C_b, R_cp(SOC), R_s, C_s, q_max, C_max; R_i folded into the fast pair, which ProgPy
has with a constant C_cp; **1 Hz** updates with the mean current of the last 10 samples, over
the full scenario).

**Metrics.** `soc_rmse` after 120 s (fraction). `endurance_err_median/p90` = |predicted - true
remaining| / true remaining every 10 s from 5 min while >= 60 s remain; true = time until the
truth's SOC reaches 0.2. To compare *battery estimation* and not load guessing, every
estimator's remaining usable charge (SOC - 0.2) x C_est is consumed by the *same* forecast
load: the mission's planned current profile (nominal powertrain simulation). Each estimator's
*own* time-remaining method at the present load is reported as `native` (PX4: SOC C / I_avg;
EKF: forward simulation at the 10 s mean power); it mixes in the load-forecast error (large
in the dynamic mission, whose 22 m/s return is not foreseen by any present-load method).
`voltage_rmse_v`: one-step-ahead predicted vs measured terminal voltage (NaN for coulomb
counting: no voltage model; the open loop's diverges when its SOC runs below 0 in the
wrong-initial-SOC runs). `cpu_us_per_update`: median over 100-sample blocks of wall time per
update (one update = one 10 Hz sample; for the UKF one 1 Hz estimate).

**Tuning.** The EKF uses `config/estimator.yaml` as is. The adaptive filter's extra settings
and the UKF's noise (same densities as estimator.yaml) are in `config/bench.yaml`; they were
fixed a priori and checked only on **docile_nominal** (no divergence, scales stay ~1), then held
fixed for all other scenarios. No setting was changed after looking at another scenario.
"""

NOTES = """\
## Misses: how much, why, what would close them

* **Aged pack, fixed EKF** (capacity -10 %, resistance +30 %): SOC RMSE ~2 points and, on the
  fade, 10-20 % endurance error. The fixed-parameter EKF is told the wrong capacity; it can
  correct SOC only through the flat mid-range OCV, so it lags. *Closed by the adaptive filter*
  (k_c -> 0.900, k_r -> 1.28-1.29; SOC RMSE <= 0.25 points, endurance median <= 0.9 %).
* **Adaptive filter with a wrong initial SOC or a biased current sensor**: the extra freedom
  lets part of a 30-point initial error, or of a +0.3 A bias, go into k_c (0.91-0.94, 1.04),
  so its endurance error (4-14 %) is worse than the fixed EKF's there. What would close it:
  start the capacity scale's learning only after the SOC has converged (sigma_SOC below a
  threshold), or a dual filter with a much slower capacity update; a current-bias state.
* **ProgPy truth** (a Li-ion-like pack with 6.7x the DC resistance and 11 % less usable charge
  than the configured model): every voltage-based estimator fails (EKF, UKF, PX4 all far off;
  unclipped SOC runs negative). Coulomb counting / open loop do best (5 points) because they
  ignore the voltage. The adaptive filter does find k_r ~ 5-7 (truth 6.7) but too late, after
  pushing SOC down; its 0.3 prior sigma on k_r cannot explain a 6.7x pack quickly. What would
  close it: a pre-flight resistance identification from the take-off load step (or a wide,
  log-parameterised k_r prior) and an SOC clip to [0, 1]; gating that freezes the SOC update
  while the innovation is persistently biased (currently forced accept after 50 rejections).
  This scenario was not used to tune anything.
* **mission_x_realtime**: the estimator node's code path (`EstimatorProcessor.on_battery`:
  message checks, EstimatorState per sample, endurance with bounds every 0.5 s) runs at
  ~450x real time, the bare `BatteryEKF.step` at ~4 800x, both short of 5 000x. Why: Python
  per-sample overhead (~21 us per EKF step; ~220 us per processor sample, mostly the three
  forward endurance simulations per output and message construction). What would close it:
  endurance outputs at 1 Hz or less in offline replay, batch replay (vectorised predict over
  many samples), or the EKF step in a compiled extension (numba/C++): ~5x needed for the
  processor-level target. (Files of other owners: `battery_ekf.py`, `ros/estimator.py`.)
* **Timing noise**: the machine is shared (2 cores; other builds/tests running). A run under
  load average ~6 doubled every timing (ekf_us 43, solve_us 53, BatteryEKF 1 861x); a quiet
  run gave ekf_us 23.5, solve_us 28.3, adaptive 42.7 us, BatteryEKF.step 4 768x, processor
  447x. Ratios between estimators (same process, same moment) are robust to this; absolute
  numbers in the table are those of the run that generated this page.
* **PX4-style** is handicapped by design, not by a bug here: its SOC is a fast blend toward the
  load-compensated voltage SOC (weight 0.03 (1 - SOC_v) per sample at 10 Hz), and its RLS
  resistance only accepts updates that shrink the covariance norm, so it converges slowly.
  It was given the model's own OCV curve (stock PX4 maps linearly between V_EMPTY and
  V_CHARGED, which would be worse).
"""


def _fmt(v, f=".2f"):
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, f)


def targets_section(doc: dict) -> str:
    res, sp, ass = doc["results"], doc["speed"], doc["assessment"]
    T = TARGETS
    n = len(res)
    lines = ["## Targets vs measured", "",
             "| target | uav_prop_ekf | uav_prop_ekf_adaptive | met? |",
             "|---|---|---|---|"]
    for label, key, fmt in (("SOC RMSE <= 1 point", "soc_rmse", 100),
                            ("endurance median error <= 3 %", "endurance_err_median", 100)):
        cells = []
        oks = []
        for est in ("uav_prop_ekf", "uav_prop_ekf_adaptive"):
            vals = {s: r[est][key] for s, r in res.items()}
            lim = T["soc_rmse_max"] if key == "soc_rmse" else T["endurance_err_median_max"]
            ok = [s for s, v in vals.items() if v <= lim]
            worst = max(vals, key=lambda s: vals[s])
            nonpp = [v for s, v in vals.items() if "progpy" not in s]
            u = "points" if key == "soc_rmse" else "%"
            cells.append(f"{len(ok)}/{n} scenarios; worst without ProgPy truth "
                         f"{_fmt(fmt * max(nonpp))} {u}; worst {worst} "
                         f"{_fmt(fmt * vals[worst])} {u}")
            oks.append(len(ok))
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | "
                     f"{'all' if max(oks) == n else 'partly'} |")
    for label, key in (("endurance median >= 3x lower than PX4-style", "endurance_vs_px4_ok"),
                       ("CPU/update >= 10x below ProgPy UKF at <= SOC RMSE", "cpu_vs_ukf_ok")):
        cells = []
        for est in ("uav_prop_ekf", "uav_prop_ekf_adaptive"):
            rows = ass[est]
            ok = sum(1 for r in rows.values() if r[key])
            fk = "endurance_vs_px4_factor" if "px4" in key else "cpu_vs_ukf_factor"
            fac = sorted(r[fk] for r in rows.values())
            cells.append(f"{ok}/{n}; factor min {_fmt(fac[0], '.1f')}, median "
                         f"{_fmt(fac[len(fac) // 2], '.1f')}")
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | partly |")
    ok = ass["speed"]
    lines.append(f"| ekf_us <= 50 | {_fmt(sp['ekf_us'], '.1f')} us | "
                 f"{_fmt(sp['ekf_adaptive_us'], '.1f')} us | {'yes' if ok['ekf_us_ok'] else 'NO'} |")
    lines.append(f"| solve_us <= 100 | {_fmt(sp['solve_us'], '.1f')} us (one powertrain solve) "
                 f"| | {'yes' if ok['solve_us_ok'] else 'NO'} |")
    lines.append(f"| mission_x_realtime >= 5000 | {_fmt(sp['mission_x_realtime'], '.0f')}x via "
                 f"{sp['mission_x_realtime_code_path']}; BatteryEKF.step alone "
                 f"{_fmt(sp['mission_x_realtime_battery_ekf'], '.0f')}x | | "
                 f"{'yes' if ok['mission_x_realtime_ok'] else 'NO'} |")
    lines.append("")
    lines.append("Per scenario (uav_prop_ekf / adaptive / PX4-style / ProgPy UKF; SOC RMSE in "
                 "points, endurance median in %, adaptive's final capacity and resistance "
                 "scales):")
    lines.append("")
    lines.append("| scenario | SOC ekf | SOC adapt | SOC px4 | SOC ukf | end ekf | end adapt | "
                 "end px4 | end ukf | k_c | k_r |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for s, r in res.items():
        e, a, p, u = (r[k] for k in ("uav_prop_ekf", "uav_prop_ekf_adaptive", "px4_style",
                                     "progpy_ukf"))
        lines.append(
            f"| {s} | {_fmt(100 * e['soc_rmse'])} | {_fmt(100 * a['soc_rmse'])} | "
            f"{_fmt(100 * p['soc_rmse'])} | {_fmt(100 * u['soc_rmse'])} | "
            f"{_fmt(100 * e['endurance_err_median'])} | {_fmt(100 * a['endurance_err_median'])} | "
            f"{_fmt(100 * p['endurance_err_median'])} | {_fmt(100 * u['endurance_err_median'])} | "
            f"{_fmt(a.get('capacity_scale_final', math.nan), '.3f')} | "
            f"{_fmt(a.get('resistance_scale_final', math.nan), '.2f')} |")
    return "\n".join(lines) + "\n"


def write_markdown(doc: dict, path: Path) -> str:
    head = ("# Estimator benchmark\n\n"
            f"Generated by `python -m uav_prop_model.bench` ({'quick' if doc['quick'] else 'full'}"
            f" run, wall time {doc['wall_time_s']:.0f} s on this machine; results in "
            "`out/bench/results.json`). Timings are medians of repeated runs in one process.\n\n")
    md = (head + targets_section(doc) + "\n" + METHOD + "\n## Full table\n\n"
          "Columns: SOC RMSE [points], endurance error median / p90 [%] (common load forecast), "
          "native-method median [%], one-step voltage RMSE [mV], CPU per update [us].\n\n```\n"
          + format_table(doc["results"], doc["speed"]) + "```\n\n" + NOTES)
    path.write_text(md)
    return md
