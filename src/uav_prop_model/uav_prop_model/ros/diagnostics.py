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
"""
from __future__ import annotations

import math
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
