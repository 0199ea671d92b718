"""``make realdata``: the estimator on 21 real DJI M100 flights, configured from the nameplate only.

    python -m uav_prop_model.bench.realdata [--data DIR] [--out out/realdata]
        [--flights 001,011] [--jobs 2] [-p NAME:=VALUE ...]

For each ``flight_NNN.csv`` of ``--data`` (default ``../shared/data/flights/cmu_m100``;
columns and provenance in its SOURCE.md, CC BY 4.0, Rodrigues et al. 2021):

1. **convert** time, battery voltage and current into a rosbag2 bag with the project's own
   writer (:class:`~uav_prop_model.bags.io.BagWriter`): battery only,
   ``sensor_msgs/BatteryState`` on ``/mavros/battery`` in the MAVROS convention (current
   **negative discharging**: the CSV's positive-discharging current is negated; percentage,
   capacity and temperature NaN = not reported; stamps = ``T0_S`` + the CSV time). The
   anemometer air speed is not a fixed-wing airspeed (a multirotor's, relative to the
   vehicle) and is not used: no FlightCondition, so the estimator runs alone on V x I.
2. **run the offline runner** (:func:`~uav_prop_model.bags.offline.run_offline`, then its
   flight report, :func:`~uav_prop_model.report.html.write_report`) on it with ``--remap
   /mavros/battery:=/battery`` and nothing but the pack's nameplate: ``-p
   pack_cells_series:=6 -p pack_capacity_ah:=4.5`` (:data:`PACK_FLAGS`, applied to every node
   that declares them, as on the command line).
3. **score** the outputs (:mod:`.realdata_metrics`, definitions there) and plot the flight
   (``flight_NNN.png``: voltage measured vs one-step predicted with the current; SOC +/- 2
   sigma vs the coulomb count and the rest-voltage SOC; endurance with the steady-load
   windows).

``results.json``: per flight the metrics, phases and notes; over flights the median, min,
max and the issue 11 target verdicts; the parameters and the equivalent command line.
``results.md``: the same as a markdown table (docs/realdata.md quotes it).
Extra ``-p`` items are passed on (for experiments; the headline run uses none).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..config import shared_data
from ..bags.flight_csv import M100_T0_S, read_csv_columns
from ..report.metrics import json_safe
from . import realdata_metrics as rm

PACK_CELLS, PACK_CAPACITY_AH = 6, 4.5
PACK_FLAGS = [f"pack_cells_series:={PACK_CELLS}", f"pack_capacity_ah:={PACK_CAPACITY_AH}"]
BAG_TOPIC = "/mavros/battery"
REMAP = {BAG_TOPIC: "/battery"}
T0_S = M100_T0_S              # stamp of CSV time 0 (2020-09-13, the dataset's year)
COLUMNS = ("time", "battery_voltage", "battery_current")


def default_data_dir() -> Path:
    return shared_data("flights", "cmu_m100")


# ----------------------------------------------------------------------------- convert
def read_flight_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time [s], voltage [V], current [A, positive discharging]) of one CSV; strictly
    increasing time. ValueError naming the file on a missing column or bad row (the CSV
    reader of :mod:`~uav_prop_model.bags.flight_csv`, battery columns only)."""
    c = read_csv_columns(path, COLUMNS)
    return c["time"], c["battery_voltage"], c["battery_current"]


def write_battery_bag(t_s, voltage_v, current_a, out: str | Path) -> Path:
    """A battery-only bag: sensor_msgs/BatteryState on BAG_TOPIC, MAVROS sign (I < 0 out)."""
    from ..ros import conversions as cv
    from ..bags.io import NS_PER_S, BagWriter
    from ..bags.qos import qos_profile

    with BagWriter(out, overwrite=True,
                   custom_data={"uav_prop.source": "cmu_m100 CSV (CC BY 4.0)"}) as w:
        w.add_topic(BAG_TOPIC, "sensor_msgs/msg/BatteryState", [qos_profile(False, 10)])
        for t, v, i in zip(t_s, voltage_v, current_a):
            stamp = T0_S + float(t)
            w.write(BAG_TOPIC, int(round(stamp * NS_PER_S)),
                    cv.make_battery_state(stamp, float(v), float(i)))
    return Path(out)


