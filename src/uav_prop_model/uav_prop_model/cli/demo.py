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
OUT/bag, for ``uav_prop report``). Metrics:

* ``soc_rmse_after_120s``: RMSE of the estimated vs the true SOC over estimates at t >= 120 s.
* ``endurance_err_median_frac``: median of |predicted - actual remaining| / actual remaining
  over estimates at t >= 300 s while the actual remaining time is > 0. *Actual remaining* =
  t_reserve - t, t_reserve = first time the TRUE SOC reaches the reserve SOC (estimator's
  ``reserve_soc``). If the truth never reaches it during the mission, the truth pack is
  continued from its final state at the mean battery power of the mission's last segment
  (:func:`~uav_prop_model.battery.endurance.forward_endurance` on the truth circuit) -- the same
  "present power" assumption the prediction makes, applied to the truth.

Pacing: at ``--speed 0`` (lockstep) every message arrives; at a speed > 0 nobody is waited for
(as on an aircraft), so a machine that cannot keep up drops messages. Every message is counted
where it is published and where it is received (:mod:`.demo_pacing`): the share each receiver
(the nodes, the bag) missed is in the summary (``pacing``, and a row per topic in the table)
and, live, on /diagnostics as ``demo: pacing`` (WARN when anything was dropped). The metrics
are computed on what was published (:mod:`.demo_record`), never on a lagging subscriber's copy.

Ctrl-C (or SIGTERM) at any moment, start-up included: the run stops where it is, the bag is
closed with what was recorded (an empty bag if the recorder had not started yet), summary.json
and summary.txt are marked ``interrupted`` and hold the figures so far (no plots); exit status
130 (143), no traceback (:mod:`~uav_prop_model.interrupt`).
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: a Ctrl-C while the imports below load is noted too
    from uav_prop_model.interrupt import catch
    catch()

import argparse
import gc
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from ..battery.endurance import forward_endurance
from ..config import ConfigError
from ..interrupt import Interrupt, caught
from ..progress import Progress
from ..report.metrics import endurance_error, reserve_crossing_s, soc_error_after
from ..ros import param_overrides, topics
from ..params import ParameterError
from . import demo_forecast
from .demo_pacing import Pacing, pacing_rows
from .demo_plots import plots
from .demo_record import Recorder, RunData, Series  # noqa: F401  (Recorder, Series: its API)


def status_note(rec: RunData) -> str:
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


def actual_reserve_time_s(truth: np.ndarray, reserve: float, graph, prop: np.ndarray,
                          extend: bool = True) -> tuple[float | None, str]:
    """Time the truth reaches ``reserve`` (see module docstring for the extension rule;
    ``extend`` False -- an interrupted run, whose rest was not flown --: None if not reached)."""
    t_res = reserve_crossing_s(truth[:, 0], truth[:, 1], reserve)
    if t_res is not None:
        return t_res, "reached"
    if not extend or not len(prop):
        return None, "not reached before the run was interrupted"
    sim = graph.battery_sim.proc          # post-processing only: the final truth state
    mission = graph.mission_player.proc.mission
    seg = mission.segment_at(mission.duration_s)
    sel = (prop[:, 0] >= seg.start_time_s) & (prop[:, 7] > 0.5)
    p_last = float(np.mean(prop[sel, 6])) if sel.any() else float(prop[-1, 6])
    res = forward_endurance(sim.circuit, sim.x, p_last, reserve)
    return float(sim.t + res.endurance_s), f"extended at {p_last:.1f} W ({res.limit})"


def metrics(rec: RunData, graph, sim_s: float, wall_s: float, complete: bool = True) -> dict:
    """The run's figures on ``rec`` (what was published); ``complete`` False: an
    interrupted run (the reserve time only if reached, see :func:`actual_reserve_time_s`)."""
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
        out.update(soc_error_after(end[:, 0], end[:, 1], truth[:, 0], truth[:, 1]))
        soc_true_at = np.interp(end[:, 0], truth[:, 0], truth[:, 1])
        k = np.nonzero(np.abs(end[:, 1] - soc_true_at) <= 0.02)[0]
        out["soc_converged_within_2pt_at_s"] = float(end[k[0], 0]) if k.size else None
        reserve = float(end[-1, 9])
        t_res, how = actual_reserve_time_s(truth, reserve, graph, prop, extend=complete)
        out["reserve_soc"] = reserve
        out["t_reserve_true_s"] = None if t_res is None else round(t_res, 2)
        out["t_reserve_rule"] = how
        out.update((t_res is not None and endurance_error(end[:, 0], end[:, 3], end[:, 4],
                                                          end[:, 5], t_res))
                   or {"endurance_err_median_frac": None})
        out.update(demo_forecast.metrics(rec.fc.numpy(), truth, graph, reserve))
    return out


