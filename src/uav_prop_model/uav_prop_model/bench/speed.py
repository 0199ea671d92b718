"""Speed of the bench: one powertrain solve, one filter step, a mission through the filter
and through the estimator node's ROS-free processor.

Side by side with another checkout (the previous figures in one run, on a busy machine the
only comparison that means anything)::

    python -m uav_prop_model.bench.speed --against OLD_CHECKOUT [--rounds 3] [--quick]

runs :func:`measure_speed` in a fresh process of each tree in turn, ``--rounds`` times, and
prints each round's figures and the new/old ratio of their medians."""
from __future__ import annotations

import statistics
import time

from ..battery.chemistry import BatteryParams
from ..battery.circuit import BatteryCircuit
from ..filters import BatteryEKF, EstimatorConfig
from .scenarios import DT_S


def _median_us(fn, number: int, repeat: int) -> float:
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs)


def measure_speed(params: BatteryParams, ekf_cfg: EstimatorConfig, adaptive_cfg,
                  docile_data: dict, quick: bool = False) -> dict:
    from ..propulsion.aerodynamics import FlightCondition
    from ..filters import AdaptiveBatteryEKF
    from ..propulsion.powertrain import Powertrain

    rep = 3 if quick else 7
    pt = Powertrain.from_config()
    x = pt.initial_state(0.8)
    fc = FlightCondition(14.0, 0.0, 304.8)
    solve_us = _median_us(lambda: pt.solve(fc, x), 300 if quick else 2000, rep)
    c = BatteryCircuit(params)
    ekf = BatteryEKF(c, ekf_cfg, soc0=0.8)
    ekf.initialize(11.8, 7.0)
    ekf_us = _median_us(lambda: ekf.step(7.0, 11.75, 0.1), 500 if quick else 5000, rep)
    aekf = AdaptiveBatteryEKF(c, ekf_cfg, adaptive_cfg, soc0=0.8)
    aekf.initialize(11.8, 7.0)
    aekf_us = _median_us(lambda: aekf.step(7.0, 11.75, 0.1), 300 if quick else 3000, rep)
    im, vm = docile_data["current_meas_a"].tolist(), docile_data["voltage_meas_v"].tolist()
    sim_s = (len(im) - 1) * DT_S

    def ekf_mission():
        f = BatteryEKF(c, ekf_cfg, soc0=1.0)
        st = f.step
        for k in range(len(im)):
            st(im[k], vm[k], DT_S)

    runs = []
    for _ in range(rep):
        t0 = time.perf_counter()
        ekf_mission()
        runs.append(time.perf_counter() - t0)
    x_rt_ekf = sim_s / statistics.median(runs)
    out = {"solve_us": solve_us, "ekf_us": ekf_us, "ekf_adaptive_us": aekf_us,
           "mission_x_realtime_battery_ekf": x_rt_ekf, "mission_sim_s": sim_s,
           "repeats": rep}
    proc = _processor_x_realtime(im, vm, min(rep, 3))
    out["mission_x_realtime_estimator_processor"] = proc
    out["mission_x_realtime"] = proc
    out["mission_x_realtime_code_path"] = "estimation.EstimatorProcessor.on_battery"
    return out


def _processor_x_realtime(im, vm, rep: int):
    """Docile mission through the estimator node's processor (ROS-free, as the node runs it
    minus the message conversions)."""
    from ..estimation import BatterySample, EstimatorProcessor

    msgs = [BatterySample.discharging(k * DT_S, float(vm[k]), float(im[k]))
            for k in range(len(im))]
    sim_s = (len(im) - 1) * DT_S
    runs = []
    for _ in range(rep):
        proc = EstimatorProcessor({"initial_soc": 1.0})
        on = proc.on_battery
        t0 = time.perf_counter()
        for k, m in enumerate(msgs):
            on(m, k * DT_S)
        runs.append(time.perf_counter() - t0)
    return sim_s / statistics.median(runs)


# measure_speed in a tree of its own (run as ``python -c``; only APIs both trees have)
_ONE_TREE = """
import gc, json, sys
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.filters import EstimatorConfig
from uav_prop_model.bench.settings import load_bench_config
from uav_prop_model.bench.scenarios import all_scenarios, mission_profile, simulate_truth
from uav_prop_model.bench.speed import measure_speed
params = BatteryParams.from_yaml()
_, adaptive_cfg, _ = load_bench_config()
docile = all_scenarios(missions=("docile",), variants=("nominal",))[0]
data = simulate_truth(docile, params, mission_profile("docile"))
gc.collect()
print(json.dumps(measure_speed(params, EstimatorConfig.from_yaml(), adaptive_cfg, data,
                               sys.argv[1] == "quick")))
"""
FIGURES = ("solve_us", "ekf_us", "ekf_adaptive_us", "mission_x_realtime_battery_ekf",
           "mission_x_realtime")


def _in_tree(root, quick: bool) -> dict:
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(root).resolve()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(root / "src" / "uav_prop_model"), os.environ.get("PYTHONPATH", "")]),
        UAV_PROP_CONFIG_DIR=str(root / "config"))
    out = subprocess.run([sys.executable, "-c", _ONE_TREE, "quick" if quick else "full"],
                         env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.speed",
                                 description="The bench's speed figures of this tree next "
                                 "to another checkout's, alternated in fresh processes.")
    ap.add_argument("--against", required=True, help="the other checkout (its root)")
    ap.add_argument("--tree", default=str(Path(__file__).resolve().parents[4]),
                    help="this checkout's root (default: the one this file is in)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    for k in range(a.rounds):
        for tag, root in (("old", a.against), ("new", a.tree)):
            runs[tag].append(_in_tree(root, a.quick))
            print(f"round {k + 1} {tag}: " + ", ".join(
                f"{f} {runs[tag][-1][f]:.1f}" for f in FIGURES), flush=True)
    for f in FIGURES:
        old = statistics.median(r[f] for r in runs["old"])
        new = statistics.median(r[f] for r in runs["new"])
        print(f"{f:32s} old {old:9.1f}  new {new:9.1f}  new/old {new / old:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
