"""Markdown report of a bench run: targets beside measured values, the full table, notes."""
from __future__ import annotations

import math
from pathlib import Path

from .forecast_report import forecast_section
from .markdown import figure, fmt
from .run import TARGETS, format_table

METHOD = """\
## What is compared, and how

One run (`make bench` = `python -m uav_prop_model.bench --out out/bench`) feeds the *same*
measured samples to every estimator. Code: `src/uav_prop_model/uav_prop_model/bench/`
(no ROS imports; the `mission_x_realtime` timing runs the estimator node's ROS-free
`estimation.EstimatorProcessor`).

**Scenarios** (seeded from the scenario name; 10 Hz truth, dt = 0.1 s). Load: each mission is
simulated once through the powertrain (`bench.simulation.simulate`, nominal pack); its battery
power is the demand every truth pack must deliver (an aged pack therefore draws its own current).
Each run spans take-off until the truth reaches the 20 % reserve. Variants, for `docile` and
`dynamic`: `nominal`; `soc_plus30` (pack at 0.7, configured initial SOC 1.0); `soc_minus30`
(pack full, configured 0.7); `capacity_fade10` (q_max, C_max, C_b x 0.9: same OCV(SOC), 10 %
less charge); `resistance_plus30` (R_i, R_s, R_cp x 1.3); `sensor_noise_bias` (10 mV, 0.1 A
noise, +0.3 A current bias); `progpy_matched` and `progpy_raw` (truth = NASA ProgPy
`BatteryCircuit`, integrated with ProgPy's own `next_state`). Baseline sensors elsewhere:
5 mV / 0.05 A noise, 1 mV / 10 mA quantisation.

**ProgPy truth scaling.** ProgPy's defaults are one ~2.2 Ah 18650-like cell. *progpy_matched*
keeps ProgPy's model FORM (its OCV-curve shape, constant C_cp, R_cp(1 - SOC), no series R_i,
a thermal state) and scales it to our pack: charges x k_q with k_q = C_max(battery.yaml) /
CMax (7 777 C -> 26 400 C, the same usable charge), 3 cells in series (voltages x 3,
capacitances x k_q/3, resistances x 3/k_q), then R_s, R_cp0, R_cp1 x rho and C_s, C_cp / rho
so that the DC resistance R_s + R_cp(0.5) equals our pack's R_i + R_s + R_cp(0.5) = 17.9 mOhm
while ProgPy's time constants (12.6 s, 1.03 s) are kept: what differs from our model is
structure only. *progpy_raw* is a stress case: the per-cell defaults x 3S with charges scaled
to 6.6 Ah by qMax (usable 6.53 Ah instead of 7.33 Ah) and resistances x 3/k, i.e. 0.12 ohm of
DC resistance against our 0.018 ohm: 6.7x, a different chemistry, not a structure mismatch.

**Estimators**, all with the same prior knowledge (battery.yaml's circuit: 26 400 C usable,
its OCV curve, its resistances, the scenario's configured initial SOC):
`uav_prop_ekf` = `filters.fixed.BatteryEKF` (the class the estimator node's `EstimatorProcessor`
wraps with `adapt_parameters: false`); `uav_prop_ekf_adaptive` (`filters/adaptive.py`,
7-state on filterpy: + capacity, resistance and slow-pair resistance scales and a voltage bias, voltage noise learnt;
the node's default, `adapt_parameters: true`);
`paper_open_loop` (circuit integrated with the measured current from the configured SOC);
`coulomb_counting`; `px4_style` (PX4's published algorithm re-implemented: load-compensated
voltage SOC through the cell OCV curve, RLS resistance, fusion weight 0.03 (1 - SOC_v), time
remaining from the 50 s average current; it initialises from the voltage, as PX4 does, so it
ignores the configured initial SOC); `progpy_ukf` (ProgPy `UnscentedKalmanFilter` on
`BatteryCircuit` configured for the pack from battery.yaml: exact for C_b, R_cp(SOC), R_s,
C_s, q_max, C_max; R_i folded into the fast pair, which ProgPy has with a constant C_cp;
**1 Hz** updates with the mean current of the last 10 samples).

**Metrics.** `soc_rmse` after 120 s (fraction). Endurance errors = |predicted - true
remaining| / true remaining every 10 s from 5 min while >= 60 s remain; true = time until the
truth's SOC reaches 0.2. Two predictions:

* **headline `endurance_err_median` / `_p90`: what the estimator would tell the operator.**
  Ours (both filters), open loop, coulomb counting and the ProgPy UKF: the estimator node's
  method -- constant-power discharge of the circuit from the estimator's state
  (`battery.endurance.endurance_quasi_steady`, the node's fast path; the adaptive filter on its
  aged circuit) at the node's endurance power (`forecast.endurance_power.EndurancePower`, node
  defaults: level-flight power at the present airspeed/altitude through the powertrain with the
  estimator's state, every 0.5 s, low-passed with 30 s). PX4-style: its own
  (SOC - 0.2) C / I_avg(50 s). This includes the **load forecast**: a present-load method
  cannot know the mission ahead.
* `endurance_err_median_common_load` / `_p90_common_load`: battery estimation alone. Every
  estimator's remaining usable charge (SOC - 0.2) x C_est is consumed by the *same* load: the
  mission's planned current profile. For a pack that matches the model this is ~0 by
  construction (SOC and capacity right -> time right).

`voltage_rmse_v`: one-step-ahead predicted vs measured terminal voltage (NaN for coulomb
counting: no voltage model; the open loop's diverges when its SOC runs below 0 in the
wrong-initial-SOC runs). `cpu_us_per_update`: median over 100-sample blocks of wall time per
update (one update = one 10 Hz sample; for the UKF one 1 Hz estimate); the endurance-power
bookkeeping is outside the timed blocks.

**Tuning.** The EKF uses `config/estimator.yaml` as is. The adaptive filter's extra settings
(`config/bench.yaml` `adaptive_estimator`, else the node's defaults, AdaptiveConfig: {adaptive})
and the UKF's noise (same densities as estimator.yaml) were fixed a priori and checked only on
**docile_nominal** (no divergence, scales stay ~1), then held fixed for all other scenarios.
No setting was changed after looking at another scenario; the adaptive filter's fix
(state u = q_b / k_c, iterated update) is a model/algorithm change, not a tuning.
"""


