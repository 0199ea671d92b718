"""rosbag2 bags (MCAP storage, metadata version 9 = Jazzy) read and written with ``rosbags``.

rosbag2 / ``ros2 bag`` is not installable everywhere, so the suite reads and writes bags
itself. The files are what ``ros2 bag record -s mcap`` writes: a directory with
``metadata.yaml`` (version 9) and one ``<name>.mcap`` with ``ros2msg`` schemas (the full
``.msg`` text with its dependencies) and ``cdr`` channels; they play with ``ros2 bag play``
and open in Foxglove / PlotJuggler.

Messages stay CDR bytes end to end: rclpy objects go to and from bytes with
``rclpy.serialization`` (no per-field conversion). The rosbags typestore is only used for
the schema text and the type hashes (RIHS01); the custom ``uav_prop_msgs`` types are
registered from their ``.msg`` files (installed share, else the source tree).

Errors: every problem with a bag (missing, not a rosbag2 directory, truncated, corrupt,
missing topics, wrong types) raises :class:`BagError` with a one-line reason naming the
path; the CLIs print it and exit with status 2 (:func:`.command_line.cli_main`).

Writing is atomic (:class:`BagWriter`): the bag is written into a hidden temporary directory
next to the target and renamed onto the target only on a clean close, so an interrupted
record never leaves a complete-looking bag (the partial directory has no ``metadata.yaml``
and is removed on any Python-level exit path).
"""
from __future__ import annotations

import importlib
import os
import shutil
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Iterable, Iterator, Mapping

import yaml

CUSTOM_PACKAGE = "uav_prop_msgs"
ROSBAG2_VERSION = 9        # Jazzy metadata.yaml version
NS_PER_S = 1_000_000_000


class BagError(Exception):
    """A bag cannot be read or written; the text says which bag and what is wrong."""


