"""diagnostic_msgs/DiagnosticArray on ``/diagnostics`` from a processor's ROS-free entries.

Processors return ``list[input_checks.DiagEntry]`` from ``diagnostics(now_s)``;
:func:`to_array` converts them (hardware_id = the node name, values as KeyValue strings;
floats with 6 significant digits, NaN/Inf spelled out). :class:`DiagnosticsPublisher`
attaches a publisher and a ~1 Hz *wall-clock* timer to a node: on each tick it calls
``check(now_s)`` (now from the node's clock, i.e. sim time under ``use_sim_time``, or from
``monitor_clock`` when given -- the estimator judges its inputs on the steady arrival
clock; that is where the processor's staleness check runs and may emit invalid outputs) and
publishes the array. The timer is on the steady clock so diagnostics keep coming when
/clock stops.

:class:`ScheduledClock` is that monitor clock for the nodes (and their staleness timers): the
steady clock, as far as the node has been seen to run.

A node whose process was not scheduled for a while (a busy machine; the demo's four nodes share
one process and one executor) finds, when it runs again, its staleness timer or its
diagnostics due and its inputs' messages still waiting in its queue: judged at that moment,
every input looks silent for the length of the stop ("propulsion input: silent 0.13 s (> 2 x
0.05 s)", a STALE not-valid estimate) although nothing was missing. The node tells the clock
when it runs (``seen()`` on every input, ``check()`` in every timer): a check that finds the
node not seen for more than ``late_after_s`` (half the shortest input period's staleness
time) judges on the steady clock minus the stop (beyond ``late_after_s``), and so do the
checks after it until max(``period_s``, 4 ``late_after_s``) has passed (``period_s``: the
staleness timer's; the other nodes of the process, stopped too, need a moment to publish what
is due, and one input in is not all of them). A check right after such a deferral is never deferred; with
only its timer running (a dead input) the stop is the timer's period less ``late_after_s``,
so an input that stops while the node runs is called stale that much later at most.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Iterable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.qos import QoSProfile, ReliabilityPolicy

from ..estimation.input_checks import DiagEntry
from . import conversions as cv
from .topics import DIAGNOSTICS

_LEVEL_BYTES = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR,
                3: DiagnosticStatus.STALE}


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.6g}"
    return str(v)


def to_status(entry: DiagEntry, hardware_id: str) -> DiagnosticStatus:
    st = DiagnosticStatus()
    st.level = _LEVEL_BYTES.get(int(entry.level), DiagnosticStatus.ERROR)
    st.name = f"{hardware_id}: {entry.name}"
    st.message = entry.message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in entry.values.items()]
    return st


def to_array(entries: Iterable[DiagEntry], hardware_id: str, t_s: float) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = cv.s_to_stamp(t_s)
    arr.status = [to_status(e, hardware_id) for e in entries]
    return arr


class DiagnosticsPublisher:
    """Publisher + ~1 Hz steady timer: ``check(now_s)`` then publish ``entries(now_s)``."""

    def __init__(self, node, entries: Callable[[float], list[DiagEntry]],
                 check: Callable[[float], None] | None = None, period_s: float = 1.0,
                 monitor_clock: Callable[[], float] | None = None):
        self.node = node
        self.entries = entries
        self.check = check
        self.monitor_clock = monitor_clock   # the clock check/entries judge inputs on
        self.hardware_id = node.get_name()
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                         QoSProfile(depth=10,
                                                    reliability=ReliabilityPolicy.RELIABLE))
        self.published = 0
        self.timer = node.create_timer(period_s, self.tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self) -> None:
        now = self.node.get_clock().now().nanoseconds * 1e-9
        mon = self.monitor_clock() if self.monitor_clock is not None else now
        try:
            if self.check is not None:
                self.check(mon)
            arr = to_array(self.entries(mon), self.hardware_id, now)
        except Exception as exc:  # diagnostics must never take the node down
            arr = to_array([DiagEntry("diagnostics", 2, f"diagnostics failed: {exc}")],
                           self.hardware_id, now)
        self.pub.publish(arr)
        self.published += 1


class ScheduledClock:
    """``seen()`` from the input callbacks, ``check()`` from the timers: the time to judge
    the inputs' silence at."""

    def __init__(self, period_s: float, late_after_s: float,
                 clock: Callable[[], float] = time.monotonic):
        self.period_s, self.late_after_s, self.clock = float(period_s), late_after_s, clock
        self._seen_s = -math.inf            # the node last ran (an input, a timer)
        self._stopped_s = 0.0               # a deferral: the clock minus the stop ...
        self._defer_until_s = -math.inf     # ... until then
        self._deferred = False              # the last check was deferred
        self.deferrals = 0

    def seen(self) -> None:
        """An input arrived: the node runs (a deferral goes on: one input in is not all)."""
        self._seen_s = self.clock()

    def check(self) -> float:
        t = self.clock()
        if t < self._defer_until_s:
            return t - self._stopped_s
        late = math.isfinite(self._seen_s) and t - self._seen_s > self.late_after_s
        if late and not self._deferred:
            self._deferred = True
            self.deferrals += 1
            self._stopped_s = t - self._seen_s - self.late_after_s
            self._defer_until_s = t + max(self.period_s, 4.0 * self.late_after_s)
            self._seen_s = t
            return t - self._stopped_s
        self._deferred = False
        self._seen_s = t
        return t