def _method(doc: dict) -> str:
    """METHOD with the adaptive filter's settings of this run (bench.yaml or the defaults:
    written from the one declaration, not repeated here)."""
    from ..filters import AdaptiveConfig

    a = doc.get("settings", {}).get("adaptive_estimator") or AdaptiveConfig().as_dict()
    return METHOD.replace("{adaptive}", ", ".join(f"{k} {v:g}" for k, v in a.items()))


E, A, PX = "uav_prop_ekf", "uav_prop_ekf_adaptive", "px4_style"


def _figure_text(res: dict):
    """g(scenario, estimator, key, scale=100, f=".2f"): one figure of ``res`` x scale as
    text."""
    return lambda s, e, k, scale=100.0, f=".2f": fmt(scale * figure(res, s, e, k), f)


def notes(doc: dict) -> str:
    res = doc["results"]
    sp = doc["speed"]
    out = ["## Misses: how much, why, what would close them", ""]
    for part in (_load_note, _adaptive_notes, _mismatch_notes, _speed_notes):
        out += part(res, sp)
    return "\n".join(out) + "\n"


def _load_note(res: dict, sp: dict) -> list[str]:
    """The headline endurance error: the load forecast, not the battery."""
    g = _figure_text(res)
    out = []
    out.append(
        "* **Load forecasting dominates the headline endurance error in the dynamic mission.** "
        "With the battery estimate right (common-load median dynamic_nominal: EKF "
        f"{g('dynamic_nominal', E, 'endurance_err_median_common_load')} %, adaptive "
        f"{g('dynamic_nominal', A, 'endurance_err_median_common_load')} %), the operator-facing "
        f"median is {g('dynamic_nominal', E, 'endurance_err_median')} % (p90 "
        f"{g('dynamic_nominal', E, 'endurance_err_p90')} %): level flight at the *present* "
        "airspeed does not foresee the 22 m/s return leg (several times the cruise power), so "
        "every present-load method over-predicts until the return starts (PX4-style "
        f"{g('dynamic_nominal', PX, 'endurance_err_median')} %: its 50 s average current "
        "is a different, not a better-informed, guess of the load). In the docile mission the same method gives "
        f"{g('docile_nominal', E, 'endurance_err_median')} % median (target 3 %), p90 "
        f"{g('docile_nominal', E, 'endurance_err_p90')} % (a present-load prediction is off "
        "whenever the plan's power changes ahead). What would close it: a mission-aware prediction (the remaining plan through "
        "the powertrain, as the common-load key does with the plan's current) -- a load "
        "forecaster, not a battery estimator change. The same holds for docile_soc_plus30 "
        f"(EKF {g('docile_soc_plus30', E, 'endurance_err_median')} %, UKF "
        f"{g('docile_soc_plus30', 'progpy_ukf', 'endurance_err_median')} % with the SOC right "
        f"within {g('docile_soc_plus30', E, 'soc_rmse')} points): the pack reaches the reserve "
        "mid-mission, where the remaining plan differs from level flight at the present speed.")
    return out


