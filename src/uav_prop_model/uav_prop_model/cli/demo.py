"""make demo: the paper's UAV flies a mission through the real DDS graph, faster than real time.

    python -m uav_prop_model.cli.demo --mission docile --speed 0 --out out/demo [-p NAME:=VALUE]

``-p NAME:=VALUE`` (repeatable) sets one parameter of every node that declares NAME, after the
params files and the demo's own flags, validated like the params files
(:mod:`~..ros.param_overrides`; e.g. ``-p gate_sigma:=4.0``, ``-p voltage_noise_std_v:=0.04``;
``aircraft:=NAME`` or ``--aircraft NAME`` is ``-p aircraft:=NAME``).

All four nodes (mission_player, propulsion_node, battery_sim, estimator_node) run in this
process on one executor and talk over DDS topics only; a recorder node subscribes to the
topics like any other node (``ros2 bag record`` would). Sim time comes from the player's
/clock (``--speed 0``: as fast as the graph keeps up, bounded-lead lockstep; ``--speed 1``:
real time). The estimator starts from its own guess (initial SOC from the first voltage,
under load) while the truth pack starts at ``--true-initial-soc`` (0.95) and (battery_sim)
differs from the estimator's model (usable charge -3 %, resistances +10 %), so convergence and
errors are honest.

Outputs in ``--out``: soc.png, endurance.png, voltage.png, efficiency.png and forecast.png
(:mod:`.demo_plots`), summary.json, summary.txt, and the recorded bag (``--bag``, default
OUT/bag, for ``uav_prop report``). Metrics: the report's, one definition
(:func:`~..report.metrics.truth_metrics` over the valid estimates: SOC RMSE from 120 s,
endurance error median / p90 / bounds coverage from 300 s against the time the TRUE SOC
reaches the estimator's ``reserve_soc`` -- or, not reached within the mission, the truth
continued at its own rate of the last 120 s), worded by
:func:`~..report.metrics.truth_rows` (SOC in %, its errors in percentage points).
"""
from __future__ import annotations

import gc
import json
import math
import os
import sys
import time
from array import array
from pathlib import Path

import numpy as np
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState, PlanForecast, PropulsionState

from ..config import ConfigError
from ..progress import Progress
from ..report.metrics import percent, truth_metrics, truth_rows
from ..ros import conversions as cv
from ..ros import param_overrides, topics
from ..params import ParameterError
from . import demo_forecast
from .demo_args import parse_args
from .demo_plots import plots

_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


class Series:
    """Fixed-width rows of floats in one flat ``array('d')``: not tracked by the garbage
    collector (a list of 10^5 tuples made every gen-2 collection slower: the demo lost a third
    of its speed over a mission), cheap to turn into a numpy array."""

    def __init__(self, ncol: int):
        self.ncol = ncol
        self.buf = array("d")

    def append(self, row) -> None:
        self.buf.extend(row)

    def __len__(self) -> int:
        return len(self.buf) // self.ncol

    def __bool__(self) -> bool:
        return len(self.buf) > 0

    def last(self) -> tuple:
        return tuple(self.buf[-self.ncol:])

    def numpy(self) -> np.ndarray:
        return np.frombuffer(self.buf, dtype=float).reshape(-1, self.ncol).copy()


