"""Run the whole estimation pipeline over a bag, without DDS: deterministic, CPU-bound.

:func:`run_offline` (the command line, with the flight report after it, is ``uav_prop
offline``: :mod:`~..cli.offline`).

The bag's messages are fed in log-time order to the SAME processors the nodes wrap
(:class:`~..estimation.propulsion_processor.PropulsionProcessor`,
:class:`~..estimation.estimator.EstimatorProcessor`, through the nodes' message conversions:
:class:`~..ros.propulsion_node.PropulsionMsgProcessor`,
:class:`~..ros.estimator_node.EstimatorMsgProcessor`; parameters from
``config/<node>.yaml`` as the live graph loads them), with the message's log time as the
receive time, exactly as the nodes' subscriptions would:

* ``/uav_prop/flight_condition`` -> propulsion ``on_flight_condition`` -> PropulsionState,
  which goes to the estimator's ``on_propulsion`` (as over the reliable topic);
* ``/battery`` (sensor_msgs/BatteryState) -> propulsion ``on_battery`` and estimator
  ``on_battery`` -> EstimatorState / EnduranceEstimate / BatteryState estimate, and
  ``/uav_prop/plan_forecast`` (PlanForecast) when the bag has a plan or navigation;
* ``/uav_prop/mission_plan`` (MissionPlan, e.g. an autopilot's mission from ``uav_prop
  import``) -> estimator ``on_plan``; ``/uav_prop/navigation`` (NavigationState) ->
  estimator ``on_navigation`` (both optional, as for the node).

A **battery-only** bag (no ``/uav_prop/flight_condition``: a multirotor, or no airspeed
sensor) is accepted: no PropulsionState is produced and the estimator runs alone on the
measured V x I.

Every output is written at the log time of the input that produced it, beside the inputs
(copied byte for byte, under their remapped names, with their QoS) and any other bag topic
(e.g. ``/sim/battery_truth``), so OUT has the same topics and types as a live
``bag_record`` of the graph (:data:`.record.DEFAULT_TOPICS`).

How valid the estimates were (:class:`~.validity.ValidityTally`: the valid share, the
main reasons of the others) is in the result (``validity``).

What the run assumed (:class:`~..assumptions.Assumptions`: the aircraft, the pack with each
value's source, the autopilot's vehicle type the input's metadata names) is in the result
and in OUT's metadata (``custom_data``, beside the input's own entries), where ``uav_prop
report`` reads it. An input whose metadata names an aircraft (``uav_prop import --aircraft``,
an earlier offline run) is run on it unless ``aircraft`` is given.

Bags from a MAVROS autopilot name the battery ``/mavros/battery``: remap it as for the live
graph (``--remap /mavros/battery:=/battery``); a missing topic fails with the list of topics
the bag has.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..assumptions import BUILT_IN, PREFIX, Assumptions, from_settings
from ..ros import topics as T
from .io import (NS_PER_S, BagError, BagReader, BagWriter, deserialize, known_type, node_params,
                 read_metadata, serialize)
from .qos import topic_qos
from .validity import ValidityTally

FLIGHT_TOPIC = T.absolute(T.FLIGHT_CONDITION)
BATTERY_TOPIC = T.absolute(T.BATTERY)
PROPULSION_TOPIC = T.absolute(T.PROPULSION_STATE)
ENDURANCE_TOPIC = T.absolute(T.ENDURANCE)
ESTIMATOR_STATE_TOPIC = T.absolute(T.ESTIMATOR_STATE)
BATTERY_ESTIMATE_TOPIC = T.absolute(T.BATTERY_ESTIMATE)
PLAN_TOPIC = T.absolute(T.MISSION_PLAN)
NAVIGATION_TOPIC = T.absolute(T.NAVIGATION)
FORECAST_TOPIC = T.absolute(T.PLAN_FORECAST)
# every topic the estimator (and propulsion) nodes subscribe to
NEEDED = T.typed(T.FLIGHT_CONDITION, T.BATTERY, T.MISSION_PLAN, T.NAVIGATION)
# a battery-only bag (multirotor, no airspeed sensor) has no flight condition: the estimator
# then runs alone on the measured V x I; a plan and navigation only where the log has them
OPTIONAL = (FLIGHT_TOPIC, PLAN_TOPIC, NAVIGATION_TOPIC)
OUTPUTS = {PROPULSION_TOPIC: "uav_prop_msgs/msg/PropulsionState",
           ENDURANCE_TOPIC: "uav_prop_msgs/msg/EnduranceEstimate",
           ESTIMATOR_STATE_TOPIC: "uav_prop_msgs/msg/EstimatorState",
           BATTERY_ESTIMATE_TOPIC: "sensor_msgs/msg/BatteryState",
           FORECAST_TOPIC: "uav_prop_msgs/msg/PlanForecast"}
# written only when the bag has a plan or navigation (the forecast's inputs)
FORECAST_INPUTS = (PLAN_TOPIC, NAVIGATION_TOPIC)


@dataclass
class OfflineResult:
    out: Path
    input_messages: int
    output_messages: int
    bag_duration_s: float
    wall_s: float                       # reading + processing + writing (not set-up)
    setup_s: float = 0.0                # processor construction (model tables), bag open
    counts: dict[str, int] = field(default_factory=dict)
    corrupt_messages: int = 0           # inputs that did not deserialize: skipped, counted
    notes: list[str] = field(default_factory=list)   # skipped topics, first corrupt message
    assumptions: Assumptions | None = None            # the aircraft and pack it ran on
    tables: dict[str, Path] = field(default_factory=dict)   # topic -> Parquet file written
    battery_id: str = ""              # the battery's serial number or location, if it had one
    estimator: object = field(default=None, repr=False)      # the EstimatorProcessor at the end
    validity: ValidityTally = field(default_factory=ValidityTally)   # of the estimates

    @property
    def messages_per_s(self) -> float:
        return self.input_messages / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def x_real_time(self) -> float:
        return self.bag_duration_s / self.wall_s if self.wall_s > 0 else float("inf")


class _RemappedReader:
    """Validate a bag for the pipeline after applying ``remaps`` (bag name -> pipeline name)."""

    def __init__(self, reader: BagReader, remaps: dict[str, str],
                 drop_topics: tuple[str, ...] = ()):
        unknown = [t for t in [*remaps, *drop_topics] if t not in reader.info.topics]
        if unknown:
            raise BagError(f"remap source(s) {unknown} not in bag '{reader.path}' (topics "
                           f"{list(reader.info.topics)})")
        self.names = {t: remaps.get(t, t) for t in reader.info.topics if t not in drop_topics}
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
        # old outputs in the bag are replaced; dropped topics neither fed nor copied
        self.skip = set(inv[t] for t in produced) | set(drop_topics)
        self.forecasts = any(t in inv and reader.info.topics[inv[t]].count
                             for t in FORECAST_INPUTS)


def run_offline(bag: str | Path, out: str | Path, *, remaps: dict[str, str] | None = None,
                params_dir: str | Path | None = None, overwrite: bool = False,
                propulsion_params: dict | None = None,
                estimator_params: dict | None = None,
                duration_s: float | None = None, progress=None,
                tables: str | Path | None = None, write_bag: bool = True,
                output_rate_hz: float = 0.0,
                drop_topics: tuple[str, ...] = ()) -> OfflineResult:
    """Process ``bag`` into the output bag ``out``; see module docstring.

    ``duration_s``: only the first ``duration_s`` seconds of the bag (log time).
    ``progress``: called as ``progress(done_s, total_s)`` (bag seconds processed, to process)
    every 4096 input messages, e.g. a :class:`~..progress.Progress`.
    ``tables``: also (``write_bag`` False: instead) write every output as a Parquet table per
    topic into this folder (:mod:`.table`); ``output_rate_hz``: at most this many outputs per
    second per topic in the bag and the tables (0: all); ``drop_topics``: bag topics not fed
    nor copied (e.g. the flight condition, for a battery-only run of a log that has one).
    """
    from ..ros.estimator_node import EstimatorMsgProcessor
    from ..ros.propulsion_node import PropulsionMsgProcessor

    remaps = dict(remaps or {})
    out = Path(out)
    t0 = time.perf_counter()
    meta = dict(read_metadata(bag).get("custom_data") or {})
    propulsion_params, estimator_params = (
        _bag_aircraft(meta, d) for d in (propulsion_params, estimator_params))
    from .table import OutputRate, TableSink
    if not write_bag and tables is None:
        raise ValueError("run_offline: nothing to write (write_bag False and no tables)")
    with BagReader(bag) as r:
        rr = _RemappedReader(r, remaps, drop_topics)
        prop_values, est_values = (node_params(n, d, params_dir) for n, d in (
            ("propulsion_node", propulsion_params), ("estimator_node", estimator_params)))
        log_capacity = _log_capacity(meta, prop_values, est_values)
        feed = _Feed(PropulsionMsgProcessor(prop_values), EstimatorMsgProcessor(est_values))
        t_setup = time.perf_counter()
        feed.notes += [f"{t}: {note}" for t, note in r.schema_notes.items()]
        unknown = {t: i.msgtype for t, i in r.info.topics.items()
                   if t not in rr.skip and not known_type(i.msgtype)}
        if unknown:   # e.g. mavros_msgs/msg/State: neither used nor copyable, the rest runs
            rr.skip |= set(unknown)
            feed.notes.append("skipped topic(s) of types unknown here (not copied): " + ", ".join(
                f"{t} [{typ}]" for t, typ in unknown.items()))
        custom = {**meta, "uav_prop.offline_input": str(Path(bag).resolve())}
        table = TableSink(tables) if tables is not None else None
        with (BagWriter(out, overwrite=overwrite, custom_data=custom) if write_bag
              else _NoBag()) as w:
            for t, info in r.info.topics.items():   # each input with its QoS (.qos)
                if t not in rr.skip:
                    w.add_topic(rr.names[t], info.msgtype,
                                list(info.qos) or topic_qos(rr.names[t], depth=50))
            for t, typ in OUTPUTS.items():
                if t != FORECAST_TOPIC or rr.forecasts:
                    w.add_topic(t, typ, topic_qos(t, depth=50))
            t_end = math.inf if duration_s is None else r.info.start_ns + duration_s * NS_PER_S
            emit = _Outputs(w.write if write_bag else None, table, OutputRate(output_rate_hz))
            feed.run(r, rr, w.write if write_bag else None, emit, t_end, progress)
            assumed = run_assumptions(feed.est.core, meta, r.info.topics, log_capacity)
            for k, v in assumed.custom_data().items():
                w.set_custom_data(k, v)
            counts = dict(w.counts) if write_bag else dict(emit.counts)
        written = {} if table is None else table_write(table, {**custom,
                                                              **assumed.custom_data()})
        duration = r.info.duration_s if duration_s is None else min(duration_s,
                                                                      r.info.duration_s)
    wall = time.perf_counter() - t_setup
    if feed.corrupt > 1:
        feed.notes.append(f"{feed.corrupt} corrupt messages skipped in all")
    n_out = sum(emit.counts.values())
    return OfflineResult(out, feed.n_in, n_out, duration, wall,
                         t_setup - t0, counts, corrupt_messages=feed.corrupt, notes=feed.notes,
                         assumptions=assumed, tables=written, battery_id=feed.battery_id,
                         estimator=feed.est.core, validity=feed.validity)


def table_write(table, custom: dict) -> dict[str, Path]:
    from .table import metadata_json
    table.metadata = metadata_json(custom)
    return table.close()


class _NoBag:
    """Stands in for the BagWriter when only tables are written."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def add_topic(self, *args) -> None:
        pass

    def set_custom_data(self, *args) -> None:
        pass