def summary_table(s: dict) -> str:
    def f(key, fmt="{:.4f}"):
        v = s.get(key)
        return "n/a" if v is None else (fmt.format(v) if isinstance(v, (int, float)) else str(v))
    stop = s.get("interrupted")
    rows = [("run", "complete" if not stop else
             f"INTERRUPTED ({stop['signal']}) during {stop['during']}: " + (
                 f"{stop['sim_s_reached']:.0f} of {stop['sim_s_planned']:.0f} sim s flown, "
                 "the figures cover those" if stop["sim_s_reached"] else "nothing flown"))
            ] if "interrupted" in s else []
    rows += [
        ("simulated time", f("sim_s", "{:.0f} s")), ("wall time", f("wall_s", "{:.1f} s")),
        ("speed", f("speed_x_real_time", "{:.1f} x real time")),
        ("final SOC true / est", f"{f('final_soc_true')} / {f('final_soc_est')}"),
        ("SOC RMSE after 120 s", f("soc_rmse_after_120s")),
        ("SOC within 2 points at", f("soc_converged_within_2pt_at_s", "{:.1f} s")),
        ("true reserve reached at", f"{f('t_reserve_true_s', '{:.0f} s')} "
                                     f"({s.get('t_reserve_rule')})"),
        ("endurance error median (>=5 min)", f("endurance_err_median_frac", "{:.1%}")),
        ("endurance error p90", f("endurance_err_p90_frac", "{:.1%}")),
        ("bounds contain actual", f("endurance_bounds_cover_frac", "{:.1%}")),
        ("landing SOC true / error median", f"{f('landing_soc_true')} / "
                                            f"{f('landing_soc_err_median')}"),
        ("point of no return true / error", f"{f('pnr_true_s', '{:.0f} s')} / "
                                            f"{f('pnr_err_median_frac', '{:.1%}')}"),
        ("messages published", f("messages_published", "{:d}")),
        ("lockstep timeouts", f("lockstep_timeouts", "{:d}") if not s.get("requested_speed")
         else f"n/a (paced at {s['requested_speed']:g}x: nobody is waited for)"),
    ] + pacing_rows(s.get("pacing"))
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"  {a:<{w}}  {b}" for a, b in rows)


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="demo", description="uav_prop demo through the DDS graph")
    ap.add_argument("--mission", default="docile", help="docile | dynamic | path to YAML")
    ap.add_argument("--speed", type=float, default=0.0,
                    help="x real time; 0 = as fast as possible (lockstep)")
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--executor", default="events", choices=("events", "single", "multi"))
    ap.add_argument("--initial-soc", type=float, default=math.nan,
                    help="estimator initial SOC (default NaN: from the first voltage)")
    ap.add_argument("--true-initial-soc", type=float, default=0.95,
                    help="initial SOC of the TRUE pack (battery_sim); default 0.95: a pack "
                         "not quite full, which the estimator has to find from the voltage")
    ap.add_argument("--end-time", type=float, default=math.nan, help="stop at this sim time")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="DDS domain of the run (default: $ROS_DOMAIN_ID if set, else a private "
                         "one from the process id, 120..219, so other graphs on this machine "
                         "cannot cross-talk)")
    ap.add_argument("--bag", default=None, metavar="DIR",
                    help="record the run's topics (inputs, outputs, truth, /diagnostics, plan "
                         "forecast) into "
                         "this rosbag2/MCAP bag, for `uav_prop report` (default OUT/bag; "
                         "'none': do not record)")
    param_overrides.add_argument(ap)
    return ap.parse_args(param_overrides.aircraft_args(argv))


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


