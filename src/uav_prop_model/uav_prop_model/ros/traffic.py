"""What the nodes of an in-process graph published and received, per topic, and the share lost.

A paced run (``speed > 0``) waits for nobody, as a real autopilot: on a busy machine the one
executor falls behind, the subscriptions' queues overflow and messages are dropped (seen:
62 % of the PropulsionStates, 30 % of the battery samples at ``make demo SPEED=10`` on a loaded
2-core machine), and nothing said so. :class:`Traffic` counts every message at the publisher
(the node's ``publish`` wrapped) and at each receiver (a node's subscription callback wrapped,
or a counter given by :meth:`Traffic.add_receiver`, e.g. the bag recorder's): the dropped
share of (receiver, topic) = 1 - received / published. ``tap`` hands every *published*
message to a function too, so whatever is computed from it (the demo's metrics) is computed
on what was actually published, not on the copy a lagging subscriber happened to get.

:func:`pacing_status` turns the counts into a ``diagnostic_msgs/DiagnosticStatus`` named
``demo: pacing`` (OK: every message received; WARN: some dropped, or more than ``lag_s`` late
while the run goes on). Only the graph's data topics are counted: not ``/clock`` (keep-last-1
by design: only the latest time matters) nor ``/diagnostics`` (monitoring, on timers).
"""
from __future__ import annotations

import time
from collections import deque
from typing import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from . import topics as T

DATA_TOPICS = frozenset(T.absolute(t) for t in T.TYPES) - {T.CLOCK, T.DIAGNOSTICS}
STATUS_NAME = "demo: pacing"


class Traffic:
    """Publish/receive counters on the ``topics`` (absolute names) of the watched nodes."""

    def __init__(self, topics: Iterable[str] = DATA_TOPICS, lag_s: float = 1.0):
        self.topics = frozenset(topics)
        self.published: dict[str, int] = {}
        self.received: dict[str, dict[str, int]] = {}     # receiver -> topic -> count
        self._external: dict[str, Callable[[], dict[str, int]]] = {}
        self._taps: dict[str, list[Callable]] = {}
        self.lag_s = lag_s
        self._history: deque = deque()                    # (wall s, published copy)

    # ---- wiring -------------------------------------------------------------------------
    def watch(self, node) -> None:
        """Count ``node``'s publishers and subscriptions on the tracked topics."""
        name = node.get_name()
        for pub in node.publishers:
            if pub.topic_name in self.topics:
                pub.publish = self._counted_publish(pub.topic_name, pub.publish)
        for sub in node.subscriptions:
            if sub.topic_name in self.topics:
                counts = self.received.setdefault(name, {})
                counts.setdefault(sub.topic_name, 0)
                sub.callback = _counted_callback(counts, sub.topic_name, sub.callback)

    def add_receiver(self, name: str, counts: Callable[[], dict[str, int]]) -> None:
        """A receiver that counts by itself (``counts()``: topic -> messages received)."""
        self._external[name] = counts

    def tap(self, topic: str, fn: Callable) -> None:
        """``fn(msg)`` for every message published on ``topic`` (absolute name)."""
        self._taps.setdefault(topic, []).append(fn)

    def _counted_publish(self, topic: str, publish: Callable) -> Callable:
        taps = self._taps.setdefault(topic, [])
        published = self.published

        def counted(msg) -> None:
            published[topic] = published.get(topic, 0) + 1
            for fn in taps:
                fn(msg)
            publish(msg)
        return counted

    # ---- figures ------------------------------------------------------------------------
    def receivers(self) -> dict[str, dict[str, int]]:
        """receiver -> topic -> messages received (tracked topics it subscribes to)."""
        out = {k: dict(v) for k, v in self.received.items()}
        for name, fn in self._external.items():
            out[name] = {t: n for t, n in fn().items() if t in self.topics}
        return out

    def total(self) -> int:
        """Every message counted so far (published and received): still while quiet."""
        return sum(self.published.values()) + sum(
            sum(c.values()) for c in self.receivers().values())

    def settled(self) -> bool:
        """Every receiver has every message published on its topics (nothing in flight)."""
        pub = self.published
        return all(n >= pub.get(t, 0) for c in self.receivers().values() for t, n in c.items())

    def dropped(self, published: dict[str, int] | None = None) -> dict[str, dict[str, float]]:
        """receiver -> topic -> share of the published messages it did not receive
        (``published``: the counts to compare with, default the present ones)."""
        pub = self.published if published is None else published
        out: dict[str, dict[str, float]] = {}
        for name, counts in self.receivers().items():
            for topic, n in counts.items():
                p = pub.get(topic, 0)
                out.setdefault(name, {})[topic] = max(0.0, 1.0 - n / p) if p else 0.0
        return out

    def lagging(self, now_s: float | None = None) -> dict[str, dict[str, float]]:
        """:meth:`dropped` against the counts published ``lag_s`` ago: a message is only
        missed once it is that late (in flight is not lost). Call it periodically."""
        now_s = time.monotonic() if now_s is None else now_s
        h = self._history
        h.append((now_s, dict(self.published)))
        while len(h) > 1 and h[1][0] <= now_s - self.lag_s:
            h.popleft()
        if h[0][0] > now_s - self.lag_s:
            return {}
        return self.dropped(h[0][1])

    def summary(self) -> dict:
        """The run's figures for a summary file (after the graph is drained)."""
        dropped = self.dropped()
        worst: dict[str, float] = {}
        for counts in dropped.values():
            for topic, share in counts.items():
                worst[topic] = max(worst.get(topic, 0.0), share)
        return {"published_by_topic": dict(sorted(self.published.items())),
                "received_by_receiver": {k: dict(sorted(v.items()))
                                         for k, v in sorted(self.receivers().items())},
                "dropped_share_by_receiver": {
                    k: {t: round(s, 6) for t, s in sorted(v.items())}
                    for k, v in sorted(dropped.items())},
                "dropped_share_by_topic": {t: round(s, 6) for t, s in sorted(worst.items())},
                "any_dropped": any(s > 0.0 for s in worst.values())}


