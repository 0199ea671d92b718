"""One demo run (:mod:`.demo`) from start-up to its summary, stoppable at any point.

:class:`DemoRun` builds the graph with the demo's own node (the bag recorder and the
``demo: pacing`` status, :mod:`.demo_pacing`), flies the mission with the progress bar
(:func:`status_note`), drains the graph, closes the bag and writes summary.json and
summary.txt (:func:`summary_table`). A Ctrl-C (``stop``, :mod:`~uav_prop_model.interrupt`)
at any point leads to the same end with what there is: the bag closed (empty if the recorder
had not started), the summary marked ``interrupted``, no plots.
"""
from __future__ import annotations

import gc
import json
import math
import sys
import time
from pathlib import Path

from ..interrupt import Interrupt
from ..progress import Progress
from ..report.metrics import percent, truth_rows
from ..ros import topics
from . import demo_forecast
from .demo_pacing import Pacing, pacing_rows
from .demo_plots import plots
from .demo_record import RunData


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
        ("final SOC true / est", f"{percent(s.get('final_soc_true'))} / "
                                 f"{percent(s.get('final_soc_est'))}"),
        *truth_rows(s),
        ("landing SOC true / error median",
         f"{percent(s.get('landing_soc_true'))} / "
         f"{percent(s.get('landing_soc_err_median'), '{:.2f} pt')}"),
        ("point of no return true / error", f"{f('pnr_true_s', '{:.0f} s')} / "
                                            f"{f('pnr_err_median_frac', '{:.1%}')}"),
        ("messages published", f("messages_published", "{:d}")),
        ("lockstep timeouts", f("lockstep_timeouts", "{:d}") if not s.get("requested_speed")
         else f"n/a (paced at {s['requested_speed']:g}x: nobody is waited for)"),
    ] + pacing_rows(s.get("pacing"))
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"  {a:<{w}}  {b}" for a, b in rows)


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

    def __init__(self, args, out: Path, domain_id: int, stop: Interrupt, metrics):
        self.args, self.out, self.dom, self.stop = args, out, domain_id, stop
        self.metrics = metrics          # (rec, graph, sim_s, wall_s, flown) -> dict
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
            else:
                self.during = "the end of the run (the mission flown)"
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

    def _final_status(self) -> None:
        """The nodes out of the executor (the counts are final), the last ``demo: pacing``
        on /diagnostics (for the dashboard and the bag)."""
        if self.graph is None:
            return
        for node in self.graph.nodes.values():
            self.graph.executor.remove_node(node)
        self.pacing.publish(final=True)
        self.graph.spin_until(lambda: False, timeout_s=0.1)

    def _close_bag(self) -> None:
        """The bag with what was recorded; an empty one (the topics, no message) when the
        run was stopped before the recorder started."""
        if self.bag_dir is None:
            return
        if self.bag is not None:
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
        self._final_status()
        self._close_bag()
        complete = not self.stop
        flown = self.graph is not None and self.graph.mission_player.done
        s = self.metrics(self.rec, self.graph, self.sim_reached_s(), self.wall_s, flown)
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