def _adaptive_notes(res: dict, sp: dict) -> list[str]:
    """The adaptive filter: aged packs, what was fixed, what the node default costs."""
    g = _figure_text(res)
    out = []
    out.append(
        "* **Aged pack, fixed EKF**: capacity -10 % gives a common-load median of "
        f"{g('docile_capacity_fade10', E, 'endurance_err_median_common_load')} % (docile) and "
        f"SOC RMSE {g('docile_capacity_fade10', E, 'soc_rmse')} points: it is told the wrong "
        "capacity. *Closed by the adaptive filter*: k_c "
        f"{g('docile_capacity_fade10', A, 'capacity_scale_final', 1.0, '.3f')}"
        f", SOC RMSE {g('docile_capacity_fade10', A, 'soc_rmse')} points, common-load median "
        f"{g('docile_capacity_fade10', A, 'endurance_err_median_common_load')} %.")
    out.append(
        "* **Adaptive filter, what was fixed.** Commit 874c96d had made k_c a Schmidt 'consider' "
        "state until the SOC settled; a consider state keeps its full prior sigma (0.1), which "
        "enters sigma_SOC with every coulomb counted (0.1 x Delta SOC), so the filter discounted "
        "coulomb counting, leaned on the flat OCV and traded SOC against k_r (k_r wandered "
        "0.57-1.07 on the nominal pack): nominal SOC RMSE 1.00 points. Now the state is "
        "u = q_b / k_c (the voltage depends on u only, k_c only on SOC change per coulomb) with "
        "the iterated update of BatteryEKF (a plain update overshot the 30-point error): "
        f"docile_nominal {g('docile_nominal', A, 'soc_rmse')} points, soc_plus30 k_c "
        f"{g('docile_soc_plus30', A, 'capacity_scale_final', 1.0, '.3f')}"
        ", soc_minus30 k_c "
        f"{g('docile_soc_minus30', A, 'capacity_scale_final', 1.0, '.3f')}"
        ". The adaptive filter pays for its freedom on the nominal pack: SOC RMSE ~0.1 points "
        "instead of ~0, common-load median a few tenths of a percent.")
    out.append(
        "* **Node default `adapt_parameters: true` (since issue 11), and what it costs here.** "
        "It is chosen for real packs (make realdata: SOC vs coulomb count 1.1 points median on "
        "21 real flights, where the fixed filter was 20 points off) and the 'real_pack' "
        "variant (40 mV, 3x resistance). On this simulator, whose truth is the configured "
        "circuit, the admitted voltage bias, load-sag error and fast resistance random walk "
        "only cost. The adaptive filter removes the large, "
        "optimistic errors of an aged pack (fade: headline "
        f"{g('docile_capacity_fade10', E, 'endurance_err_median')} -> "
        f"{g('docile_capacity_fade10', A, 'endurance_err_median')} %, resistance +30 %: "
        f"{g('docile_resistance_plus30', E, 'endurance_err_median')} -> "
        f"{g('docile_resistance_plus30', A, 'endurance_err_median')} %), but on a pack that "
        "fits the configured model it is worse wherever something *else* is wrong: current "
        f"bias (common-load {g('docile_sensor_noise_bias', E, 'endurance_err_median_common_load')}"
        f" -> {g('docile_sensor_noise_bias', A, 'endurance_err_median_common_load')} %) and "
        "structure mismatch (progpy_matched "
        f"{g('docile_progpy_matched', E, 'endurance_err_median_common_load')} -> "
        f"{g('docile_progpy_matched', A, 'endurance_err_median_common_load')} %), because "
        "those errors are absorbed into k_c/k_r; and its step costs "
        f"{fmt(sp.get('ekf_adaptive_us', math.nan), '.0f')} us against the 50 us target "
        f"({fmt(sp.get('ekf_us', math.nan), '.0f')} us fixed). `adapt_parameters: false` "
        "keeps the fixed filter for a pack known to match battery.yaml; the state file "
        "carries the learnt scales across restarts.")
    return out