def _counted_callback(counts: dict[str, int], topic: str, callback: Callable) -> Callable:
    def counted(msg) -> None:
        counts[topic] += 1
        callback(msg)
    return counted


def worst_first(dropped: dict[str, dict[str, float]]) -> list[tuple[float, str, str]]:
    """(share, topic, receiver) with share > 0, the largest first."""
    rows = [(s, t, r) for r, c in dropped.items() for t, s in c.items() if s > 0.0]
    return sorted(rows, reverse=True)


def pacing_status(dropped: dict[str, dict[str, float]], published: dict[str, int],
                  final: bool, hint: str = "") -> DiagnosticStatus:
    """``demo: pacing``: OK when every published message was received, else WARN naming the
    worst (topic, receiver) pairs; one KeyValue per pair with a loss (and ``hint``)."""
    rows = worst_first(dropped)
    st = DiagnosticStatus(name=STATUS_NAME, hardware_id="demo")
    n = sum(published.values())
    if not rows:
        st.level = DiagnosticStatus.OK
        st.message = f"every message received ({n} published)"
    else:
        st.level = DiagnosticStatus.WARN
        what = "dropped" if final else "dropped or late"
        st.message = (f"fell behind: {what} " + ", ".join(
            f"{s:.0%} of {t} at {r}" for s, t, r in rows[:2])
            + (f" (+{len(rows) - 2} more)" if len(rows) > 2 else ""))
    st.values = [KeyValue(key="messages published", value=str(n))] + [
        KeyValue(key=f"{t} -> {r} dropped", value=f"{s:.1%}") for s, t, r in rows]
    if rows and hint:
        st.values.append(KeyValue(key="hint", value=hint))
    return st