def _drain(graph, traffic, timeout_s: float = 2.0, quiet_s: float = 0.3,
           stop=lambda: False) -> None:
    """The nodes' timers stopped, spin until every receiver has every message published (the
    last tick's chain through the graph complete) or, messages lost for good, until no count
    has changed for ``quiet_s``."""
    graph.stop_timers()
    t_end = time.monotonic() + timeout_s
    last, t_last = traffic.total(), time.monotonic()
    while time.monotonic() < t_end and not stop() and not traffic.settled():
        graph.executor.spin_once(timeout_sec=0.05)
        n = traffic.total()
        if n != last:
            last, t_last = n, time.monotonic()
        elif time.monotonic() - t_last > quiet_s:
            break


class DemoRun:
    """One run from start-up to the summary; ``stop`` (a Ctrl-C) may come at any point:
    :meth:`finish` then writes what there is (the bag closed, the figures so far)."""

    def __init__(self, args, out: Path, domain_id: int, stop: Interrupt):
        self.args, self.out, self.dom, self.stop = args, out, domain_id, stop
        self.bag_dir = None if args.bag == "none" else Path(args.bag or out / "bag")
        self.rec = RunData()
        self.graph = self.bag = self.pacing = self.node = None
        self.during = "start-up"
        self.wall_s = 0.0

    def start(self, ctx, overrides: dict) -> None:
        """The graph, the demo's own node (bag recorder, pacing status), discovery."""
        import rclpy
        from rclpy.parameter import Parameter

        from ..ros.graph import Graph
        self.node = rclpy.create_node("demo", context=ctx, parameter_overrides=[
            Parameter("use_sim_time", value=True)])
        self.pacing = Pacing(self.node, self.rec)
        self.graph = Graph(ctx, overrides=overrides, executor=self.args.executor,
                           extra_nodes=[self.node])
        self.pacing.watch(self.graph.nodes.values())
        self.graph.wait_for_discovery(15.0, stop=lambda: bool(self.stop))
        if self.bag_dir is not None and not self.stop:
            from ..bags.record import DEFAULT_TOPICS, BagRecorder
            diag = topics.typed(topics.DIAGNOSTICS, topics.PLAN_FORECAST)
            self.bag = BagRecorder(self.node, self.bag_dir, list(DEFAULT_TOPICS) + list(diag),
                                   types=diag, overwrite=True)
            self.pacing.add_bag(self.bag)
        gc.collect()
        gc.freeze()   # start-up objects (model tables, nodes) out of every later GC scan

    def fly(self) -> None:
        player = self.graph.mission_player
        with Progress(self.sim_planned_s, label="demo", stream=sys.stdout) as bar:
            def show():
                bar.update(self.rec.truth.last()[0] if self.rec.truth else 0.0,
                           note=status_note(self.rec))
                self.pacing.tick()
            t0 = time.monotonic()
            self.during = "the flight"
            self.graph.start()
            self.graph.spin_until(lambda: player.done or bool(self.stop), every=show,
                                  every_s=0.25)
            if self.stop:
                player.stop()          # nothing new goes out; what is in flight arrives
            _drain(self.graph, self.pacing.traffic, stop=lambda: self.stop.count > 1)
            self.wall_s = time.monotonic() - t0
            show()

    @property
    def sim_planned_s(self) -> float:
        p = self.graph.mission_player.proc
        return p.end_s - p.p.start_time_s

    def sim_reached_s(self) -> float:
        if self.graph is None or self.graph.mission_player.proc.last_tick_s is None:
            return 0.0
        p = self.graph.mission_player.proc
        return p.last_tick_s - p.p.start_time_s

    def _close_bag(self) -> None:
        """The bag with what was recorded; an empty one (the topics, no message) when the
        run was stopped before the recorder started."""
        if self.bag_dir is None:
            return
        if self.bag is not None:
            for node in self.graph.nodes.values():   # the counts are final
                self.graph.executor.remove_node(node)
            self.pacing.publish(final=True)        # the last "demo: pacing" into the bag
            self.graph.spin_until(lambda: False, timeout_s=0.1)
            self.bag.close()
            n = self.bag.count
        else:
            from ..bags.io import BagWriter
            from ..bags.record import DEFAULT_TOPICS
            w = BagWriter(self.bag_dir, overwrite=True)
            for topic, msgtype in {**DEFAULT_TOPICS, **topics.typed(
                    topics.DIAGNOSTICS, topics.PLAN_FORECAST)}.items():
                w.add_topic(topic, msgtype)
            w.close()
            n = 0
        print(f"bag: {self.bag_dir} ({n} messages; `uav_prop report {self.bag_dir}`)")

    def _counts(self) -> dict:
        pub = dict(self.pacing.traffic.published) if self.pacing else {}
        player = self.graph.mission_player if self.graph else None
        pub[topics.CLOCK] = player.published if player else 0
        return {"messages_published": int(sum(pub.values())),
                "messages_by_topic": dict(sorted(pub.items())),
                "metric_samples_by_topic": {topics.absolute(t): n for t, n in
                                            sorted(self.rec.counts.items())},
                "lockstep_timeouts": player.proc.timeouts if player else 0,
                "pacing": (self.pacing or Pacing).summary()}

    def finish(self) -> dict:
        """Close the bag, compute and write the summary (plots only of a complete run)."""
        self._close_bag()
        complete = not self.stop
        s = metrics(self.rec, self.graph, self.sim_reached_s(), self.wall_s, complete)
        s.update(self._counts())
        s["interrupted"] = None if complete else {
            "signal": self.stop.name, "during": self.during,
            "sim_s_reached": round(self.sim_reached_s(), 3),
            "sim_s_planned": round(self.sim_planned_s, 3) if self.graph else None}
        s.update(mission=self.args.mission, executor=self.args.executor,
                 requested_speed=self.args.speed, domain_id=self.dom)
        s["figures"] = plots(self.rec, s, self.out) if complete else []
        (self.out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
        table = summary_table(s)
        (self.out / "summary.txt").write_text(table + "\n")
        print(f"\nuav_prop demo: mission '{self.args.mission}' through the DDS graph\n{table}")
        print(f"report: {self.out}/ (soc.png, endurance.png, voltage.png, efficiency.png, "
              f"forecast.png, summary.json)" if complete else
              f"report: {self.out}/summary.json (interrupted: no plots)")
        return s

    def close(self) -> None:
        """Release everything (any exit path); a bag not closed by :meth:`finish` is
        dropped (an error before it: it is not a run)."""
        if self.bag is not None and not self.bag.writer.closed:
            self.bag.abort()
        if self.graph is not None:
            self.graph.shutdown()
        if self.node is not None:
            self.node.destroy_node()


def run(args, stop: Interrupt | None = None) -> dict:
    """The demo; ``stop`` (:mod:`~uav_prop_model.interrupt`), once set, ends it early with
    the bag and the summary so far."""
    stop = Interrupt() if stop is None else stop
    overrides = demo_overrides(args)      # a bad -p fails before anything starts
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dom = args.domain_id
    if dom is None:
        env = os.environ.get("ROS_DOMAIN_ID", "")
        dom = int(env) if env.isdigit() else 120 + os.getpid() % 100
    print(f"demo: DDS domain {dom} (watch live: uav_prop dash --domain-id {dom}, or "
          f"ROS_DOMAIN_ID={dom})", flush=True)
    demo = DemoRun(args, out, dom, stop)
    if stop:                               # Ctrl-C while the modules were imported
        return demo.finish()
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
    try:
        demo.start(ctx, overrides)
        if not stop:
            demo.fly()
        return demo.finish()
    finally:
        demo.close()
        rclpy.shutdown(context=ctx)


def main(argv=None) -> int:
    """Exit 0; 2 on a bad parameter; 130 after Ctrl-C (143 after SIGTERM), the bag and the
    summary so far written, no traceback."""
    with caught() as stop:
        args = parse_args(sys.argv[1:] if argv is None else argv)
        try:
            run(args, stop)
        except (ParameterError, ConfigError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:          # a third Ctrl-C: given up on finishing
            print("\ninterrupted", file=sys.stderr)
            return 130
        if stop:
            print(f"\ninterrupted ({stop.name}): bag and summary so far in {args.out}",
                  file=sys.stderr)
        return stop.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