def _mismatch_notes(res: dict, sp: dict) -> list[str]:
    """Errors no filter here absorbs: current bias, ProgPy structure and chemistry."""
    g = _figure_text(res)
    out = []
    out.append(
        "* **Current bias +0.3 A** still leaks into the capacity scale (k_c "
        f"{g('docile_sensor_noise_bias', A, 'capacity_scale_final', 1.0, '.3f')}"
        " docile): at near-constant load a bias b and a capacity error are the same thing "
        "(SOC drifts by b t / C either way); only load changes separate them. A current-bias "
        "state was considered but not added (not observable apart from k_c in the docile "
        "mission; time box). What would close it: a bias state with a tight prior learnt over "
        "load steps, or a pre-flight zero-current calibration.")
    out.append(
        "* **ProgPy raw (stress, 6.7x our DC resistance)**: the fixed-parameter estimators are "
        f"far off (EKF SOC RMSE {g('docile_progpy_raw', E, 'soc_rmse')} points, UKF "
        f"{g('docile_progpy_raw', 'progpy_ukf', 'soc_rmse')}, PX4-style "
        f"{g('docile_progpy_raw', PX, 'soc_rmse')}); the NIS monitor flags the mismatch "
        "(status DEGRADED in the node) and the SOC sigma grows instead of a confident wrong "
        "SOC. The adaptive filter learns k_r "
        f"{g('docile_progpy_raw', A, 'resistance_scale_final', 1.0, '.1f')}"
        " (docile; truth ~6.7) and gets "
        f"{g('docile_progpy_raw', A, 'soc_rmse')} points, still a miss (target 2): the k_r "
        "prior (1 +/- 1) reaches the resistance, but ProgPy's OCV curve is another "
        "chemistry's, which the 10 mV/cell voltage-bias prior cannot absorb. Not used to tune "
        "anything.")
    out.append(
        "* **ProgPy matched** (same capacity and DC resistance, ProgPy's structure): SOC RMSE "
        f"EKF {g('docile_progpy_matched', E, 'soc_rmse')} / adaptive "
        f"{g('docile_progpy_matched', A, 'soc_rmse')} points docile; the remaining error is the "
        "OCV-curve shape and R split that neither filter can represent.")
    return out


def _speed_notes(res: dict, sp: dict) -> list[str]:
    """Speed, timing noise, the PX4-style handicap."""
    out = []
    out.append(
        "* **mission_x_realtime** "
        f"{fmt(sp.get('mission_x_realtime', math.nan), '.0f')}x through "
        "`EstimatorProcessor.on_battery` (target 5 000x), BatteryEKF.step alone "
        f"{fmt(sp.get('mission_x_realtime_battery_ekf', math.nan), '.0f')}x: Python per-sample "
        "overhead (message checks, EstimatorState per sample, endurance every 0.5 s). Owned by "
        "the performance work (estimation/estimator.py, battery/endurance.py).")
    out.append(
        "* **Timing noise**: the machine is shared (2 cores, other builds/tests); absolute "
        "timings vary ~2x with the load, ratios between estimators in one run are robust.")
    out.append(
        "* **PX4-style** is handicapped by design, not by a bug here: its SOC is a fast blend "
        "toward the load-compensated voltage SOC and its RLS resistance converges slowly. It was "
        "given the model's own OCV curve (stock PX4 maps linearly between V_EMPTY and "
        "V_CHARGED, which would be worse).")
    return out