class _Outputs:
    """Where each output message goes: serialised into the bag, into the table, or both; at
    most the chosen rate per topic (:class:`.table.OutputRate`); counted per topic."""

    def __init__(self, write_bag, table, rate):
        self.write_bag, self.table, self.rate = write_bag, table, rate
        self.counts: dict[str, int] = {}

    def __call__(self, topic: str, t_ns: int, msg) -> None:
        if not self.rate.keep(topic, t_ns):
            return
        self.counts[topic] = self.counts.get(topic, 0) + 1
        if self.write_bag is not None:
            self.write_bag(topic, t_ns, serialize(msg))
        if self.table is not None:
            self.table.add(topic, OUTPUTS[topic], t_ns, msg)


def _bag_aircraft(meta: dict, params: dict | None) -> dict:
    """A node's overrides with the aircraft the input's metadata names, unless given."""
    out = dict(params or {})
    if meta.get(PREFIX + "aircraft") and "aircraft" not in out:
        out["aircraft"] = meta[PREFIX + "aircraft"]
    return out


def _log_capacity(meta: dict, *values: dict) -> str:
    """An imported log's pack capacity (its autopilot's ``BATT_CAPACITY`` / ``BAT1_CAPACITY``,
    ``uav_prop.log_capacity_ah``) as the nodes' ``pack_capacity_ah`` where neither a parameter
    nor the aircraft file's nameplate gives one (the run would otherwise assume the built-in
    6.6 Ah); returns the source to name ('' if not used)."""
    try:
        cap = float(meta.get(PREFIX + "log_capacity_ah", "nan"))
    except ValueError:
        return ""
    if not (math.isfinite(cap) and cap > 0.0) or \
            from_settings(values[-1], 0, math.nan).pack_capacity_source != BUILT_IN:
        return ""
    for v in values:
        v["pack_capacity_ah"] = cap
    return f"the log's autopilot ({meta.get(PREFIX + 'log_pack') or f'{cap:g} Ah'})"


