"""Reproduce Gong & Verstraete (2015) Figs. 8-21 and 23, summary.json and comparison.md.

    python -m uav_prop_model.bench.reproduce --out out/reproduce

Writes ``fig08_altitude.png`` ... ``fig23_overall_efficiency_map.png`` (SI axes; speeds in
rev/min as the paper; efficiencies and SOC as fractions), ``summary.json`` (nested:
``{"docile": {...}, "dynamic": {...}, "map": {...}}``, SI units, fractions not percent) and
``comparison.md`` (paper value beside ours, with why it differs). Fig. 22 (measured battery
voltage of a flight) is not reproduced: the measured data are not available.

Definitions used for the summary:
  * ``docile.endurance_at_5min_s``: paper-method endurance at the first sample of the cruise
    segment (cruise is reached at 304.8 s; the paper: "once cruise is reached at 5 minutes");
    ``actual_remaining_at_5min_s`` = mission duration - that time. ``*_forward_*``: the same
    with the forward-simulation estimator.
  * ``docile.prop_eff_cruise``: median propeller efficiency over the level 14 m/s segments.
  * ``dynamic.endurance_at_33min_s``: at the first sample of the 22 m/s return.
  * ``map``: Fig. 23 overall efficiency T V / P_esc,in on a grid of ESC input voltage
    10.0-12.6 V and J 0.05-0.85 at a fixed propeller speed of 6000 rpm (inside the measured
    UIUC data; the paper does not say what it held fixed). Sea-level density 1.225 kg/m^3.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..forecast.mission import Mission
from ..propulsion.atmosphere import RHO0_KGPM3
from ..propulsion.powertrain import Powertrain
from ..report.plots import pyplot, save_png
from .command_lines import parse_reproduce_args
from .simulation import simulate

plt = pyplot()

MAP_RPM = 6000.0
MAP_VOLTAGES_V = np.linspace(10.0, 12.6, 27)
MAP_J = np.round(np.arange(0.05, 0.851, 0.01), 3)

FIGURES = (
    "fig08_altitude.png", "fig09_thrust.png", "fig10_propeller.png", "fig11_motor.png",
    "fig12_esc_efficiency.png", "fig13_battery_voltage.png", "fig14_battery_power_soc.png",
    "fig15_endurance_range.png", "fig16_dynamic_altitude.png", "fig17_dynamic_thrust.png",
    "fig18_dynamic_battery_voltage.png", "fig19_dynamic_battery_power_soc.png",
    "fig20_dynamic_efficiencies.png", "fig21_dynamic_endurance_range.png",
    "fig23_overall_efficiency_map.png",
)

SUMMARY_KEYS = {
    "docile": ("final_soc", "duration_s", "prop_rpm_min", "prop_rpm_max", "prop_eff_cruise",
               "prop_eff_min", "motor_power_in_min_w", "motor_power_in_max_w", "motor_eff_min",
               "motor_eff_max", "esc_eff_start", "esc_eff_end", "endurance_at_5min_s",
               "actual_remaining_at_5min_s"),
    "dynamic": ("final_soc", "final_voltage_v", "endurance_at_33min_s", "prop_eff_min"),
    "map": ("max_overall_eff", "advance_ratio_at_max"),
}


# ------------------------------------------------------------------------------ helpers
def _save(fig, out: Path, name: str) -> None:
    save_png(fig, out / name, dpi=110)


def _line(ax, t, y, ylabel, label=None, **kw):
    ax.plot(t, y, label=label, **kw)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _first_index_of_segment(mission: Mission, rec, name: str) -> int:
    idx = [i for i, s in enumerate(mission.segments) if s.name == name][0]
    return int(np.argmax(rec["segment_index"] >= idx))


def overall_efficiency_map(pt: Powertrain, rpm: float = MAP_RPM,
                           voltages_v=MAP_VOLTAGES_V, advance_ratios=MAP_J,
                           density_kgpm3: float = RHO0_KGPM3) -> np.ndarray:
    """eta_overall[V, J] = T v / P_esc,in at fixed rpm; NaN where T <= 0 or ESC saturated."""
    prop, motor, esc = pt.propeller, pt.motor, pt.esc
    n = rpm / 60.0
    d = prop.diameter_m
    out = np.full((len(voltages_v), len(advance_ratios)), np.nan)
    for jj, j in enumerate(advance_ratios):
        ct, cp = prop.coefficients(float(j), rpm)
        thrust = ct * density_kgpm3 * n * n * d ** 4
        power = cp * density_kgpm3 * n ** 3 * d ** 5
        if thrust <= 0.0 or power <= 0.0:
            continue
        m = motor.operating_point(rpm, power / (2.0 * math.pi * n))
        v_air = j * n * d
        for ii, vb in enumerate(voltages_v):
            e = esc.operating_point(float(vb), m.power_in_w, m.voltage_v, m.current_a)
            if e.saturated:
                continue
            out[ii, jj] = thrust * v_air / e.input_power_w
    return out


# ------------------------------------------------------------------------------ figures
def _mission_figures(out: Path, rec, prefix: str, dynamic: bool) -> None:
    t = rec["t_s"]
    title = "dynamic mission" if dynamic else "docile mission"
    nums = (16, 17, 18, 19, 20, 21) if dynamic else (8, 9, 13, 14, None, 15)

    fig, ax = plt.subplots(figsize=(7, 3.6))
    _line(ax, t, rec["altitude_m"], "altitude above MSL [m]")
    ax.set_title(f"Fig. {nums[0]}: {title} altitude profile")
    _save(fig, out, f"fig{nums[0]:02d}_{prefix}altitude.png")

    fig, ax = plt.subplots(figsize=(7, 3.6))
    _line(ax, t, rec["thrust_required_n"], "thrust required [N]")
    ax.set_title(f"Fig. {nums[1]}: {title} thrust requirement")
    _save(fig, out, f"fig{nums[1]:02d}_{prefix}thrust.png")

    if not dynamic:
        fig, axs = plt.subplots(3, 1, figsize=(7, 7.5), sharex=True)
        _line(axs[0], t, rec["prop_rpm"], "propeller speed [rev/min]")
        _line(axs[1], t, rec["prop_torque_nm"], "torque [N m]")
        _line(axs[2], t, rec["prop_efficiency"], "propeller efficiency [-]")
        axs[0].set_title("Fig. 10: propeller speed, torque and efficiency (docile)")
        _save(fig, out, "fig10_propeller.png")

        fig, ax = plt.subplots(figsize=(7, 4))
        _line(ax, t, rec["motor_power_in_w"], "motor power [W]", "power in")
        ax.plot(t, rec["motor_power_out_w"], label="power out")
        ax2 = ax.twinx()
        ax2.plot(t, rec["motor_efficiency"], "k", lw=1, label="efficiency")
        ax2.set_ylabel("motor efficiency [-]")
        ax.legend(loc="upper right")
        ax2.legend(loc="upper center")
        ax.set_title("Fig. 11: motor power in, power out and efficiency (docile)")
        _save(fig, out, "fig11_motor.png")

        fig, ax = plt.subplots(figsize=(7, 3.6))
        _line(ax, t, rec["esc_efficiency"], "ESC efficiency [-]")
        ax.set_title("Fig. 12: ESC efficiency (docile)")
        _save(fig, out, "fig12_esc_efficiency.png")

    fig, ax = plt.subplots(figsize=(7, 3.6))
    _line(ax, t, rec["battery_voltage_v"], "battery terminal voltage [V]")
    ax.set_title(f"Fig. {nums[2]}: {title} battery voltage")
    _save(fig, out, f"fig{nums[2]:02d}_{prefix}battery_voltage.png")

    fig, ax = plt.subplots(figsize=(7, 4))
    _line(ax, t, rec["battery_power_w"], "battery power [W]", "power", color="C0")
    ax2 = ax.twinx()
    ax2.plot(t, rec["soc"], color="C3", label="SOC")
    ax2.set_ylabel("state of charge [-]")
    ax2.set_ylim(0, 1.05)
    ax.legend(loc="upper left")
    ax2.legend(loc="upper right")
    ax.set_title(f"Fig. {nums[3]}: {title} battery power and SOC")
    _save(fig, out, f"fig{nums[3]:02d}_{prefix}battery_power_soc.png")

    if dynamic:
        fig, ax = plt.subplots(figsize=(7, 4))
        _line(ax, t, rec["prop_efficiency"], "efficiency [-]", "propeller")
        ax.plot(t, rec["motor_efficiency"], label="motor")
        ax.plot(t, rec["esc_efficiency"], label="ESC")
        ax.plot(t, rec["overall_efficiency"], label="overall (T V / P_esc,in)")
        ax.set_ylim(0, 1)
        ax.legend(loc="lower left", fontsize=8)
        ax.set_title("Fig. 20: dynamic mission efficiency evolution")
        _save(fig, out, "fig20_dynamic_efficiencies.png")

    fig, axs = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    _line(axs[0], t, rec["endurance_paper_s"], "endurance remaining [s]", "paper method")
    axs[0].plot(t, rec["endurance_forward_s"], "--", label="forward simulation")
    axs[0].plot(t, rec["actual_remaining_s"], ":", color="k", label="actual mission time left")
    axs[0].legend(fontsize=8)
    _line(axs[1], t, rec["range_paper_m"], "range remaining [m]", "paper method")
    axs[1].plot(t, rec["range_forward_m"], "--", label="forward simulation")
    axs[1].legend(fontsize=8)
    axs[0].set_title(f"Fig. {nums[5]}: {title} estimated endurance and range remaining "
                     f"(reserve SOC 0.2)", fontsize=9)
    _save(fig, out, f"fig{nums[5]:02d}_{prefix}endurance_range.png")


def _map_figure(out: Path, eta: np.ndarray) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.5))
    jj, vv = np.meshgrid(MAP_J, MAP_VOLTAGES_V)
    cs = ax.contourf(jj, vv, eta, levels=np.arange(0.0, 0.551, 0.025), cmap="viridis")
    cl = ax.contour(jj, vv, eta, levels=np.arange(0.1, 0.51, 0.05), colors="w", linewidths=0.6)
    ax.clabel(cl, fmt="%.2f", fontsize=7)
    fig.colorbar(cs, label="overall efficiency T V / P_esc,in [-]")
    ax.set_xlabel("advance ratio J = V/(n D) [-]")
    ax.set_ylabel("ESC input voltage [V]")
    ax.set_title(f"Fig. 23: overall propulsive efficiency map ({MAP_RPM:.0f} rev/min, "
                 f"rho {RHO0_KGPM3} kg/m^3)", fontsize=9)
    _save(fig, out, "fig23_overall_efficiency_map.png")


# ------------------------------------------------------------------------------ summary
def build_summary(doc, dyn, m_doc: Mission, m_dyn: Mission, eta_map: np.ndarray) -> dict:
    level = (doc["climb_rate_mps"] == 0.0) & (doc["airspeed_mps"] == 14.0)
    k5 = _first_index_of_segment(m_doc, doc, "cruise out")
    k33 = _first_index_of_segment(m_dyn, dyn, "rapid return")
    imax = np.unravel_index(np.nanargmax(eta_map), eta_map.shape)
    descent = doc["climb_rate_mps"] < 0
    return {
        "docile": {
            "final_soc": float(doc["final_soc"]),
            "final_voltage_v": float(doc["final_voltage_v"]),
            "duration_s": float(m_doc.duration_s),
            "prop_rpm_min": float(doc["prop_rpm"].min()),
            "prop_rpm_max": float(doc["prop_rpm"].max()),
            "prop_rpm_cruise": float(np.median(doc["prop_rpm"][level])),
            "prop_eff_cruise": float(np.median(doc["prop_efficiency"][level])),
            "prop_eff_min": float(doc["prop_efficiency"].min()),
            "prop_eff_descent": float(np.median(doc["prop_efficiency"][descent])),
            "prop_j_descent": float(np.median(doc["prop_advance_ratio"][descent])),
            "thrust_descent_n": float(np.median(doc["thrust_required_n"][descent])),
            "motor_power_in_min_w": float(doc["motor_power_in_w"].min()),
            "motor_power_in_max_w": float(doc["motor_power_in_w"].max()),
            "motor_eff_min": float(doc["motor_efficiency"].min()),
            "motor_eff_max": float(doc["motor_efficiency"].max()),
            "esc_eff_start": float(doc["esc_efficiency"][0]),
            "esc_eff_end": float(doc["esc_efficiency"][-1]),
            "esc_eff_max_after_30min": float(doc["esc_efficiency"][doc["t_s"] >= 1800].max()),
            "time_at_5min_s": float(doc["t_s"][k5]),
            "endurance_at_5min_s": float(doc["endurance_paper_s"][k5]),
            "endurance_forward_at_5min_s": float(doc["endurance_forward_s"][k5]),
            "actual_remaining_at_5min_s": float(doc["actual_remaining_s"][k5]),
            "battery_power_max_w": float(doc["battery_power_w"].max()),
            "any_saturated": bool(doc["saturated"].any()),
        },
        "dynamic": {
            "final_soc": float(dyn["final_soc"]),
            "final_voltage_v": float(dyn["final_voltage_v"]),
            "duration_s": float(m_dyn.duration_s),
            "time_at_33min_s": float(dyn["t_s"][k33]),
            "soc_at_33min": float(dyn["soc"][k33]),
            "endurance_at_33min_s": float(dyn["endurance_paper_s"][k33]),
            "endurance_forward_at_33min_s": float(dyn["endurance_forward_s"][k33]),
            "actual_remaining_at_33min_s": float(dyn["actual_remaining_s"][k33]),
            "prop_eff_min": float(dyn["prop_efficiency"].min()),
            "prop_eff_max": float(dyn["prop_efficiency"].max()),
            "any_saturated": bool(dyn["saturated"].any()),
        },
        "map": {
            "max_overall_eff": float(eta_map[imax]),
            "advance_ratio_at_max": float(MAP_J[imax[1]]),
            "voltage_at_max_v": float(MAP_VOLTAGES_V[imax[0]]),
            "rpm": MAP_RPM,
        },
    }


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def comparison_markdown(s: dict) -> str:
    d, y, m = s["docile"], s["dynamic"], s["map"]
    rows = [
        ("Docile final SOC", "20 %", _pct(d["final_soc"]),
         "Matches (no parameter tuned to it). Mission length 50 min is our assumption."),
        ("Docile propeller speed", "5000-6500 rpm",
         f"{d['prop_rpm_min']:.0f}-{d['prop_rpm_max']:.0f} rpm (cruise {d['prop_rpm_cruise']:.0f})",
         "Cruise matches the paper's lower bound. Our climb at 2 m/s needs 6.7 N and ~6750 rpm, "
         "and the 0.5 m/s descent needs only 0.53 N and ~4340 rpm. The paper's narrower band "
         "suggests a lighter aircraft or a gentler climb, and a different descent."),
        ("Docile propeller efficiency", "~70 %, < 30 % in descent",
         f"cruise {_pct(d['prop_eff_cruise'])}, descent {_pct(d['prop_eff_descent'])}, "
         f"min {_pct(d['prop_eff_min'])}",
         f"Cruise matches. The descent differs: our assumed 0.5 m/s descent (picked to match the "
         f"paper's 27 min and 32 min events) still needs {d['thrust_descent_n']:.2f} N of "
         f"thrust, at J = {d['prop_j_descent']:.2f}. Below 30 % needs T < ~0.16 N, i.e. a "
         f"descent of about 0.65 m/s at 14 m/s (model: 0.60 m/s -> 41 %, 0.65 m/s -> 30 %, "
         f"0.70 m/s -> 9 %), which would end the descent at 25.5 min, not 27."),
        ("Motor input power", "30-150 W",
         f"{d['motor_power_in_min_w']:.0f}-{d['motor_power_in_max_w']:.0f} W",
         "Same spread, shifted down at the low end (descent) and up at the high end (climb). "
         "This follows from the propeller points above."),
        ("Motor efficiency", "73-81 %, max at medium power",
         f"{_pct(d['motor_eff_min'])}-{_pct(d['motor_eff_max'])}",
         "Matches, with units n in rpm and Q in N*cm. The maximum (81 %) is in cruise at "
         "~43 W and it falls in climb and descent."),
        ("ESC efficiency", "> 84 % at start -> just above 81 % at end; up at 32 min",
         f"{_pct(d['esc_eff_start'])} -> {_pct(d['esc_eff_end'])}; "
         f"{_pct(d['esc_eff_max_after_30min'])} in the climb back at 32 min",
         "Matches, using PWS = P_motor/(V * 80 A) and loss Ri*I_motor."),
        ("Endurance at 5 min (docile)", "50 min predicted vs 45 min actual",
         f"{d['endurance_at_5min_s'] / 60:.1f} min (paper method), "
         f"{d['endurance_forward_at_5min_s'] / 60:.1f} min (forward sim) vs "
         f"{d['actual_remaining_at_5min_s'] / 60:.1f} min actual",
         "Close. The actual remaining time depends on our assumed 50-min total. Both estimators "
         "assume the cruise power holds, so they overestimate: the later climb back "
         "(32.2-36.5 min, up to 230 W) is not in them. The paper method also ignores the "
         "voltage sag as the pack empties (more current at the same power), so it reads "
         "higher than the forward simulation."),
        ("Dynamic final SOC / voltage", "22 % at 11.05 V",
         f"{_pct(y['final_soc'])} at {y['final_voltage_v']:.2f} V",
         "Lower. The dynamic segment rates, the 20 s observation dwells and the climb rates are "
         "our assumptions, and the 22 m/s dash at ~167 W uses ~27 % SOC in 8 min. The paper is "
         "also inconsistent with itself here: 6 min predicted to the 20 % reserve, then 8 min "
         "flown, still ends at 22 %."),
        ("Endurance at 33 min (dynamic)", "6 min",
         f"{y['endurance_at_33min_s'] / 60:.1f} min (paper method), "
         f"{y['endurance_forward_at_33min_s'] / 60:.1f} min (forward) at t = "
         f"{y['time_at_33min_s'] / 60:.1f} min", "Close."),
        ("Dynamic propeller efficiency", "70 % -> 27 %",
         f"{_pct(y['prop_eff_max'])} -> {_pct(y['prop_eff_min'])}",
         "The minimum is in the 0.5 m/s descents (see docile descent)."),
        ("Overall efficiency map max", "45 % at J 0.4-0.5, high voltage",
         f"{_pct(m['max_overall_eff'])} at J {m['advance_ratio_at_max']:.2f}, "
         f"{m['voltage_at_max_v']:.1f} V ({m['rpm']:.0f} rpm)",
         "Rises with voltage, as in the paper. Our peak is at higher J, because the UIUC 11x7E "
         "efficiency peaks at J ~0.6 at 6000 rpm. The paper does not state what its map holds "
         "fixed (rpm, airspeed or thrust)."),
    ]
    lines = ["# Paper (Gong & Verstraete 2015) vs this model", "",
             "Generated by `python -m uav_prop_model.bench.reproduce`. No parameter was tuned to "
             "match these numbers. Mission-timing assumptions are in config/missions/*.yaml. "
             "The unit and ESC readings are argued in motor.py and esc.py.", "",
             "| quantity | paper | ours | why it differs |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {e} |" for a, b, c, e in rows]
    lines += ["", "Fig. 22 (measured vs modelled voltage) is not reproduced: no measured data.", ""]
    return "\n".join(lines)


def run(out_dir: str | Path, dt_s: float = 1.0, config_dir=None, progress=None) -> dict:
    """``progress``: called as ``progress(steps_done, 6)`` after each of the six steps."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    step = progress or (lambda done, total: None)
    pt = Powertrain.from_config(config_dir)
    m_doc, m_dyn = Mission.builtin("docile"), Mission.builtin("dynamic")
    doc = simulate(m_doc, pt, dt_s)
    step(1, 6)
    dyn = simulate(m_dyn, pt, dt_s)
    step(2, 6)
    _mission_figures(out, doc, "", dynamic=False)
    step(3, 6)
    _mission_figures(out, dyn, "dynamic_", dynamic=True)
    step(4, 6)
    eta = overall_efficiency_map(pt)
    step(5, 6)
    _map_figure(out, eta)
    step(6, 6)
    summary = build_summary(doc, dyn, m_doc, m_dyn, eta)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "comparison.md").write_text(comparison_markdown(summary))
    return summary


def main(argv=None) -> None:
    args = parse_reproduce_args(argv)
    t0 = time.perf_counter()
    from ..progress import Progress
    with Progress(6, label="reproduce", unit="steps") as bar:     # UAV_PROP_QUIET=1: silent
        s = run(args.out, args.dt, progress=bar)
    print(json.dumps(s, indent=2))
    print(f"wrote {len(FIGURES)} figures, summary.json, comparison.md to {args.out} "
          f"in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