def targets_section(doc: dict) -> str:
    res, sp, ass = doc["results"], doc["speed"], doc["assessment"]
    T = TARGETS
    n = len(res)
    lines = ["## Targets vs measured", "",
             "| target | uav_prop_ekf | uav_prop_ekf_adaptive | met? |",
             "|---|---|---|---|"]
    for label, key, scale in (("SOC RMSE <= 1 point", "soc_rmse", 100),
                            ("endurance median error <= 3 % (headline: operator-facing)",
                             "endurance_err_median", 100),
                            ("(info) endurance median, common planned load <= 3 %",
                             "endurance_err_median_common_load", 100)):
        cells = []
        oks = []
        for est in ("uav_prop_ekf", "uav_prop_ekf_adaptive"):
            vals = {s: r[est][key] for s, r in res.items()}
            lim = T["soc_rmse_max"] if key == "soc_rmse" else T["endurance_err_median_max"]
            ok = [s for s, v in vals.items() if v <= lim]
            nonpp = [v for s, v in vals.items() if "progpy" not in s]
            u = "points" if key == "soc_rmse" else "%"
            miss = [s for s in vals if s not in ok]
            cells.append(f"{len(ok)}/{n} met; missed: "
                         + (", ".join(f"{s} {fmt(scale * vals[s])} (+{fmt(scale * (vals[s] - lim))})"
                                      for s in miss) if miss else "none")
                         + f"; worst without ProgPy truth {fmt(scale * max(nonpp))} {u}")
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
            cells.append(f"{ok}/{n}; factor min {fmt(fac[0], '.1f')}, median "
                         f"{fmt(fac[len(fac) // 2], '.1f')}")
        lines.append(f"| {label} | {cells[0]} | {cells[1]} | partly |")
    ok = ass["speed"]
    lines.append(f"| ekf_us <= {T['ekf_us_max']:g} (the default filter, adaptive) | "
                 f"{fmt(sp['ekf_us'], '.1f')} us | {fmt(sp['ekf_adaptive_us'], '.1f')} us | "
                 f"adaptive (default) {'yes' if ok['ekf_us_ok'] else 'NO'}; fixed "
                 f"{'yes' if sp['ekf_us'] <= T['ekf_us_max'] else 'NO'} |")
    lines.append(f"| solve_us <= 100 | {fmt(sp['solve_us'], '.1f')} us (one powertrain solve) "
                 f"| | {'yes' if ok['solve_us_ok'] else 'NO'} |")
    lines.append(f"| mission_x_realtime >= 5000 | {fmt(sp['mission_x_realtime'], '.0f')}x via "
                 f"{sp['mission_x_realtime_code_path']}; BatteryEKF.step alone "
                 f"{fmt(sp['mission_x_realtime_battery_ekf'], '.0f')}x | | "
                 f"{'yes' if ok['mission_x_realtime_ok'] else 'NO'} |")
    lines.append("")
    lines.append("Per scenario (uav_prop_ekf / adaptive / PX4-style / ProgPy UKF; SOC RMSE in "
                 "points; endurance median in % -- `end` = operator-facing prediction (headline), "
                 "`cl` = common planned load (battery estimation alone); adaptive's final "
                 "capacity and resistance scales):")
    lines.append("")
    lines.append("| scenario | SOC ekf | SOC adapt | SOC px4 | SOC ukf | end ekf | end adapt | "
                 "end px4 | end ukf | cl ekf | cl adapt | cl px4 | cl ukf | k_c | k_r |")
    lines.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s, r in res.items():
        e, a, p, u = (r[k] for k in ("uav_prop_ekf", "uav_prop_ekf_adaptive", "px4_style",
                                     "progpy_ukf"))
        lines.append(
            f"| {s} | {fmt(100 * e['soc_rmse'])} | {fmt(100 * a['soc_rmse'])} | "
            f"{fmt(100 * p['soc_rmse'])} | {fmt(100 * u['soc_rmse'])} | "
            f"{fmt(100 * e['endurance_err_median'])} | {fmt(100 * a['endurance_err_median'])} | "
            f"{fmt(100 * p['endurance_err_median'])} | {fmt(100 * u['endurance_err_median'])} | "
            + " | ".join(fmt(100 * m['endurance_err_median_common_load']) for m in (e, a, p, u))
            + " | "
            f"{fmt(a.get('capacity_scale_final', math.nan), '.3f')} | "
            f"{fmt(a.get('resistance_scale_final', math.nan), '.2f')} |")
    return "\n".join(lines) + "\n"


def write_markdown(doc: dict, path: Path) -> str:
    head = ("# Estimator benchmark\n\n"
            f"Generated by `python -m uav_prop_model.bench` ({'quick' if doc['quick'] else 'full'}"
            f" run, wall time {doc['wall_time_s']:.0f} s on this machine; results in "
            "`out/bench/results.json`). Timings are medians of repeated runs in one process.\n\n")
    md = (head + targets_section(doc) + "\n" + forecast_section(doc) + "\n" + _method(doc)
          + "\n## Full table\n\n"
          "Columns: SOC RMSE [points], endurance error median / p90 [%] (operator-facing "
          "prediction, headline), common-planned-load median / p90 [%] (`cl`), one-step voltage "
          "RMSE [mV], CPU per update [us].\n\n```\n"
          + format_table(doc["results"], doc["speed"]) + "```\n\n" + notes(doc))
    path.write_text(md)
    return md