# ----------------------------------------------------------------------------- types
def _custom_msg_dir() -> Path:
    """Directory of uav_prop_msgs/*.msg: installed share (AMENT_PREFIX_PATH) or the sources."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        d = Path(prefix) / "share" / CUSTOM_PACKAGE / "msg"
        if prefix and d.is_dir() and any(d.glob("*.msg")):
            return d
    d = Path(__file__).resolve().parents[3] / CUSTOM_PACKAGE / "msg"
    if d.is_dir():
        return d
    raise BagError(f"cannot find the {CUSTOM_PACKAGE} .msg files (not in AMENT_PREFIX_PATH "
                   f"share/, nor at {d}); source scripts/env.sh")


@lru_cache(maxsize=1)
def typestore():
    """rosbags typestore: ROS 2 Jazzy standard types + uav_prop_msgs from their .msg text."""
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for f in sorted(_custom_msg_dir().glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"{CUSTOM_PACKAGE}/msg/{f.stem}"))
    store.register(types)
    return store


def known_type(msgtype: str) -> bool:
    """True if ``msgtype`` (pkg/msg/Name) is in :func:`typestore` (can be recorded)."""
    return msgtype in typestore().fielddefs


def type_name(msg_or_cls) -> str:
    """rclpy message (or class) -> ``pkg/msg/Name``, the form rosbag2 and rosbags use."""
    cls = msg_or_cls if isinstance(msg_or_cls, type) else type(msg_or_cls)
    parts = cls.__module__.split(".")
    if len(parts) < 2 or parts[1] != "msg":
        raise BagError(f"{cls!r} is not a ROS message class")
    return f"{parts[0]}/msg/{cls.__name__}"


@lru_cache(maxsize=None)
def msg_class(name: str):
    """``pkg/msg/Name`` (or ``pkg/Name``) -> the rclpy message class."""
    parts = name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or parts[1] != "msg":
        raise BagError(f"message type {name!r} is not of the form pkg/msg/Name")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.msg"), parts[2])
    except (ImportError, AttributeError):
        raise BagError(f"message type {name!r} is not available in this environment "
                       f"(package {parts[0]} not built/sourced?)") from None


def serialize(msg) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)


def deserialize(data: bytes, msgtype: str):
    from rclpy.serialization import deserialize_message
    return deserialize_message(bytes(data), msg_class(msgtype))


# ----------------------------------------------------------------------------- reading
@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    qos: tuple = ()          # its offered_qos_profiles (rosbags Qos; :mod:`.qos`)


@dataclass(frozen=True)
class BagInfo:
    path: Path
    storage_id: str
    version: int
    start_ns: int
    end_ns: int
    message_count: int
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return max(self.end_ns - self.start_ns, 0) / NS_PER_S


@dataclass(frozen=True)
class BagMessage:
    topic: str
    msgtype: str
    log_time_ns: int
    data: bytes


def _bag_dir(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise BagError(f"bag '{p}' does not exist")
    if p.is_file():
        if (p.parent / "metadata.yaml").is_file():
            return p.parent
        raise BagError(f"'{p}' is a file, not a rosbag2 bag directory (no metadata.yaml "
                       f"beside it); give the bag directory")
    if not (p / "metadata.yaml").is_file():
        raise BagError(f"'{p}' is not a rosbag2 bag: no metadata.yaml in it (an interrupted "
                       f"recording leaves none)")
    return p


def read_metadata(path: str | Path) -> dict:
    """The ``rosbag2_bagfile_information`` mapping of the bag's metadata.yaml."""
    d = _bag_dir(path)
    try:
        data = yaml.safe_load((d / "metadata.yaml").read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise BagError(f"bag '{d}': metadata.yaml unreadable: {_one_line(exc)}") from None
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"bag '{d}': metadata.yaml has no rosbag2_bagfile_information mapping")
    return info


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class BagReader:
    """Open a rosbag2 bag (MCAP or sqlite3 storage); validate; iterate raw CDR messages.

    Use as a context manager. ``info`` has the topics, types and counts;
    :meth:`require` checks topics/types; :meth:`messages` yields :class:`BagMessage` in
    log-time order.
    """

    def __init__(self, path: str | Path):
        self.path = _bag_dir(path)
        meta = read_metadata(self.path)
        self.storage_id = str(meta.get("storage_identifier", "?"))
        self.version = int(meta.get("version", 0) or 0)
        for rel in meta.get("relative_file_paths") or []:
            if not (self.path / rel).is_file():
                raise BagError(f"bag '{self.path}': storage file '{rel}' listed in "
                               f"metadata.yaml is missing")
        from rosbags.rosbag2 import Reader

        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except Exception as exc:  # rosbags ReaderError, struct errors, zstd errors ...
            raise BagError(f"bag '{self.path}' ({self.storage_id}) is truncated or corrupt: "
                           f"{_one_line(exc)}") from None
        r = self._reader
        topics = {c.topic: TopicInfo(c.topic, c.msgtype, 0, tuple(
            getattr(c.ext, "offered_qos_profiles", None) or ())) for c in r.connections}
        counts: dict[str, int] = {}
        for c in r.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        topics = {t: replace(i, count=counts[t]) for t, i in topics.items()}
        self.info = BagInfo(self.path, self.storage_id, self.version, r.start_time,
                            r.end_time, r.message_count, topics)
        self._migrations = self._schema_migrations()

    def _schema_migrations(self) -> dict:
        """{connection id: SchemaMigration} of the topics recorded with an older definition of
        a uav_prop_msgs type (:mod:`.schema`); ``schema_notes`` says which, per topic."""
        from .schema import migration_for

        out, self.schema_notes = {}, {}
        for c in self._reader.connections:
            try:
                mig = migration_for(c.msgtype, getattr(c.msgdef, "data", "") or "")
            except Exception as exc:   # a schema rosbags cannot parse: read as it is, said
                self.schema_notes[c.topic] = f"its schema does not parse ({_one_line(exc)})"
                continue
            if mig is not None:
                out[c.id] = mig
                self.schema_notes[c.topic] = mig.note
        return out

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if getattr(self, "_reader", None) is not None:
            try:
                self._reader.close()
            finally:
                self._reader = None

    def require(self, needed: Mapping[str, str | Iterable[str]]) -> None:
        """Raise BagError unless every topic is present with (one of) the given type(s)."""
        missing, wrong = [], []
        for topic, types in needed.items():
            allowed = {types} if isinstance(types, str) else set(types)
            t = self.info.topics.get(topic)
            if t is None or t.count == 0:
                missing.append(f"{topic} ({' or '.join(sorted(allowed))})")
            elif t.msgtype not in allowed:
                wrong.append(f"{topic} is {t.msgtype}, expected {' or '.join(sorted(allowed))}")
        if missing or wrong:
            have = ", ".join(f"{t.name} [{t.msgtype}, {t.count}]"
                             for t in self.info.topics.values()) or "no topics"
            parts = []
            if missing:
                parts.append("missing topic(s) " + ", ".join(missing))
            if wrong:
                parts.append("; ".join(wrong))
            raise BagError(f"bag '{self.path}': {'; '.join(parts)} (the bag has: {have}); "
                           f"use --remap FROM:=TO if the bag uses other names")

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """Raw messages in log-time order (all topics, or those in ``topics``)."""
        r = self._reader
        conns = [c for c in r.connections if topics is None or c.topic in set(topics)]
        if not conns:        # none of the topics asked for (rosbags would read them all)
            return
        try:
            mig = self._migrations
            for conn, t_ns, data in r.messages(connections=conns):
                if conn.id in mig:
                    data = mig[conn.id](data)
                yield BagMessage(conn.topic, conn.msgtype, t_ns, bytes(data))
        except BagError:
            raise
        except Exception as exc:
            raise BagError(f"bag '{self.path}' is corrupt (while reading messages): "
                           f"{_one_line(exc)}") from None


