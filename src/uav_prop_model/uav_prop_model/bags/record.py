"""Record ROS 2 topics into a rosbag2/MCAP bag (``ros2 bag record -s mcap`` where absent).

``python -m uav_prop_model.bags.record OUT [--topics T ...] [--qos auto|reliable|best_effort]
[--duration S] [--max-messages N] [--use-sim-time]``

* Subscriptions are raw (CDR bytes straight into the bag, no conversion). Types: the suite's
  own topics are known up front (``ros/topics.py``); any other topic's type is taken from the
  graph once a publisher appears. Default topics (:data:`DEFAULT_TOPICS`, ``topics.RECORDED``):
  every topic the report, the Foxglove/PlotJuggler layouts and the dashboard read.
* ``--qos auto`` (default): subscribe when the first publisher is seen, best effort if any
  publisher is best effort, else reliable (keep last ``--depth``), transient local if every
  publisher is (the mission plan: :data:`.qos.LATCHED`, so a plan published before the
  recorder started is recorded); its offered QoS goes into metadata.yaml as rosbag2 does
  (:mod:`.qos`). ``reliable``/``best_effort`` subscribe at once (latched topics reliable and
  transient local).
* Stamps (log time) = receive time on the node clock: sim time with ``--use-sim-time``
  (``/clock``), else wall time.
* The bag is MCAP with the ``ros2msg`` schemas of every type (Foxglove / PlotJuggler decode
  custom messages from them), zstd chunks, metadata version 9.
* Atomic: written in a hidden ``.OUT.partial-<pid>`` directory and renamed to ``OUT`` on a clean
  stop (Ctrl-C / SIGTERM / ``--duration`` / ``--max-messages``). A crash removes the partial
  directory; a kill -9 leaves only the hidden partial directory without ``metadata.yaml``.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections import deque
from pathlib import Path

from ..ros import topics as T
from .command_line import cli_main
from .io import BagError, BagWriter, msg_class
from .qos import LATCHED, from_rclpy, topic_qos

DEFAULT_TOPICS: dict[str, str] = T.typed(*T.RECORDED)
KNOWN_TYPES: dict[str, str] = T.typed(*T.TYPES)     # every suite topic's type, up front


class BagRecorder:
    """Raw subscriptions on ``node`` writing into a :class:`BagWriter` at ``out``.

    Call :meth:`poll` periodically (a 0.1 s timer does it) to subscribe to topics whose
    publishers appear later; :meth:`close` finishes the bag (atomic rename), :meth:`abort`
    drops it.
    """

    def __init__(self, node, out: str | Path, topics: list[str] | None = None, *,
                 types: dict[str, str] | None = None, qos: str = "auto", depth: int = 1000,
                 overwrite: bool = False, max_messages: int | None = None,
                 writer_thread: bool = True):
        if qos not in ("auto", "reliable", "best_effort"):
            raise BagError(f"qos must be auto|reliable|best_effort, got {qos!r}")
        self.node = node
        self.qos_mode, self.depth = qos, int(depth)
        self.max_messages = max_messages
        names = list(topics) if topics else list(DEFAULT_TOPICS)
        bad = [t for t in names if not t.startswith("/")]
        if bad:
            raise BagError(f"topic names must be absolute (/name): {bad}")
        self.types = {t: (types or {}).get(t) or KNOWN_TYPES.get(t) for t in names}
        self.writer = BagWriter(out, overwrite=overwrite)
        self.subs: dict[str, object] = {}
        self.subscribed: set[str] = set()
        self.count = 0
        self.counts_received: dict[str, int] = {}
        self.done = False
        self._clock = node.get_clock()
        # Storage (serialising records, zstd on each 1 MB chunk) runs in its own thread so a
        # chunk flush never stalls the executor that also serves other nodes' callbacks.
        self._queue: deque = deque()
        self._wake = threading.Event()
        self._writer_error: BaseException | None = None
        self._thread = None
        if writer_thread:
            self._thread = threading.Thread(target=self._drain_loop, name="bag_record_writer",
                                            daemon=True)
            self._thread.start()
        self.poll()
        # graph polling on the steady clock: with use_sim_time a ROS-time timer would not fire
        # before the first /clock, i.e. not before the publishers we wait for start playing
        from rclpy.clock import Clock, ClockType
        self._timer = node.create_timer(0.1, self.poll,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def pending(self) -> list[str]:
        return [t for t in self.types if t not in self.subscribed]

    def poll(self) -> None:
        """Subscribe to every pending topic whose type (and, for auto QoS, publisher) is known."""
        if not self.pending:
            return
        graph = dict(self.node.get_topic_names_and_types())
        for topic in self.pending:
            if self.types[topic] is None and topic in graph:
                self.types[topic] = graph[topic][0]
            if self.types[topic] is None:
                continue
            pubs = self.node.get_publishers_info_by_topic(topic)
            if self.qos_mode == "auto" and not pubs:
                continue
            self._subscribe(topic, pubs)

    def _subscribe(self, topic: str, pubs) -> None:
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        msgtype = self.types[topic]
        cls = msg_class(msgtype)
        if self.qos_mode == "auto":
            best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                              for p in pubs)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in pubs)
        else:
            best_effort = self.qos_mode == "best_effort"
            latched = topic in LATCHED and not best_effort
        # transient local only if every publisher is (else they would not match): a plan
        # published before the recorder started is still recorded
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                         reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                      else ReliabilityPolicy.RELIABLE),
                         durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else DurabilityPolicy.VOLATILE))
        offered = [from_rclpy(p.qos_profile) for p in pubs[:1]] or \
            topic_qos(topic, reliable=not best_effort, depth=10)
        self.writer.add_topic(topic, msgtype, offered)
        self.subscribed.add(topic)
        self.subs[topic] = self.node.create_subscription(
            cls, topic, lambda data, t=topic: self._on_msg(t, data), qos, raw=True)

    def _on_msg(self, topic: str, data: bytes) -> None:
        if self.done:
            return
        t_ns = self._clock.now().nanoseconds
        if self._thread is None:
            self.writer.write(topic, t_ns, data)
        else:
            self._queue.append((topic, t_ns, data))
            self._wake.set()
        self.count += 1
        self.counts_received[topic] = self.counts_received.get(topic, 0) + 1
        if self.max_messages is not None and self.count >= self.max_messages:
            self.done = True

    def _drain(self) -> None:
        q, write = self._queue, self.writer.write
        while q:
            write(*q.popleft())

    def _drain_loop(self) -> None:
        try:
            while True:
                self._wake.wait(0.2)
                self._wake.clear()
                self._drain()
                if self._stop_thread:
                    self._drain()
                    return
        except BaseException as exc:   # reported by close()
            self._writer_error = exc

    _stop_thread = False

    def _teardown(self) -> None:
        self.done = True
        self.node.destroy_timer(self._timer)
        for s in self.subs.values():
            self.node.destroy_subscription(s)
        self.subs = {}
        if self._thread is not None:
            self._stop_thread = True
            self._wake.set()
            self._thread.join()
            self._thread = None

    def close(self) -> Path:
        self._teardown()
        if self._writer_error is not None:
            self.writer.abort()
            raise BagError(f"recording into {self.writer.out} failed: {self._writer_error}")
        self._drain()
        return self.writer.close()

    def abort(self) -> None:
        self._teardown()
        self.writer.abort()

    @property
    def counts(self) -> dict[str, int]:
        return dict(self.writer.counts)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.record",
                                 description="Record topics into a rosbag2/MCAP bag.")
    ap.add_argument("out", help="output bag directory (must not exist)")
    ap.add_argument("--topics", nargs="+", default=None,
                    help="absolute topic names (default: every topic the report, the layouts "
                         "and the dashboard read: " + " ".join(DEFAULT_TOPICS) + ")")
    ap.add_argument("--type", nargs="+", action="extend", default=[], metavar="TOPIC:=TYPE",
                    help="message type of a topic not known up front (pkg/msg/Name)")
    ap.add_argument("--qos", choices=("auto", "reliable", "best_effort"), default="auto")
    ap.add_argument("--depth", type=int, default=1000, help="subscription history depth")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="stop after S seconds of wall time")
    ap.add_argument("--max-messages", type=int, default=None, metavar="N",
                    help="stop after N messages")
    ap.add_argument("--use-sim-time", action="store_true",
                    help="stamp with /clock time (use_sim_time)")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    return ap


def _run(argv: list[str] | None) -> int:
    a = build_parser().parse_args(argv)
    types = {}
    for item in a.type:
        if ":=" not in item:
            raise BagError(f"--type {item!r} is not TOPIC:=pkg/msg/Name")
        k, v = item.split(":=", 1)
        types[k] = v
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.parameter import Parameter

    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    node = rclpy.create_node("bag_record", parameter_overrides=[
        Parameter("use_sim_time", value=bool(a.use_sim_time))])
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    rec = None
    try:
        rec = BagRecorder(node, a.out, a.topics, types=types, qos=a.qos, depth=a.depth,
                          overwrite=a.overwrite, max_messages=a.max_messages)
        print(f"recording {len(rec.types)} topic(s) into {a.out}", file=sys.stderr)
        t_end = time.monotonic() + a.duration if a.duration is not None else float("inf")
        while not stop["flag"] and not rec.done and time.monotonic() < t_end:
            try:
                ex.spin_once(timeout_sec=0.1)
            except ExternalShutdownException:
                break
        out = rec.close()
        print(f"wrote {out}: {rec.count} messages ("
              + ", ".join(f"{t} {n}" for t, n in rec.counts.items()) + ")"
              + (f"; never subscribed (no publisher/type): {rec.pending}" if rec.pending
                 else ""), file=sys.stderr)
    except BaseException:
        if rec is not None:
            rec.abort()
        raise
    finally:
        ex.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
