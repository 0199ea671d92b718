"""``make realdata``, issue 23: the real flights **with their flight condition** and an
aircraft file, beside the same flights battery-only.

    python -m uav_prop_model.bench.realdata_aircraft [--out out/realdata/aircraft]
        [--parts m100,solar_surfer,px4_bridge] [--flights 001,011] [--jobs 2]

* ``m100``: the DJI M100 flights (``../shared/data/flights/cmu_m100``) imported with the
  anemometer air speed, the climb rate and the altitude as the FlightCondition
  (``uav_prop import``), run offline with ``aircraft:=dji_m100`` and the nameplate; scored by
  :mod:`.realdata_metrics` beside the battery-only run of the same bag.
* ``solar_surfer``: the MIT Solar Surfer flight (``../shared/data/flights/solar_surfer``)
  imported with its true airspeed, baro altitude and measured density; the aircraft
  calibrated (``uav_prop calibrate``) on the log before ``CALIBRATE_UNTIL_S`` (700 s after
  t0), then run with the calibrated file and with the described file: valid airborne and the
  SOC against the coulomb count after 700 s, and the model power error of 30 s means.
* ``px4_bridge``: the real PX4 quadrotor streamed as MAVLink through the bridge
  (:mod:`.real_bridge`).
* ``payload_step``: the bench's unmodelled +40 W payload through the whole estimator
  (:mod:`.processor_scenarios`).

``results.json`` in ``--out``: per part the figures and the targets of issue 23.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..config import shared_data
from ..report.metrics import json_safe
from . import realdata_metrics as rm

CALIBRATE_UNTIL_S = 700.0          # issue 23: calibrate on the Solar Surfer before this
SOLAR_T0_S = 539.330432            # the author's t0 (PX4 time, s)
POWER_WINDOW_S = 30.0
AIRBORNE_AIRSPEED_MPS = 8.0        # Solar Surfer airborne: true airspeed above this
TARGETS = {"m100_valid_frac_airborne": (">=", 0.95), "m100_soc_rmse_vs_coulomb": ("<=", 0.03),
           "m100_voltage_rmse_airborne_v": ("<=", 0.10),
           "solar_calibrated_valid_after_700s": (">=", 0.9),
           "solar_calibrated_power_error_30s": ("<=", 0.10),
           "solar_described_soc_2sigma": (">=", 0.9),
           "px4_bridge_soc_2sigma": (">=", 0.95),
           "payload_step_soc_rmse_points": ("<=", 1.0),
           "payload_step_within_2_sigma": (">=", 0.90)}


def uav_prop(*args: str) -> None:
    """Run ``uav_prop ARGS`` (the operator's command, as its own process)."""
    import subprocess
    r = subprocess.run([sys.executable, "-m", "uav_prop_model.cli.main", *args],
                       capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError(f"uav_prop {' '.join(args)} failed (exit {r.returncode}): "
                           f"{r.stderr.strip()[-500:]}")


def import_log(source: Path, out_bag: Path) -> Path:
    """``uav_prop import SOURCE --out BAG``."""
    out_bag.parent.mkdir(parents=True, exist_ok=True)
    uav_prop("import", str(source), "--out", str(out_bag), "--overwrite")
    return out_bag


def run_bag(bag: Path, out: Path, flags: list[str], battery_only: bool = False):
    """Offline on ``bag`` with ``flags`` (``-p`` items); (FlightData, output data, estimator
    capacity, SOC-of-rest-voltage)."""
    from ..bags.io import node_params
    from ..bags.offline import run_offline
    from ..estimation import EstimatorProcessor
    from ..report.data import BATTERY, ENDURANCE, ESTIMATOR_STATE, load
    from .realdata import overrides
    over = overrides(flags)
    res = run_offline(bag, out, overwrite=True, propulsion_params=over.get("propulsion_node"),
                      estimator_params=over.get("estimator_node"),
                      remaps={"/uav_prop/flight_condition": "/unused_flight_condition"}
                      if battery_only else None)
    d = load(res.out, t0_s=0.0)     # the run's bag: its outputs and the input /battery
    b, e, st = d.series[BATTERY], d.series[ENDURANCE], d.series[ESTIMATOR_STATE]
    fd = rm.FlightData(t_s=b["t"], voltage_v=b["voltage_v"], current_a=b["current_a"],
                       est_t_s=e["t"], soc=e["soc"], soc_std=e["soc_std"],
                       endurance_s=e["endurance_s"], valid=e["valid"], state_t_s=st["t"],
                       measured_voltage_v=st["measured_v"],
                       predicted_voltage_v=st["predicted_v"])
    proc = EstimatorProcessor(node_params("estimator_node", over.get("estimator_node")))
    return fd, d, proc.filter.capacity_nominal_ah, proc.filter.circuit.soc_from_rest_voltage


def after(fd: rm.FlightData, t_from_s: float) -> rm.FlightData:
    """The flight's outputs from ``t_from_s`` on (the measured samples kept whole)."""
    k, j = fd.est_t_s >= t_from_s, fd.state_t_s >= t_from_s
    return rm.FlightData(fd.t_s, fd.voltage_v, fd.current_a, fd.est_t_s[k], fd.soc[k],
                         fd.soc_std[k], fd.endurance_s[k], fd.valid[k], fd.state_t_s[j],
                         fd.measured_voltage_v[j], fd.predicted_voltage_v[j])


def power_error_30s(d, t_from_s: float) -> dict:
    """Model battery power (PropulsionState) vs measured V x I in 30 s means from
    ``t_from_s``: both averaged over the valid model samples of each window (the measured
    power interpolated to their times), windows with >= 80 % valid model samples and a
    measured mean above 50 W (airborne); relative errors."""
    from ..report.data import BATTERY, PROPULSION
    p, b = d.series[PROPULSION], d.series[BATTERY]
    errs = []
    t = t_from_s if math.isfinite(t_from_s) else float(b["t"][0])
    while t + POWER_WINDOW_S <= b["t"][-1]:
        sp = (p["t"] >= t) & (p["t"] < t + POWER_WINDOW_S)
        ok = sp & (p["valid"] > 0.5) & np.isfinite(p["power_w"])
        if sp.sum() >= 10 and ok.sum() >= 0.8 * sp.sum():
            meas = float(np.mean(np.interp(p["t"][ok], b["t"], b["power_w"])))
            if meas > 50.0:
                errs.append((float(np.mean(p["power_w"][ok])) - meas) / meas)
        t += POWER_WINDOW_S
    e = np.array(errs)
    return {"windows": int(e.size),
            "rms_rel": float(np.sqrt(np.mean(e ** 2))) if e.size else math.nan,
            "mean_rel": float(np.mean(e)) if e.size else math.nan,
            "max_abs_rel": float(np.max(np.abs(e))) if e.size else math.nan}


def score(fd, cap_ah, ocv) -> dict:
    m, _ = rm.flight_metrics(fd, cap_ah, ocv)
    return {k: m.get(k, math.nan) for k in ("valid_frac_airborne", "soc_rmse_vs_coulomb",
                              "soc_2sigma_coverage", "voltage_rmse_airborne_v",
                              "n_airborne_outputs")}


# ----------------------------------------------------------------------------- the parts
def m100_flight(csv_path: str, out_dir: str) -> dict:
    """One M100 flight: imported with its flight condition, run with the aircraft file and
    battery-only (the same bag, the flight condition not fed)."""
    from .realdata import PACK_FLAGS
    out = Path(out_dir)
    bag = import_log(Path(csv_path), out / "bags" / Path(csv_path).stem)
    flags = list(PACK_FLAGS) + ["aircraft:=dji_m100"]
    row = {}
    for kind, only in (("flight_condition", False), ("battery_only", True)):
        fd, d, cap, ocv = run_bag(bag, out / "bags" / f"{bag.name}_{kind}", flags, only)
        row[kind] = score(fd, cap, ocv)
        if not only:
            row[kind]["model_power_error_30s"] = power_error_30s(d, -math.inf)
    return row


def m100(data_dir: Path, out: Path, flights: list[str] | None, jobs: int) -> dict:
    from concurrent.futures import ProcessPoolExecutor
    csvs = sorted(data_dir.glob("flight_*.csv"))
    if flights:
        csvs = [c for c in csvs if c.stem.split("_")[-1] in flights or c.stem in flights]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as ex:
        rows = dict(zip((c.stem for c in csvs),
                        ex.map(m100_flight, map(str, csvs), [str(out)] * len(csvs))))
    med = {kind: {k: float(np.nanmedian([r[kind][k] for r in rows.values()]))
                  for k in ("valid_frac_airborne", "soc_rmse_vs_coulomb",
                            "soc_2sigma_coverage", "voltage_rmse_airborne_v")}
           for kind in ("flight_condition", "battery_only")}
    return {"flights": rows, "median": med}


def solar_surfer(data_dir: Path, out: Path) -> dict:
    """Calibrated before 700 s, then both aircraft files after 700 s (module docstring)."""
    bag = import_log(data_dir, out / "bags" / "solar_surfer")
    cal = out / "solar_surfer_calibrated.yaml"
    uav_prop("calibrate", str(bag), "--aircraft", "solar_surfer", "--out", str(cal),
             "--until-s", f"{SOLAR_T0_S + CALIBRATE_UNTIL_S:.3f}")
    res = {"calibrated_file": str(cal)}
    t_from = SOLAR_T0_S + CALIBRATE_UNTIL_S
    for kind, aircraft in (("calibrated", str(cal)), ("described", "solar_surfer"),
                           ("battery_only", "solar_surfer")):
        fd, d, cap, ocv = run_bag(bag, out / "bags" / f"solar_surfer_{kind}",
                                  [f"aircraft:={aircraft}"], kind == "battery_only")
        row = {"whole_flight": score(fd, cap, ocv),
               "after_700s": score(after(fd, t_from), cap, ocv),
               "capacity_ah_assumed": cap}
        if kind != "battery_only":
            row["model_power_error_30s_after_700s"] = power_error_30s(d, t_from)
        res[kind] = row
    return res


def verdicts(r: dict) -> dict:
    got = {}
    if "m100" in r:
        med = r["m100"]["median"]["flight_condition"]
        got |= {"m100_valid_frac_airborne": med["valid_frac_airborne"],
                "m100_soc_rmse_vs_coulomb": med["soc_rmse_vs_coulomb"],
                "m100_voltage_rmse_airborne_v": med["voltage_rmse_airborne_v"]}
    if "solar_surfer" in r:
        s = r["solar_surfer"]
        got |= {"solar_calibrated_valid_after_700s":
                s["calibrated"]["after_700s"]["valid_frac_airborne"],
                "solar_calibrated_power_error_30s":
                s["calibrated"]["model_power_error_30s_after_700s"]["rms_rel"],
                "solar_described_soc_2sigma": s["described"]["whole_flight"]
                ["soc_2sigma_coverage"]}
    if "px4_bridge" in r:
        got["px4_bridge_soc_2sigma"] = r["px4_bridge"]["flight_condition"]["metrics"][
            "soc_2sigma_coverage"]
    if "payload_step" in r:
        got |= {"payload_step_soc_rmse_points": r["payload_step"]["soc_rmse_points"],
                "payload_step_within_2_sigma": r["payload_step"]["within_2_sigma"]}
    out = {}
    for k, v in got.items():
        op, goal = TARGETS[k]
        ok = math.isfinite(v) and (v >= goal if op == ">=" else v <= goal)
        out[k] = {"value": v, "target": f"{op} {goal:g}", "met": ok}
    return out


def main(argv: list[str] | None = None) -> int:
    from . import real_bridge
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.realdata_aircraft",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out/realdata/aircraft")
    ap.add_argument("--parts", default="m100,solar_surfer,px4_bridge,payload_step")
    ap.add_argument("--flights", default=None, help="M100 subset, e.g. 001,011")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--merge-into", default="", metavar="RESULTS_JSON",
                    help="also write the figures under 'aircraft' into this results.json "
                         "(make realdata: out/realdata/results.json)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    parts, t0 = a.parts.split(","), time.perf_counter()
    res: dict = {}
    if "m100" in parts:
        res["m100"] = m100(shared_data("flights", "cmu_m100"), out,
                           a.flights.split(",") if a.flights else None, a.jobs)
    if "solar_surfer" in parts:
        res["solar_surfer"] = solar_surfer(shared_data("flights", "solar_surfer"), out)
    if "px4_bridge" in parts:
        log = real_bridge.default_log()
        res["px4_bridge"] = {"flight_condition": real_bridge.run(log, None, True),
                             "battery_only": real_bridge.run(log, None, False)}
    if "payload_step" in parts:
        from .processor_scenarios import run as run_scenario
        res["payload_step"] = run_scenario("dynamic_payload_step")
    res["targets"] = verdicts(res)
    res["wall_s"] = time.perf_counter() - t0
    (out / "results.json").write_text(json.dumps(json_safe(res), indent=2) + "\n")
    merge = Path(a.merge_into) if a.merge_into else None
    if merge is not None and merge.is_file():
        whole = json.loads(merge.read_text())
        whole["aircraft"] = json_safe(res)
        merge.write_text(json.dumps(whole, indent=2) + "\n")
    for k, v in res["targets"].items():
        print(f"{k:36s} {v['value']:.3f}  target {v['target']:8s} "
              f"{'met' if v['met'] else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
