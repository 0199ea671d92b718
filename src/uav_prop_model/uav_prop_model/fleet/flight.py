"""One flight log of a fleet, end to end: import, offline run into Parquet tables, the
per-flight metrics and the pack it learnt; never raises (a failure is a row that says why).

Output, in ``OUT/flights/NAME/``: ``input/`` (the imported bag, for a log that is not one),
``tables/`` (one Parquet file per output topic: :mod:`~..bags.table`), ``bag/`` (only with
``write_bag``), ``flight.json`` (the row of the fleet table, written last and atomically: a
flight with it is done) and ``error.txt`` (the traceback of a failure).

The metrics are those of ``make realdata`` (:mod:`~..bench.realdata_metrics`), from the
measured battery samples as the log holds them (a flight CSV's own columns; else the bag's
battery topic) against the coulomb count, for any log with a measured current.

The pack (:func:`pack_id`): the battery's serial number in the log, else the first pattern
of the pack map that matches the log's name or path (``--pack-map FILE``), else none (the
flight is in the fleet table but in no pack's history).
"""
from __future__ import annotations

import fnmatch
import hashlib
import json
import math
import os
import resource
import time
import traceback
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .logs import LogEntry

FLIGHTS_DIR = "flights"
DONE_FILE = "flight.json"
MAVROS_BATTERY = "/mavros/battery"


@dataclass(frozen=True)
class FleetOptions:
    """How every flight is run (picklable: it travels to the workers)."""
    params: tuple[str, ...] = ()          # NAME:=VALUE items, as ``-p`` on the command line
    aircraft: str = ""                    # aircraft file for logs that do not name one
    pack_map: tuple[tuple[str, str], ...] = ()   # (glob on the log's name or path, pack id)
    battery_only: bool = False            # ignore the log's flight condition (V x I only)
    write_bag: bool = False               # also the output bag (the tables always)
    output_rate_hz: float = 0.0           # at most this many outputs/s per topic (0: all)

    def key(self) -> str:
        """Changes when anything that changes a flight's figures does."""
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:16]


def flight_dir(out: str | Path, entry: LogEntry) -> Path:
    return Path(out) / FLIGHTS_DIR / entry.name


def done_row(out: str | Path, entry: LogEntry, options: FleetOptions) -> dict | None:
    """The row of a flight already run on this log (unchanged) with these options, else None."""
    path = flight_dir(out, entry) / DONE_FILE
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    same = row.get("fingerprint") == entry.fingerprint and row.get("options") == options.key()
    return row if same and row.get("status") == "ok" else None


def pack_id(entry: LogEntry, battery_id: str, options: FleetOptions) -> tuple[str, str]:
    """(pack id, where it came from: 'log' | 'map' | '')."""
    if battery_id:
        return battery_id, "log"
    for pattern, pid in options.pack_map:
        if fnmatch.fnmatch(entry.name, pattern) or fnmatch.fnmatch(entry.path, pattern):
            return pid, "map"
    return "", ""


def _import(entry: LogEntry, fdir: Path, options: FleetOptions) -> Path:
    import importlib
    if not entry.importer:
        return Path(entry.path)
    fdir.mkdir(parents=True, exist_ok=True)
    convert = importlib.import_module(entry.importer).convert
    return convert(entry.path, fdir / "input", overwrite=True, aircraft=options.aircraft).out


def measured_battery(entry: LogEntry, bag: Path, battery_topic: str):
    """(t [s], V, I positive discharging) as the log holds them, float64."""
    if entry.importer.endswith("flight_csv"):
        from ..bags.flight_csv import default_time_offset_s, read_flight
        s = read_flight(entry.path)
        return s.battery_t_s + default_time_offset_s(s), s.voltage_v, s.current_a
    from ..bags.io import NS_PER_S, BagReader, deserialize
    t, v, i = [], [], []
    with BagReader(bag) as r:
        for m in r.messages([battery_topic]):
            msg = deserialize(m.data, m.msgtype)
            h = msg.header.stamp
            t.append(h.sec + 1e-9 * h.nanosec or m.log_time_ns / NS_PER_S)
            v.append(msg.voltage)
            i.append(-msg.current)
    return np.array(t), np.array(v), np.array(i)


def _column(table, name: str) -> np.ndarray:
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)