# ----------------------------------------------------------------------------- configure
def overrides(flags: list[str]) -> dict:
    from ..bags.offline import cli_nodes
    from ..ros.param_overrides import apply_overrides
    return apply_overrides(flags, cli_nodes())


def pack_ocv_soc(over: dict):
    """SOC-of-rest-voltage of the pack the estimator is configured with."""
    from ..bags.io import node_params
    from ..estimation import EstimatorProcessor
    proc = EstimatorProcessor(node_params("estimator_node", over.get("estimator_node")))
    return proc.filter.circuit.soc_from_rest_voltage


# ----------------------------------------------------------------------------- one flight
def flight_data(csv_t, csv_v, csv_i, out_bag: Path) -> rm.FlightData:
    from ..report.data import ENDURANCE, ESTIMATOR_STATE, load
    d = load(out_bag, t0_s=0.0)             # stamps as published: the CSV's clock + T0_S
    e, st = d.series[ENDURANCE], d.series[ESTIMATOR_STATE]
    return rm.FlightData(
        t_s=T0_S + csv_t, voltage_v=csv_v, current_a=csv_i, est_t_s=e["t"],
        soc=e["soc"], soc_std=e["soc_std"], endurance_s=e["endurance_s"],
        valid=e["valid"], state_t_s=st["t"], measured_voltage_v=st["measured_v"],
        predicted_voltage_v=st["predicted_v"])


def run_flight(csv_path: str, out_dir: str, flags: list[str]) -> dict:
    """Convert, run, score and plot one flight; the per-flight entry of results.json."""
    from ..bags.offline import run_offline
    from ..report.html import write_report

    csv_path, out_dir = Path(csv_path), Path(out_dir)
    name = csv_path.stem
    bags = out_dir / "bags"
    bags.mkdir(parents=True, exist_ok=True)
    t, v, i = read_flight_csv(csv_path)
    bag = write_battery_bag(t, v, i, bags / name)
    over = overrides(flags)
    res = run_offline(bag, bags / (name + "_out"), remaps=REMAP, overwrite=True,
                      propulsion_params=over.get("propulsion_node"),
                      estimator_params=over.get("estimator_node"))
    write_report(res.out, out_dir / (name + "_report"), log=lambda text: None)
    d = flight_data(t, v, i, res.out)
    m, ph = rm.flight_metrics(d, PACK_CAPACITY_AH, pack_ocv_soc(over))
    png = plot_flight(name, d, m, ph, out_dir / f"{name}.png")
    return {"metrics": m, "phases": {**ph.as_dict(), "t0_stamp_s": T0_S},
            "samples": int(len(t)), "duration_s": float(t[-1] - t[0]),
            "offline_wall_s": res.wall_s, "offline_x_real_time": res.x_real_time,
            "plot": str(png), "report": str(out_dir / (name + "_report"))}