def bag_info(path: str | Path) -> BagInfo:
    with BagReader(path) as r:
        return r.info


# ----------------------------------------------------------------------------- QoS
# ----------------------------------------------------------------------------- writing
class BagWriter:
    """Atomic rosbag2 writer: MCAP storage, version 9 metadata, zstd chunk compression.

    ``BagWriter(out)`` writes into ``<parent>/.<name>.partial-<pid>/<name>/`` and renames that
    onto ``out`` in :meth:`close`. An exception inside ``with`` (or :meth:`abort`) removes the
    partial directory. ``overwrite=True`` replaces an existing bag at ``out`` (only after the
    new one is complete).
    """

    def __init__(self, out: str | Path, *, compress: bool = True, overwrite: bool = False,
                 custom_data: Mapping[str, str] | None = None):
        from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

        self.out = Path(out)
        if self.out.exists() and not overwrite:
            raise BagError(f"output '{self.out}' exists already; remove it or choose another "
                           f"name")
        if not self.out.parent.is_dir():
            raise BagError(f"output directory '{self.out.parent}' does not exist")
        self._tmp_root = self.out.parent / f".{self.out.name}.partial-{os.getpid()}"
        if self._tmp_root.exists():
            shutil.rmtree(self._tmp_root)
        self._tmp_root.mkdir()
        self._w = Writer(self._tmp_root / self.out.name, version=ROSBAG2_VERSION,
                         storage_plugin=StoragePlugin.MCAP)
        if compress:   # zstd chunk compression inside the MCAP (rosbag2 'storage' mode)
            self._w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        for k, v in (custom_data or {}).items():
            self._w.set_custom_data(k, str(v))
        self._w.open()
        self._conns: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.closed = False

    def set_custom_data(self, key: str, value) -> None:
        """One metadata ``custom_data`` entry (any time before :meth:`close`)."""
        self._w.set_custom_data(key, str(value))

    def add_topic(self, topic: str, msgtype: str, qos: Iterable = ()) -> None:
        """Declare ``topic`` with ``pkg/msg/Name``; schema text and hash from the typestore."""
        if topic in self._conns:
            return
        store = typestore()
        if msgtype not in store.fielddefs:
            raise BagError(f"cannot record {topic}: message type {msgtype!r} unknown to the "
                           f"typestore (not a Jazzy standard type nor {CUSTOM_PACKAGE})")
        self._conns[topic] = self._w.add_connection(topic, msgtype, typestore=store,
                                                    offered_qos_profiles=list(qos))
        self.counts[topic] = 0

    def write(self, topic: str, log_time_ns: int, data) -> None:
        """Write one message: CDR bytes, or an rclpy message object (serialized here)."""
        if not isinstance(data, (bytes, bytearray, memoryview)):
            if topic not in self._conns:
                self.add_topic(topic, type_name(data))
            data = serialize(data)
        self._w.write(self._conns[topic], int(log_time_ns), bytes(data))
        self.counts[topic] += 1

    def close(self) -> Path:
        """Finish the bag and move it onto ``out``; returns ``out``."""
        if self.closed:
            return self.out
        try:
            self._w.close()
            done = self._tmp_root / self.out.name
            if self.out.exists():
                old = self._tmp_root / (self.out.name + ".old")
                os.replace(self.out, old)
            os.replace(done, self.out)
        except BaseException:
            self.abort()
            raise
        shutil.rmtree(self._tmp_root, ignore_errors=True)
        self.closed = True
        return self.out

    def abort(self) -> None:
        """Drop the partial bag (nothing is left at ``out`` that was not there before)."""
        if self.closed:
            return
        self.closed = True
        try:
            self._w.abort()
        except Exception:
            pass
        shutil.rmtree(self._tmp_root, ignore_errors=True)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


# ----------------------------------------------------------------------------- processors
def node_params(node_name: str, overrides: Mapping | None = None,
                directory: str | Path | None = None) -> dict:
    """A node's parameters as the live graph loads them: ``config/<node_name>.yaml``
    (standard ROS 2 params file, if present) overlaid with ``overrides``."""
    from ..config import config_dir
    from ..ros.params import read_params_file

    path = Path(directory or config_dir()) / f"{node_name}.yaml"
    values = read_params_file(path, node_name) if path.exists() else {}
    values.pop("use_sim_time", None)
    values.update(overrides or {})
    return values