def flight_metrics(entry: LogEntry, bag: Path, battery_topic: str, res):
    """The realdata metrics of one run (``res``: its OfflineResult), and its phases."""
    import pyarrow.parquet as pq
    from ..bench import realdata_metrics as rm
    from ..ros import topics as T
    e = pq.read_table(res.tables[T.absolute(T.ENDURANCE)])
    s = pq.read_table(res.tables[T.absolute(T.ESTIMATOR_STATE)])
    t, v, i = measured_battery(entry, bag, battery_topic)
    d = rm.FlightData(t_s=t, voltage_v=v, current_a=i, est_t_s=_column(e, "stamp_s"),
                      soc=_column(e, "soc"), soc_std=_column(e, "soc_std"),
                      endurance_s=_column(e, "endurance_s"), valid=_column(e, "valid"),
                      state_t_s=_column(s, "stamp_s"),
                      measured_voltage_v=_column(s, "measured_voltage_v"),
                      predicted_voltage_v=_column(s, "predicted_voltage_v"))
    filt = res.estimator.filter
    return rm.flight_metrics(d, filt.capacity_nominal_ah, filt.circuit.soc_from_rest_voltage)


def _offline(entry: LogEntry, in_bag: Path, fdir: Path, options: FleetOptions):
    from ..bags.io import read_metadata
    from ..bags.offline import FLIGHT_TOPIC, cli_nodes, run_offline
    from ..ros.param_overrides import apply_overrides
    topics = {t["topic_metadata"]["name"] for t in
              read_metadata(in_bag).get("topics_with_message_count", [])}
    remaps = {MAVROS_BATTERY: "/battery"} if MAVROS_BATTERY in topics and \
        "/battery" not in topics else {}
    drop = (FLIGHT_TOPIC,) if options.battery_only and FLIGHT_TOPIC in topics else ()
    items = list(options.params) + ([f"aircraft:={options.aircraft}"]
                                    if options.aircraft else [])
    over = apply_overrides(items, cli_nodes())
    res = run_offline(in_bag, fdir / "bag", remaps=remaps, overwrite=True,
                      propulsion_params=over.get("propulsion_node"),
                      estimator_params=over.get("estimator_node"), tables=fdir / "tables",
                      write_bag=options.write_bag, output_rate_hz=options.output_rate_hz,
                      drop_topics=drop)
    battery_topic = MAVROS_BATTERY if remaps else "/battery"
    return res, battery_topic


def failed_row(entry: LogEntry, options: FleetOptions, error: str = "") -> dict:
    """A flight's row before it ran (status failed, ``error``), which the run fills in."""
    return {"flight": entry.name, "log": entry.path, "importer": entry.importer or "bag",
            "fingerprint": entry.fingerprint, "options": options.key(), "status": "failed",
            "error": error, "pack_id": "", "pack_id_source": ""}


def run_flight(entry: LogEntry, out: str, options: FleetOptions) -> dict:
    """Run one log (module docstring); the fleet table's row."""
    from ..estimation.pack_health import learnt_from
    from ..report.metrics import json_safe
    t0 = time.perf_counter()
    fdir = flight_dir(out, entry)
    fdir.mkdir(parents=True, exist_ok=True)
    row = failed_row(entry, options)
    try:
        in_bag = _import(entry, fdir, options)
        res, battery_topic = _offline(entry, in_bag, fdir, options)
        metrics, phases = flight_metrics(entry, in_bag, battery_topic, res)
        pid, source = pack_id(entry, res.battery_id, options)
        start = float(phases.t_takeoff_s) if math.isfinite(phases.t_takeoff_s) else math.nan
        pack = learnt_from(res.estimator.filter, pid, entry.name, _first_stamp(res, start),
                           metrics.get("charge_drawn_ah", math.nan),
                           res.estimator.faults.voltage_offset_v)
        a = res.assumptions
        row.update(status="ok", pack_id=pid, pack_id_source=source,
                   aircraft=a.aircraft_line() if a else "", pack=a.pack_line() if a else "",
                   bag_duration_s=res.bag_duration_s, offline_wall_s=res.wall_s,
                   offline_x_real_time=res.x_real_time, input_messages=res.input_messages,
                   output_messages=res.output_messages, notes="; ".join(res.notes),
                   phase_notes="; ".join(phases.notes), **metrics,
                   **({f"pack_{k}": v for k, v in pack.as_dict().items()
                       if k not in ("pack_id", "flight")} if pack else {}))
    except Exception as exc:   # one log's failure is recorded; the fleet goes on
        row["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
        (fdir / "error.txt").write_text(traceback.format_exc())
    row["wall_s"] = time.perf_counter() - t0
    row["worker_max_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    tmp = fdir / (DONE_FILE + ".tmp")
    tmp.write_text(json.dumps(json_safe(row), indent=1) + "\n")
    os.replace(tmp, fdir / DONE_FILE)
    return json_safe(row)


def _first_stamp(res, fallback: float) -> float:
    """The first output's stamp [s]: orders a pack's flights in time."""
    import pyarrow.parquet as pq
    from ..ros import topics as T
    path = res.tables.get(T.absolute(T.ENDURANCE))
    if path is None:
        return fallback
    col = _column(pq.read_table(path, columns=["stamp_s"]), "stamp_s")
    return float(col[0]) if col.size else fallback