class Recorder(Node):
    """Subscribes to the graph's outputs and keeps the numbers (like ``ros2 bag record``)."""

    def __init__(self, **kwargs):
        super().__init__("demo_recorder", **kwargs)
        self.counts: dict[str, int] = {}
        self.truth, self.meas, self.end = Series(4), Series(3), Series(11)
        self.est, self.prop, self.bat_est = Series(4), Series(8), Series(2)
        sub = self.create_subscription
        sub(BatteryState, topics.BATTERY_TRUTH, self._cb(topics.BATTERY_TRUTH, self.on_truth),
            _QOS)
        sub(BatteryState, topics.BATTERY, self._cb(topics.BATTERY, self.on_meas), _QOS)
        sub(EnduranceEstimate, topics.ENDURANCE, self._cb(topics.ENDURANCE, self.on_end), _QOS)
        sub(EstimatorState, topics.ESTIMATOR_STATE, self._cb(topics.ESTIMATOR_STATE,
                                                             self.on_est), _QOS)
        sub(PropulsionState, topics.PROPULSION_STATE, self._cb(topics.PROPULSION_STATE,
                                                               self.on_prop), _QOS)
        sub(BatteryState, topics.BATTERY_ESTIMATE, self._cb(topics.BATTERY_ESTIMATE,
                                                            self.on_bat_est), _QOS)
        self.fc = Series(demo_forecast.COLS)
        sub(PlanForecast, topics.PLAN_FORECAST, self._cb(
            topics.PLAN_FORECAST, lambda m: self.fc.append(demo_forecast.row(m))), _QOS)

    def _cb(self, topic, fn):
        def cb(msg):
            self.counts[topic] = self.counts.get(topic, 0) + 1
            fn(msg)
        return cb

    @staticmethod
    def _t(msg) -> float:
        return cv.stamp_to_s(msg.header.stamp)

    def on_truth(self, m):
        self.truth.append((self._t(m), m.percentage, m.voltage, -m.current))

    def on_meas(self, m):
        self.meas.append((self._t(m), m.voltage, -m.current))

    def on_end(self, m):
        self.end.append((self._t(m), m.soc, m.soc_std, m.endurance_s, m.endurance_lower_s,
                         m.endurance_upper_s, m.range_m, m.power_draw_w, float(m.valid),
                         m.reserve_soc, m.bound_sigma))

    def on_est(self, m):
        self.est.append((self._t(m), m.measured_voltage_v, m.predicted_voltage_v,
                         m.innovation_v))

    def on_prop(self, m):
        self.prop.append((self._t(m), m.propeller.efficiency, m.motor.efficiency,
                          m.esc.efficiency, m.overall_efficiency, m.esc.input_voltage_v,
                          m.predicted_battery_power_w, float(m.valid)))

    def on_bat_est(self, m):
        self.bat_est.append((self._t(m), m.percentage))


def status_note(rec: Recorder) -> str:
    """The demo's live figures after its progress bar (sim time, speed, ETA): SOC true and
    estimated ± σ, voltage, endurance [bounds], range, the plan forecast."""
    soc_t = rec.truth.last()[1] if rec.truth else math.nan
    v = rec.meas.last()[1] if rec.meas else math.nan
    if rec.end:
        _, soc, sd, e, lo, hi, rng, *_ = rec.end.last()
    else:
        soc = sd = e = lo = hi = rng = math.nan
    return (f"SOC true {soc_t:.3f} est {soc:.3f}±{sd:.3f} | V {v:6.2f} | endurance "
            f"{e / 60:5.1f} min [{lo / 60:5.1f}, {hi / 60:5.1f}] | range {rng / 1000:5.1f} km"
            + demo_forecast.progress_text(rec.fc.last() if rec.fc else None))


def _drain(graph, rec: Recorder, timeout_s: float = 2.0) -> None:
    """Spin until no more messages arrive (the last ticks' outputs in flight)."""
    t_end = time.monotonic() + timeout_s
    last = -1
    while time.monotonic() < t_end:
        n = sum(rec.counts.values())
        if n == last:
            break
        last = n
        graph.spin_until(lambda: False, timeout_s=0.2)


def metrics(rec: Recorder, graph, sim_s: float, wall_s: float) -> dict:
    truth, end, prop = rec.truth.numpy(), rec.end.numpy(), rec.prop.numpy()
    out: dict = {"sim_s": round(sim_s, 3), "wall_s": round(wall_s, 3),
                 "speed_x_real_time": round(sim_s / wall_s, 2) if wall_s > 0 else None}
    out["final_soc_true"] = float(truth[-1, 1]) if len(truth) else None
    out["final_soc_est"] = float(end[-1, 1]) if len(end) else None
    if len(end) and len(truth):
        out["initial_soc_est"] = float(end[0, 1])
        out["initial_soc_err"] = float(end[0, 1] - np.interp(end[0, 0], truth[:, 0],
                                                             truth[:, 1]))
    if len(truth) and len(end):
        reserve = float(end[-1, 9])
        out.update(truth_metrics(end[:, 0], end[:, 1], end[:, 8], end[:, 3], end[:, 4],
                                 end[:, 5], reserve, truth[:, 0], truth[:, 1]))
        out.update(demo_forecast.metrics(rec.fc.numpy(), truth, graph, reserve))
    counts = dict(rec.counts)
    player = graph.mission_player
    counts[topics.CLOCK] = player.published
    counts[topics.FLIGHT_CONDITION] = player.published
    out["messages_published"] = int(sum(counts.values()))
    out["messages_by_topic"] = dict(sorted(counts.items()))
    out["lockstep_timeouts"] = player.proc.timeouts
    return out