def plot_flight(name: str, d: rm.FlightData, m: dict, ph: rm.Phases, path: Path) -> Path:
    """Voltage/current, SOC vs coulomb count, endurance with steady windows (one PNG)."""
    from ..report.plots import pyplot, save_png

    plt = pyplot()
    t0 = d.t_s[0]
    rel = lambda x: np.asarray(x, dtype=float) - t0   # noqa: E731
    fig, ax = plt.subplots(3, 1, figsize=(10, 10), sharex=True)
    ax[0].plot(rel(d.t_s), d.voltage_v, ".", ms=2, color="0.5", label="measured")
    ax[0].plot(rel(d.state_t_s), d.predicted_voltage_v, "C1-", lw=0.8,
               label=f"one-step predicted (airborne RMSE "
                     f"{m['voltage_rmse_airborne_v']:.3f} V)")
    ax[0].set_ylabel("voltage [V]")
    ax[0].legend(loc="lower left", fontsize=8)
    ai = ax[0].twinx()
    ai.plot(rel(d.t_s), d.current_a, "C2-", lw=0.6)
    ai.set_ylabel("current [A]", color="C2")
    te = rel(d.est_t_s)
    ax[1].plot(te, d.soc, "C0-", lw=1, label="estimated SOC")
    ax[1].fill_between(te, d.soc - 2 * d.soc_std, d.soc + 2 * d.soc_std, color="C0",
                       alpha=0.2, label="±2σ")
    ok = d.valid > 0.5
    ax[1].plot(te[ok], d.soc[ok], "C0.", ms=2, label="valid outputs")
    if math.isfinite(m.get("soc_at_takeoff", math.nan)):
        fl = (d.est_t_s >= ph.t_takeoff_s) & (d.est_t_s <= ph.t_landing_s)
        ref = rm.coulomb_soc(d, m["coulomb_from_s"], m["soc_at_takeoff"], PACK_CAPACITY_AH,
                             d.est_t_s[fl])
        ax[1].plot(te[fl], ref, "k--", lw=1.2,
                   label=f"coulomb count (RMSE {m['soc_rmse_vs_coulomb']:.3f}, 2σ cover "
                         f"{m['soc_2sigma_coverage']:.0%})")
    if math.isfinite(m.get("soc_rest_ocv", math.nan)):
        ax[1].plot([rel(ph.rest_end_s)], [m["soc_rest_ocv"]], "rs",
                   label=f"SOC of the rest voltage (gap {m['soc_rest_gap']:+.3f})")
    lo = np.nanmin(np.r_[d.soc, 0.0]) if np.isfinite(d.soc).any() else 0.0
    ax[1].set_ylim(max(-0.1, lo - 0.05), 1.05)
    ax[1].set_ylabel("SOC [-]")
    ax[1].legend(loc="lower left", fontsize=8)
    fin = np.isfinite(d.endurance_s)
    ax[2].plot(te[fin], d.endurance_s[fin] / 60, "C0-", lw=1, label="endurance (all outputs)")
    for k, (a, b) in enumerate(ph.steady_windows):
        ax[2].axvspan(rel(a), rel(b), color="C2", alpha=0.15,
                      label="steady-load window" if k == 0 else None)
    if math.isfinite(ph.t_takeoff_s):   # scale to the settled flight, not the rest/take-off
        fl = fin & (d.est_t_s >= ph.t_takeoff_s + rm.SETTLE_S) & (d.est_t_s <= ph.t_landing_s)
        if fl.any():
            top = float(np.percentile(d.endurance_s[fl], 98)) / 60
            ax[2].set_ylim(0, max(1.0, 1.5 * top))
    ax[2].set_ylabel("endurance [min]")
    ax[2].set_xlabel("time [s]")
    ax[2].set_title(f"d endurance/dt in steady windows: median {m['endurance_slope']:.2f} "
                    f"(ideal -1)", fontsize=9)
    ax[2].legend(loc="upper right", fontsize=8)
    for a in ax:
        if math.isfinite(ph.t_takeoff_s):
            a.axvspan(rel(ph.t_takeoff_s), rel(ph.t_landing_s), color="0.9", zorder=-10)
    ax[0].set_title(f"{name}: DJI M100, 6S 4.5 Ah, estimator from the nameplate "
                    f"(valid airborne {m['valid_frac_airborne']:.0%})")
    save_png(fig, path, dpi=100)
    return path


