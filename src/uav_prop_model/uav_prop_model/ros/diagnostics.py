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
one process and one executor) finds, when it runs again, its staleness timer due and its
inputs' messages still waiting in its queue: judged at that moment, every input looks silent
for the length of the stall ("propulsion input: silent 0.19 s (> 2 x 0.05 s)", a STALE
not-valid estimate) although nothing was missing. :class:`ScheduledClock` is ticked by the
node's periodic staleness timer; while that timer runs late (by more than ``late_factor``
periods: the node itself was starved) and until its next run -- by then the queued messages
are in -- the staleness checks and the diagnostics judge at the last moment the node was known
to run on time, plus one period. An input that stops while the node runs is judged as before;
a stall delays the verdict by one timer period, a node late run after run (slow, not stopped)
is judged on the steady clock.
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
    """``tick()`` from the node's periodic timer; ``now()`` for the other checks."""

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic,
                 late_factor: float = 1.5):
        self.period_s = float(period_s)
        self.clock = clock
        self.late_factor = late_factor
        self._last_tick_s = -math.inf       # the timer's last run
        self._on_time_s = -math.inf         # its last run on time
        self._late = False                  # the last run was late (the node was starved)
        self.late_ticks = 0

    def _overdue(self, t: float) -> bool:
        return math.isfinite(self._last_tick_s) and \
            t - self._last_tick_s > self.late_factor * self.period_s

    def tick(self) -> float:
        """The timer ran: the time its checks judge at."""
        t = self.clock()
        # only the first late run after on-time ones defers: a timer late run after run is a
        # node that runs slowly, not one that was stopped, and is judged on the steady clock
        self._late = self._overdue(t) and not self._late
        if self._late:
            self.late_ticks += 1
        else:
            self._on_time_s = t
        self._last_tick_s = t
        return self.now()

    def now(self) -> float:
        """The steady clock, or -- while the node is starved or has just been -- the last
        moment it ran on time plus one period."""
        t = self.clock()
        if (self._late or self._overdue(t)) and math.isfinite(self._on_time_s):
            return min(t, self._on_time_s + self.period_s)
        return t