def summary_table(s: dict) -> str:
    def f(key, fmt="{:.4f}"):
        v = s.get(key)
        return "n/a" if v is None else (fmt.format(v) if isinstance(v, (int, float)) else str(v))
    rows = [
        ("simulated time", f("sim_s", "{:.0f} s")), ("wall time", f("wall_s", "{:.1f} s")),
        ("speed", f("speed_x_real_time", "{:.1f} x real time")),
        ("final SOC true / est", f"{percent(s.get('final_soc_true'))} / "
                                 f"{percent(s.get('final_soc_est'))}"),
        *truth_rows(s),
        ("landing SOC true / error median",
         f"{percent(s.get('landing_soc_true'))} / "
         f"{percent(s.get('landing_soc_err_median'), '{:.2f} pt')}"),
        ("point of no return true / error", f"{f('pnr_true_s', '{:.0f} s')} / "
                                            f"{f('pnr_err_median_frac', '{:.1%}')}"),
        ("messages published", f("messages_published", "{:d}")),
        ("lockstep timeouts", f("lockstep_timeouts", "{:d}")),
    ]
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"  {a:<{w}}  {b}" for a, b in rows)


def demo_overrides(args) -> dict:
    """{node: {param: value}}: the demo's flags, then every ``-p NAME:=VALUE`` applied to each
    node that declares NAME (validated; unknown names refused)."""
    from ..ros.graph import NODES
    base = {"mission_player": {"mission": args.mission, "speed": args.speed,
                               "end_time_s": args.end_time},
            "estimator_node": {"initial_soc": args.initial_soc},
            "battery_sim": {"initial_soc": args.true_initial_soc}}
    return param_overrides.apply_overrides(args.param, {n: s for n, (_, s) in NODES.items()},
                                           base)


def run(args) -> dict:
    import rclpy

    from ..ros.graph import Graph

    overrides = demo_overrides(args)      # a bad -p fails before anything starts
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dom = args.domain_id
    if dom is None:
        env = os.environ.get("ROS_DOMAIN_ID", "")
        dom = int(env) if env.isdigit() else 120 + os.getpid() % 100
    print(f"demo: DDS domain {dom} (watch live: uav_prop dash --domain-id {dom}, or "
          f"ROS_DOMAIN_ID={dom})", flush=True)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=dom)
    graph = bag = None
    bag_dir = None if args.bag == "none" else Path(args.bag or out / "bag")
    try:
        rec = Recorder(context=ctx)
        extra = [rec]
        if bag_dir is not None:   # a recorder node, as `uav_prop record` in another process
            from rclpy.parameter import Parameter
            extra.append(rclpy.create_node("demo_bag_record", context=ctx, parameter_overrides=[
                Parameter("use_sim_time", value=True)]))
        graph = Graph(ctx, overrides=overrides, executor=args.executor, extra_nodes=extra)
        graph.wait_for_discovery(15.0)
        if bag_dir is not None:
            from ..bags.record import DEFAULT_TOPICS, BagRecorder
            diag = topics.typed(topics.DIAGNOSTICS, topics.PLAN_FORECAST)
            bag = BagRecorder(extra[1], bag_dir, list(DEFAULT_TOPICS) + list(diag), types=diag,
                              overwrite=True)
        gc.collect()
        gc.freeze()   # start-up objects (model tables, nodes) out of every later GC scan
        player = graph.mission_player
        sim_s = player.proc.end_s - player.proc.p.start_time_s
        with Progress(sim_s, label="demo", stream=sys.stdout) as bar:   # UAV_PROP_QUIET=1
            def show():
                bar.update(rec.truth.last()[0] if rec.truth else 0.0, note=status_note(rec))
            t0 = time.monotonic()
            graph.start()
            graph.spin_until(lambda: player.done, every=show, every_s=0.25)
            _drain(graph, rec)
            wall = time.monotonic() - t0
            show()
        if bag is not None:
            bag.close()
            print(f"bag: {bag_dir} ({bag.count} messages; `uav_prop report {bag_dir}`)")
        summary = metrics(rec, graph, sim_s, wall)
        summary["mission"] = args.mission
        summary["executor"] = args.executor
        summary["requested_speed"] = args.speed
        summary["domain_id"] = dom
        summary["figures"] = plots(rec, summary, out)
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        table = summary_table(summary)
        (out / "summary.txt").write_text(table + "\n")
        print(f"\nuav_prop demo: mission '{args.mission}' through the DDS graph\n{table}\n"
              f"report: {out}/ (soc.png, endurance.png, voltage.png, efficiency.png, "
              f"forecast.png, summary.json)")
        return summary
    finally:
        if bag is not None and not bag.writer.closed:
            bag.abort()
        if graph is not None:
            graph.shutdown()
        rclpy.shutdown(context=ctx)


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        run(args)
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