# ----------------------------------------------------------------------------- all flights
def run_all(data_dir: str | Path, out_dir: str | Path, flights: list[str] | None = None,
            jobs: int = 1, extra_flags: list[str] | None = None) -> dict:
    """Every flight (or ``flights``: names like ``001``) -> results dict (also written)."""
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    csvs = sorted(data_dir.glob("flight_*.csv"))
    if flights:
        want = {f"flight_{f}" if not f.startswith("flight_") else f for f in flights}
        csvs = [c for c in csvs if c.stem in want]
        missing = sorted(want - {c.stem for c in csvs})
        if missing:
            raise ValueError(f"{data_dir}: no {', '.join(missing)}.csv")
    if not csvs:
        raise ValueError(f"{data_dir}: no flight_*.csv files")
    out_dir.mkdir(parents=True, exist_ok=True)
    flags = list(PACK_FLAGS) + list(extra_flags or [])
    overrides(flags)          # refuse a bad -p before any work
    t0 = time.perf_counter()
    args = [(str(c), str(out_dir), flags) for c in csvs]
    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as ex:
            rows = list(ex.map(run_flight, *zip(*args)))
    else:
        rows = [run_flight(*a) for a in args]
    per = {c.stem: r for c, r in zip(csvs, rows)}
    cmd = ("python -m uav_prop_model.cli.offline out/realdata/bags/<flight> --out "
           "out/realdata/bags/<flight>_out --remap /mavros/battery:=/battery "
           + " ".join(f"-p {f}" for f in flags))
    results = {
        "data": str(data_dir), "parameters": flags,
        "equivalent_command": cmd, "capacity_ah_for_coulomb_count": PACK_CAPACITY_AH,
        "definitions": "uav_prop_model/bench/realdata_metrics.py (module docstring)",
        "wall_s": time.perf_counter() - t0, "jobs": jobs,
        "median": rm.summarize({k: v["metrics"] for k, v in per.items()}),
        "flights": per,
    }
    (out_dir / "results.json").write_text(json.dumps(json_safe(results), indent=2) + "\n")
    (out_dir / "results.md").write_text(table(results) + "\n")
    return results


SHORT = {"valid_frac_airborne": "valid_frac_airborne", "soc_rmse_vs_coulomb": "soc_rmse_vs_cc",
         "soc_2sigma_coverage": "2σ coverage", "voltage_rmse_airborne_v": "v_rmse_air [V]",
         "soc_rest_gap": "soc_rest_gap", "endurance_slope": "endurance_slope"}


def table(results: dict) -> str:
    """Markdown table: one row per flight, then median, target and verdict rows."""
    cols = rm.METRICS
    fmt = lambda v: "n/a" if v is None or not math.isfinite(v) else f"{v:.3f}"  # noqa: E731
    lines = ["| flight | " + " | ".join(SHORT[c] for c in cols) + " | notes |",
             "|---" * (len(cols) + 2) + "|"]
    for name, r in results["flights"].items():
        notes = "; ".join(r["phases"]["notes"])
        lines.append(f"| {name} | " + " | ".join(fmt(r["metrics"].get(c)) for c in cols)
                     + f" | {notes} |")
    med = results["median"]
    lines.append("| **median** | " + " | ".join(
        f"**{fmt(med[c]['median'])}** ({med[c]['n_flights']})" for c in cols) + " | |")
    lines.append("| target | " + " | ".join(med[c]["target"] for c in cols) + " | |")
    lines.append("| met (median, no flight > 2x) | " + " | ".join(
        "yes" if med[c]["met"] else "no" for c in cols) + " | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from ..ros.param_overrides import add_argument
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.realdata",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="directory of flight_NNN.csv "
                    "(default ../shared/data/flights/cmu_m100)")
    ap.add_argument("--out", default="out/realdata")
    ap.add_argument("--flights", default=None, help="comma-separated subset, e.g. 001,011")
    ap.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    add_argument(ap)
    a = ap.parse_args(argv)
    from ..config import ConfigError
    from ..bags.io import BagError
    from ..params import ParameterError
    try:
        res = run_all(a.data or default_data_dir(), a.out,
                      a.flights.split(",") if a.flights else None, max(1, a.jobs), a.param)
    except (ValueError, BagError, ConfigError, ParameterError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"realdata: {len(res['flights'])} flights, "
          f"{' '.join('-p ' + f for f in res['parameters'])}, {res['wall_s']:.1f} s wall")
    print(table(res))
    far = {k: v["metrics"].get("n_valid_far_off", 0) for k, v in res["flights"].items()}
    print(f"valid in-flight outputs > {rm.FAR_OFF_SOC:g} and 2 sigma from the coulomb count: "
          f"{sum(far.values())} ({', '.join(f'{k} {n}' for k, n in far.items() if n) or 'none'})")
    print(f"results: {Path(a.out) / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
