"""Run the whole estimation pipeline over a bag, without DDS: deterministic, CPU-bound.

``python -m uav_prop_model.bags.offline BAG --out OUT [--remap /mavros/battery:=/battery]
[--report DIR | --no-report] [--params-dir DIR] [-p NAME:=VALUE ...] [--overwrite]``

``-p NAME:=VALUE`` (repeatable) overrides one parameter of every node that declares it, after
the params files, validated like them (:mod:`.param_overrides`).

The bag's messages are fed in log-time order to the SAME processors the nodes wrap
(:class:`~..estimation.propulsion.PropulsionProcessor`,
:class:`~..estimation.estimator.EstimatorProcessor`, through the nodes' message conversions:
:class:`~..ros.propulsion.PropulsionMsgProcessor`,
:class:`~..ros.estimator.EstimatorMsgProcessor`; parameters from
``config/<node>.yaml`` as the live graph loads them), with the message's log time as the
receive time, exactly as the nodes' subscriptions would:

* ``/uav_prop/flight_condition`` -> propulsion ``on_flight_condition`` -> PropulsionState,
  which goes to the estimator's ``on_propulsion`` (as over the reliable topic);
* ``/battery`` (sensor_msgs/BatteryState) -> propulsion ``on_battery`` and estimator
  ``on_battery`` -> EstimatorState / EnduranceEstimate / BatteryState estimate.

A **battery-only** bag (no ``/uav_prop/flight_condition``: a multirotor, or no airspeed
sensor) is accepted: no PropulsionState is produced and the estimator runs alone on the
measured V x I.

Every output is written at the log time of the input that produced it, beside the inputs
(copied byte for byte, under their remapped names) and any other bag topic (e.g.
``/sim/battery_truth``), so OUT has the same topics and types as a live
``bag_record`` of the graph (:data:`bag_record.DEFAULT_TOPICS`). Then the flight report
(:func:`bag_report.write_report`) goes into ``--report`` (default ``OUT_report/``).

Bags from a MAVROS autopilot name the battery ``/mavros/battery``: remap it as for the live
graph (``--remap /mavros/battery:=/battery``); a missing topic fails with the list of topics
the bag has.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..ros import param_overrides
from ..ros import topics as T
from .io import (NS_PER_S, BagError, BagReader, BagWriter, cli_main, deserialize,
                     known_type, node_params, parse_remaps, qos_profile, serialize)

FLIGHT_TOPIC = "/" + T.FLIGHT_CONDITION
BATTERY_TOPIC = "/" + T.BATTERY
PROPULSION_TOPIC = "/" + T.PROPULSION_STATE
ENDURANCE_TOPIC = "/" + T.ENDURANCE
ESTIMATOR_STATE_TOPIC = "/" + T.ESTIMATOR_STATE
BATTERY_ESTIMATE_TOPIC = "/" + T.BATTERY_ESTIMATE
NEEDED = {FLIGHT_TOPIC: "uav_prop_msgs/msg/FlightCondition",
          BATTERY_TOPIC: "sensor_msgs/msg/BatteryState"}
# a battery-only bag (multirotor, no airspeed sensor) has no flight condition: the estimator
# then runs alone on the measured V x I
OPTIONAL = (FLIGHT_TOPIC,)
OUTPUTS = {PROPULSION_TOPIC: "uav_prop_msgs/msg/PropulsionState",
           ENDURANCE_TOPIC: "uav_prop_msgs/msg/EnduranceEstimate",
           ESTIMATOR_STATE_TOPIC: "uav_prop_msgs/msg/EstimatorState",
           BATTERY_ESTIMATE_TOPIC: "sensor_msgs/msg/BatteryState"}


@dataclass
class OfflineResult:
    out: Path
    input_messages: int
    output_messages: int
    bag_duration_s: float
    wall_s: float                       # reading + processing + writing (not set-up/report)
    setup_s: float = 0.0                # processor construction (model tables), bag open
    counts: dict[str, int] = field(default_factory=dict)
    report: dict | None = None
    corrupt_messages: int = 0           # inputs that did not deserialize: skipped, counted
    notes: list[str] = field(default_factory=list)   # skipped topics, first corrupt message

    @property
    def messages_per_s(self) -> float:
        return self.input_messages / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def x_real_time(self) -> float:
        return self.bag_duration_s / self.wall_s if self.wall_s > 0 else float("inf")


class _RemappedReader:
    """Validate a bag for the pipeline after applying ``remaps`` (bag name -> pipeline name)."""

    def __init__(self, reader: BagReader, remaps: dict[str, str]):
        unknown = [t for t in remaps if t not in reader.info.topics]
        if unknown:
            raise BagError(f"remap source(s) {unknown} not in bag '{reader.path}' (topics "
                           f"{list(reader.info.topics)})")
        self.names = {t: remaps.get(t, t) for t in reader.info.topics}
        clash = [n for n in set(self.names.values()) if list(self.names.values()).count(n) > 1]
        if clash:
            raise BagError(f"remaps map two bag topics onto {clash}")
        inv = {v: k for k, v in self.names.items()}
        missing, wrong = [], []
        for topic, typ in NEEDED.items():
            src = inv.get(topic)
            info = reader.info.topics.get(src) if src else None
            if info is None or info.count == 0:
                if topic not in OPTIONAL:
                    missing.append(f"{topic} ({typ})")
            elif info.msgtype != typ:
                wrong.append(f"{src} is {info.msgtype}, expected {typ}")
        produced = [t for t in OUTPUTS if t in inv]
        if missing or wrong:
            have = ", ".join(f"{t.name} [{t.msgtype}, {t.count}]"
                             for t in reader.info.topics.values()) or "no topics"
            hint = ""
            if BATTERY_TOPIC in " ".join(missing) and "/mavros/battery" in reader.info.topics:
                hint = "; this is a MAVROS log: add --remap /mavros/battery:=/battery"
            raise BagError(f"bag '{reader.path}': missing " + ", ".join(missing + wrong)
                           + f" (the bag has: {have}){hint}")
        self.skip = set(inv[t] for t in produced)   # old outputs in the bag are replaced


def run_offline(bag: str | Path, out: str | Path, *, remaps: dict[str, str] | None = None,
                params_dir: str | Path | None = None, overwrite: bool = False,
                report_dir: str | Path | None = None, make_report: bool = True,
                propulsion_params: dict | None = None,
                estimator_params: dict | None = None,
                duration_s: float | None = None, progress=None) -> OfflineResult:
    """Process ``bag`` into the output bag ``out`` (and the report); see module docstring.

    ``duration_s``: only the first ``duration_s`` seconds of the bag (log time).
    ``progress``: called as ``progress(done_s, total_s)`` (bag seconds processed, to process)
    every 4096 input messages, e.g. a :class:`~..tools.progress.Progress`.
    """
    from ..ros.estimator_node import EstimatorMsgProcessor
    from ..ros.propulsion_node import PropulsionMsgProcessor

    remaps = dict(remaps or {})
    out = Path(out)
    t0 = time.perf_counter()
    with BagReader(bag) as r:
        rr = _RemappedReader(r, remaps)
        prop = PropulsionMsgProcessor(node_params("propulsion_node", propulsion_params, params_dir))
        est = EstimatorMsgProcessor(node_params("estimator_node", estimator_params, params_dir))
        n_in = 0
        t_setup = time.perf_counter()
        qos = [qos_profile(reliable=True, depth=50)]
        notes: list[str] = []
        corrupt = 0
        unknown = {t: i.msgtype for t, i in r.info.topics.items()
                   if t not in rr.skip and not known_type(i.msgtype)}
        if unknown:   # e.g. mavros_msgs/msg/State: neither used nor copyable, the rest runs
            rr.skip |= set(unknown)
            notes.append("skipped topic(s) of types unknown here (not copied): " + ", ".join(
                f"{t} [{typ}]" for t, typ in unknown.items()))
        with BagWriter(out, overwrite=overwrite,
                       custom_data={"uav_prop.offline_input": str(Path(bag).resolve())}) as w:
            for t, info in r.info.topics.items():
                if t not in rr.skip:
                    w.add_topic(rr.names[t], info.msgtype, qos)
            for t, typ in OUTPUTS.items():
                w.add_topic(t, typ, qos)
            names = rr.names
            write = w.write
            t_end = math.inf if duration_s is None else r.info.start_ns + duration_s * NS_PER_S
            total_s = (min(t_end, r.info.end_ns) - r.info.start_ns) / NS_PER_S
            for m in r.messages():
                if m.topic in rr.skip:
                    continue
                if m.log_time_ns > t_end:
                    break
                n_in += 1
                if progress is not None and not n_in & 4095:
                    progress((m.log_time_ns - r.info.start_ns) / NS_PER_S, total_s)
                topic = names[m.topic]
                t_ns = m.log_time_ns
                write(topic, t_ns, m.data)
                if topic in NEEDED:
                    try:
                        msg = deserialize(m.data, NEEDED[topic])
                    except Exception as exc:  # RMWError on a truncated/corrupt CDR payload
                        corrupt += 1
                        if corrupt == 1:
                            notes.append(f"corrupt message skipped: {m.topic} at log time "
                                         f"{t_ns / NS_PER_S:.3f} s ({type(exc).__name__}: "
                                         f"{str(exc).splitlines()[0][:120] if str(exc) else ''})")
                        continue
                if topic == FLIGHT_TOPIC:
                    t_s = t_ns / NS_PER_S
                    ps = prop.on_flight_condition(msg, t_s)
                    est.on_propulsion(ps, t_s)
                    write(PROPULSION_TOPIC, t_ns, serialize(ps))
                elif topic == BATTERY_TOPIC:
                    t_s = t_ns / NS_PER_S
                    prop.on_battery(msg, t_s)
                    o = est.on_battery(msg, t_s)
                    if o.estimator_state is not None:
                        write(ESTIMATOR_STATE_TOPIC, t_ns, serialize(o.estimator_state))
                    if o.endurance is not None:
                        write(ENDURANCE_TOPIC, t_ns, serialize(o.endurance))
                    if o.battery_estimate is not None:
                        write(BATTERY_ESTIMATE_TOPIC, t_ns, serialize(o.battery_estimate))
            counts = dict(w.counts)
        duration = r.info.duration_s if duration_s is None else min(duration_s,
                                                                      r.info.duration_s)
    wall = time.perf_counter() - t_setup
    if corrupt > 1:
        notes.append(f"{corrupt} corrupt messages skipped in all")
    res = OfflineResult(out, n_in, sum(counts.values()) - n_in, duration, wall,
                        t_setup - t0, counts, corrupt_messages=corrupt, notes=notes)
    if make_report:
        from ..report.bag_report import write_report
        rdir = Path(report_dir) if report_dir else out.with_name(out.name + "_report")
        res.report = write_report(out, rdir)
    return res


def cli_nodes() -> dict:
    """{node name: PARAMS} of the nodes the offline runner runs (for ``-p`` overrides)."""
    from ..estimation.estimator_params import PARAMS as EST_PARAMS
    from ..estimation.propulsion_processor import PARAMS as PROP_PARAMS
    return {"propulsion_node": PROP_PARAMS, "estimator_node": EST_PARAMS}


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.offline",
                                 description="Run propulsion + estimator over a bag, no DDS.")
    ap.add_argument("bag", help="input bag directory")
    ap.add_argument("--out", required=True, help="output bag directory")
    ap.add_argument("--remap", nargs="+", action="extend", default=[], metavar="FROM:=TO",
                    help="rename bag topics to the pipeline's, e.g. /mavros/battery:=/battery")
    ap.add_argument("--params-dir", default=None,
                    help="directory of propulsion_node.yaml / estimator_node.yaml (default "
                         "config/)")
    ap.add_argument("--report", default=None, help="report directory (default OUT_report)")
    ap.add_argument("--no-report", action="store_true")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="only the first S seconds of the bag")
    param_overrides.add_argument(ap)
    a = ap.parse_args(argv)
    over = param_overrides.apply_overrides(a.param, cli_nodes())
    if over:
        print("parameters: " + param_overrides.describe(over))
    from ..progress import Progress
    with Progress(math.nan, label="offline") as bar:    # quiet: UAV_PROP_QUIET=1
        res = run_offline(a.bag, a.out, remaps=parse_remaps(a.remap), params_dir=a.params_dir,
                          overwrite=a.overwrite, report_dir=a.report,
                          make_report=not a.no_report, duration_s=a.duration,
                          propulsion_params=over.get("propulsion_node"),
                          estimator_params=over.get("estimator_node"), progress=bar)
        bar.close(done=res.bag_duration_s)
    for note in res.notes:
        print(f"note: {note}")
    print(f"{res.out}: {res.input_messages} input messages -> {res.output_messages} outputs ("
          + ", ".join(f"{t} {n}" for t, n in res.counts.items()) + ")"
          + (f"; {res.corrupt_messages} corrupt skipped" if res.corrupt_messages else ""))
    print(f"offline: {res.wall_s:.2f} s wall (+{res.setup_s:.2f} s set-up) for "
          f"{res.bag_duration_s:.0f} s of flight: {res.messages_per_s:,.0f} input msgs/s, "
          f"x{res.x_real_time:,.0f} real time")
    if res.report:
        print(f"report: {res.report.get('png', '')} {res.report.get('summary', '')}")
        s = res.report.get("soc_error") or {}
        if s:
            print(f"SOC error vs /sim/battery_truth: max |e| {s['max_abs']:.4f}, rms "
                  f"{s['rms']:.4f}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
