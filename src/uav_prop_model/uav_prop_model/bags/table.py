"""Outputs as columnar tables: one Parquet file per topic, one row per message, one column
per leaf field (``pyarrow``), for analysis over many flights (DuckDB, pandas, polars).

Columns: ``log_time_s`` (the bag's log time of the message, seconds), ``stamp_s`` (the header
stamp, seconds) and ``frame_id``, then every other field by its dotted path
(``motor.efficiency``); arrays and sequences are list columns, strings strings. The numbers are
the messages' own as a bag holds them (a float32 field, e.g. of sensor_msgs/BatteryState, is
rounded to float32 as serialisation does, then widened to float64 exactly), so a table and a
bag of the same run hold the same values (test_offline_table).

File names: the topic without its leading slash, '/' -> '.': ``uav_prop.endurance.parquet``.
The file's key-value metadata holds the topic, its type and whatever the caller adds (the
offline run's assumptions), like a bag's ``custom_data``.

:class:`OutputRate` thins outputs to at most a chosen rate per topic (the first message of
each 1/rate cell of log time is kept), for a bag or a table of a long flight.
"""
from __future__ import annotations

import json
import operator
from pathlib import Path

import numpy as np

NS_PER_S = 1_000_000_000


def table_file(topic: str) -> str:
    return topic.strip("/").replace("/", ".") + ".parquet"


def _columns(msg, prefix: str = "") -> list[tuple[str, object, bool]]:
    """(column, getter, float32) of every leaf field of ``msg`` (an instance, so nested types
    are known), depth first in the message's field order; a float32 scalar column is rounded
    to float32 as a whole when the table is written (:meth:`_TopicTable.arrow`), not per
    message."""
    out: list[tuple[str, object, bool]] = []
    for name, ftype in msg.get_fields_and_field_types().items():
        path = prefix + name
        value = getattr(msg, name)
        if ftype == "std_msgs/Header":
            get = operator.attrgetter(path)
            out.append((prefix + "stamp_s", lambda m, g=get:
                        g(m).stamp.sec + g(m).stamp.nanosec * 1e-9, False))
            out.append((prefix + "frame_id", operator.attrgetter(path + ".frame_id"), False))
        elif hasattr(value, "get_fields_and_field_types"):
            out += _columns(value, path + ".")
        elif "[" in ftype or ftype.startswith("sequence<"):
            get = operator.attrgetter(path)
            f32 = ftype.startswith(("float[", "sequence<float>", "sequence<float,"))
            out.append((path, (lambda m, g=get: np.asarray(g(m), np.float32).tolist()) if f32
                        else (lambda m, g=get: list(g(m))), False))
        else:
            out.append((path, operator.attrgetter(path), ftype == "float"))
    return out


class _TopicTable:
    def __init__(self, topic: str, msgtype: str, first):
        self.topic, self.msgtype = topic, msgtype
        self.spec = _columns(first)
        self.log_time_s: list[float] = []
        self.values: list[list] = [[] for _ in self.spec]

    def add(self, t_ns: int, msg) -> None:
        self.log_time_s.append(t_ns / NS_PER_S)
        for col, (_, get, _f32) in zip(self.values, self.spec):
            col.append(get(msg))

    def arrow(self, metadata: dict[str, str]):
        import pyarrow as pa
        data = {"log_time_s": pa.array(self.log_time_s, pa.float64())}
        for (name, _, f32), col in zip(self.spec, self.values):
            data[name] = pa.array(np.asarray(col, np.float32).astype(np.float64)) if f32 \
                else pa.array(col)
        meta = {"topic": self.topic, "type": self.msgtype, **metadata}
        return pa.table(data, metadata={k: str(v) for k, v in meta.items()})


class TableSink:
    """Collects output messages per topic and writes one Parquet file each on :meth:`close`
    (into ``out_dir``); ``metadata``: key-value pairs for every file (str values)."""

    def __init__(self, out_dir: str | Path, metadata: dict[str, str] | None = None):
        self.out_dir = Path(out_dir)
        self.metadata = dict(metadata or {})
        self.tables: dict[str, _TopicTable] = {}

    def add(self, topic: str, msgtype: str, t_ns: int, msg) -> None:
        tab = self.tables.get(topic)
        if tab is None:
            tab = self.tables[topic] = _TopicTable(topic, msgtype, msg)
        tab.add(t_ns, msg)

    def close(self) -> dict[str, Path]:
        """Write the files (atomically: a temporary name, then renamed); {topic: path}."""
        import pyarrow.parquet as pq
        self.out_dir.mkdir(parents=True, exist_ok=True)
        paths = {}
        for topic, tab in self.tables.items():
            path = self.out_dir / table_file(topic)
            tmp = path.with_suffix(".parquet.tmp")
            pq.write_table(tab.arrow(self.metadata), tmp, compression="zstd")
            tmp.replace(path)
            paths[topic] = path
        return paths


def read_table(path: str | Path):
    """A pyarrow Table of one written file (its metadata decoded: ``table_metadata``)."""
    import pyarrow.parquet as pq
    return pq.read_table(path)


def table_metadata(table) -> dict[str, str]:
    meta = table.schema.metadata or {}
    return {k.decode(): v.decode() for k, v in meta.items()}


class OutputRate:
    """At most ``rate_hz`` messages per second per topic (0: all): :meth:`keep` is True for
    the first message in each 1/rate cell of log time (cells on a fixed grid, so a 10 Hz
    topic thinned to 1 Hz keeps one message per second, without drift)."""

    def __init__(self, rate_hz: float = 0.0):
        if not rate_hz >= 0.0:
            raise ValueError(f"output rate must be >= 0 Hz, got {rate_hz!r}")
        self.period_ns = int(round(NS_PER_S / rate_hz)) if rate_hz > 0 else 0
        self.cell: dict[str, int] = {}

    def keep(self, topic: str, t_ns: int) -> bool:
        if not self.period_ns:
            return True
        cell = t_ns // self.period_ns
        if self.cell.get(topic) == cell:
            return False
        self.cell[topic] = cell
        return True


def metadata_json(values: dict) -> dict[str, str]:
    """Metadata values as strings (dicts/lists as JSON)."""
    return {k: v if isinstance(v, str) else json.dumps(v) for k, v in values.items()}
