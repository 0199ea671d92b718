"""The demo's account of its messages: what was published, what each receiver got, on the
terminal, in the summary and live on ``/diagnostics`` (``demo: pacing``).

Why count rather than keep lockstep at every speed: ``--speed N`` is the demo of a real
aircraft, whose autopilot waits for nobody; a graph that cannot keep up with it on this machine
would drop messages on the aircraft too, and that is what the operator needs to see (the
WARN says so and that ``--speed 0``, lockstep, keeps every message). The counting itself is
:class:`~uav_prop_model.ros.traffic.Traffic`; the run's data (:class:`.demo_record.RunData`)
is tapped from the publishers, so the summary's truth and metrics are those of what was
published.
"""
from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..ros import topics
from ..ros.traffic import Traffic, pacing_status, worst_first
from .demo_record import RunData

HINT = "--speed 0 (lockstep) keeps every message"


class Pacing:
    """Traffic counters over the graph's nodes, fed into ``rec``; the status on ``node``."""

    def __init__(self, node, rec: RunData, period_s: float = 1.0):
        self.node = node
        self.traffic = Traffic()
        for topic, fn in rec.handlers().items():
            self.traffic.tap(topics.absolute(topic), fn)
        self.pub = node.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.period_s = period_s
        self._next_s = 0.0
        self.last = None

    def watch(self, nodes) -> None:
        for n in nodes:
            self.traffic.watch(n)

    def add_bag(self, bag) -> None:
        """The bag recorder as a receiver of every topic it records (one never subscribed
        to, for want of a publisher, counts as all dropped)."""
        self.traffic.add_receiver("bag", lambda: {t: bag.counts_received.get(t, 0)
                                                  for t in bag.types})

    def tick(self) -> None:
        """Publish the live status once per ``period_s`` (call it as often as you like)."""
        now = time.monotonic()
        if now >= self._next_s:
            self._next_s = now + self.period_s
            self.publish(final=False)

    def publish(self, final: bool) -> None:
        """``demo: pacing`` on /diagnostics: live, a message is missed once ``lag_s`` late;
        ``final`` (the graph drained), the exact counts."""
        t = self.traffic
        dropped = t.dropped() if final else t.lagging()
        st = pacing_status(dropped, t.published, final, hint=HINT)
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        arr.status = [st]
        self.pub.publish(arr)
        self.last = st

    def summary(self=None) -> dict:
        """:meth:`Traffic.summary` (called on the class: of a run that never started)."""
        return (self.traffic if self is not None else Traffic()).summary()


def pacing_rows(p: dict | None) -> list[tuple[str, str]]:
    """The summary table's rows about dropped messages (``p``: :meth:`Pacing.summary`)."""
    if p is None:
        return []
    if not p["any_dropped"]:
        return [("messages dropped", "none (every published message was received)")]
    pub = p["published_by_topic"]
    rows = [("messages dropped", f"YES: the graph fell behind ({HINT})")]
    by_topic: dict[str, list[str]] = {}
    for share, topic, rcv in worst_first(p["dropped_share_by_receiver"]):
        by_topic.setdefault(topic, []).append(f"{rcv} {share:.1%}")
    for topic, parts in by_topic.items():
        rows.append((f"  {topic}", f"of {pub.get(topic, 0)} published, not received by: "
                                   + ", ".join(parts)))
    return rows