def run_assumptions(est_core, meta: dict, topics, log_capacity: str = "") -> Assumptions:
    """What the estimator ran on (its ``assumptions`` diagnostic) with what the input's
    metadata says of the log; ``log_capacity``: the capacity's source when it is the log's
    (:func:`_log_capacity`; the estimator saw it as a parameter)."""
    from ..estimation.status import assumptions_diag
    a = Assumptions.from_values(assumptions_diag(est_core.filter).values)
    if log_capacity:
        a.pack_capacity_source = log_capacity
    return a.add_log(meta, topics)


class _Feed:
    """The bag's messages, in log-time order, through the processors (module docstring)."""

    def __init__(self, prop, est):
        self.prop, self.est = prop, est
        self.battery_id = ""
        self.n_in = 0
        self.corrupt = 0
        self.notes: list[str] = []
        self.validity = ValidityTally()

    def run(self, r: BagReader, rr: _RemappedReader, write, emit, t_end: float,
            progress) -> None:
        """``write(topic, t_ns, data)`` copies an input (None: not copied); ``emit(topic,
        t_ns, msg)`` takes an output message."""
        prop, est, names = self.prop, self.est, rr.names
        total_s = (min(t_end, r.info.end_ns) - r.info.start_ns) / NS_PER_S
        n_in = 0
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
            if write is not None:
                write(topic, t_ns, m.data)
            if topic in NEEDED:
                msg = self._deserialize(m, topic)
                if msg is None:
                    continue
            if topic == FLIGHT_TOPIC:
                t_s = t_ns / NS_PER_S
                ps = prop.on_flight_condition(msg, t_s)
                est.on_propulsion(ps, t_s)
                emit(PROPULSION_TOPIC, t_ns, ps)
            elif topic == BATTERY_TOPIC:
                t_s = t_ns / NS_PER_S
                if not self.battery_id:
                    self.battery_id = msg.serial_number or ""
                prop.on_battery(msg, t_s)
                o = est.on_battery(msg, t_s)
                if o.estimator_state is not None:
                    emit(ESTIMATOR_STATE_TOPIC, t_ns, o.estimator_state)
                if o.endurance is not None:
                    emit(ENDURANCE_TOPIC, t_ns, o.endurance)
                    self.validity.add(o.endurance.valid, o.endurance.soc,
                                      o.endurance.status_text, t_ns / NS_PER_S)
                if o.battery_estimate is not None:
                    emit(BATTERY_ESTIMATE_TOPIC, t_ns, o.battery_estimate)
                if o.plan_forecast is not None and rr.forecasts:
                    emit(FORECAST_TOPIC, t_ns, o.plan_forecast)
            elif topic == PLAN_TOPIC:
                est.on_plan(msg, t_ns / NS_PER_S)
            elif topic == NAVIGATION_TOPIC:
                est.on_navigation(msg, t_ns / NS_PER_S)
        self.n_in = n_in

    def _deserialize(self, m, topic: str):
        """The input message, or None (counted, the first one noted) if it is corrupt."""
        try:
            return deserialize(m.data, NEEDED[topic])
        except Exception as exc:  # RMWError on a truncated/corrupt CDR payload
            self.corrupt += 1
            if self.corrupt == 1:
                self.notes.append(f"corrupt message skipped: {m.topic} at log time "
                                  f"{m.log_time_ns / NS_PER_S:.3f} s ({type(exc).__name__}: "
                                  f"{str(exc).splitlines()[0][:120] if str(exc) else ''})")
            return None


def cli_nodes() -> dict:
    """{node name: PARAMS} of the nodes the offline runner runs (for ``-p`` overrides)."""
    from ..estimation.estimator_params import PARAMS as EST_PARAMS
    from ..estimation.propulsion_processor import PARAMS as PROP_PARAMS
    return {"propulsion_node": PROP_PARAMS, "estimator_node": EST_PARAMS}
