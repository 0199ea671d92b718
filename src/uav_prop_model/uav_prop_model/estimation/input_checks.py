"""Input hardening, ROS-free: stamp order, staleness/rates, sensor sentinels, plausibility.

Used by the processors (``estimation/estimator.py``, ``estimation/propulsion_processor.py``);
nothing here knows about messages, only floats and seconds, so it is unit-tested and fuzzed
without rclpy.

* :class:`StampMonitor` classifies each input stamp against the previous one:
  ``new`` | ``duplicate`` (same stamp) | ``out_of_order`` (older by less than
  ``loop_jump_s``: dropped) | ``time_jump_back`` (older by ``loop_jump_s`` or more: a looping
  bag or a restarted clock; the caller resets its state and says so) | ``time_jump_forward``
  (a gap larger than ``max_gap_s``: accepted, counted and reported).
* :class:`InputMonitor` = one input's expected period, arrival times (a rate estimate from a
  sliding window) and the staleness rule: silent for more than ``stale_factor`` (2) x the
  expected period -> stale.
* :func:`check_battery` -- sensor_msgs/BatteryState values in the model sign convention:
  NaN/Inf, PX4/MAVROS "not measured" sentinels (voltage 0, ROS current exactly -1 A or
  |I| absurd) and per-cell voltage plausibility.
* :func:`check_flight` -- airspeed/climb rate/altitude plausibility incl. altitude jumps
  (implied vertical speed beyond ``max_vertical_speed_mps`` between two samples).
"""
from __future__ import annotations

import bisect
import collections
import math
import re
from dataclasses import dataclass, field

__all__ = ["StampMonitor", "InputMonitor", "BatteryCheck", "check_battery", "FlightCheck",
           "check_flight", "FlightGate", "DiagEntry", "finite", "Limits", "NEW", "DUPLICATE",
           "OUT_OF_ORDER", "JUMP_BACK", "JUMP_FORWARD", "LEVEL_OK", "LEVEL_WARN", "LEVEL_ERROR",
           "LEVEL_STALE", "IRREGULAR_STAMP_WARN_S"]

NAN = math.nan

NEW = "new"
DUPLICATE = "duplicate"
OUT_OF_ORDER = "out_of_order"
JUMP_BACK = "time_jump_back"
JUMP_FORWARD = "time_jump_forward"

MAX_REASONS = 32                      # distinct rejection kinds counted per input
IRREGULAR_STAMP_WARN_S = 10.0         # [s of stamps] a dropped stamp warns this long, not a flight
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf", re.IGNORECASE)

# diagnostic levels (same numbers as diagnostic_msgs/DiagnosticStatus, no ROS import here)
LEVEL_OK, LEVEL_WARN, LEVEL_ERROR, LEVEL_STALE = 0, 1, 2, 3


def finite(*vals) -> bool:
    """True if every value is a finite int/float (bools excluded)."""
    for v in vals:   # (a plain loop: this runs several times per message)
        if v.__class__ is float:
            if not _isfinite(v):
                return False
        elif not (isinstance(v, (int, float)) and not isinstance(v, bool) and _isfinite(v)):
            return False
    return True


_isfinite = math.isfinite


# ----------------------------------------------------------------------------- stamps
class StampMonitor:
    """Order of input stamps: duplicates, out-of-order, jumps back (bag loop) and gaps;
    ``irregular_s``: the reference stamp at the last duplicate or out-of-order one."""

    def __init__(self, loop_jump_s: float = 1.0, max_gap_s: float = 10.0):
        self.loop_jump_s = float(loop_jump_s)
        self.max_gap_s = float(max_gap_s)
        self.last_s: float | None = None
        self.irregular_s: float | None = None
        self.counts = collections.Counter()

    def classify(self, t_s: float) -> str:
        """Classify ``t_s`` and (for new/jump) make it the reference stamp."""
        if not finite(t_s):
            self.counts[OUT_OF_ORDER] += 1
            self.irregular_s = self.last_s
            return OUT_OF_ORDER
        last = self.last_s
        if last is None:
            kind = NEW
        elif t_s == last:
            kind = DUPLICATE
        elif t_s < last:
            kind = JUMP_BACK if last - t_s >= self.loop_jump_s else OUT_OF_ORDER
        elif t_s - last > self.max_gap_s:
            kind = JUMP_FORWARD
        else:
            kind = NEW
        self.counts[kind] += 1
        if kind in (NEW, JUMP_BACK, JUMP_FORWARD):
            self.last_s = float(t_s)
        else:
            self.irregular_s = last
        return kind

    def reset(self) -> None:
        self.last_s = self.irregular_s = None


# ----------------------------------------------------------------------------- rates
MIN_ARRIVALS_FOR_RATE = 5   # arrivals before the observed period of an input counts
MAX_DELIVERY_JITTER_S = 2.0  # [s] most delivery lateness the staleness rule tolerates (a
#                              link that batches more than this is reported stale)


@dataclass
class InputMonitor:
    """One input: expected period, arrivals, rejected samples and staleness.

    Stale = silent for more than ``stale_factor`` x the larger of the configured expected
    period and the *observed* one (median inter-arrival time of the recent window, from
    ``MIN_ARRIVALS_FOR_RATE`` arrivals on) + the observed delivery jitter: a 1 Hz sensor is
    not stale between its samples with the 10 Hz default, and no period parameter needs
    touching for inputs at 1-50 Hz.

    Delivery jitter (:meth:`stamped`): for successive samples with increasing stamps, how much
    longer the arrival gap was than the stamp gap (a sample that waited), the largest over the
    recent window, at most ``MAX_DELIVERY_JITTER_S``. Samples stamped at 10 Hz but delivered
    once a second in bursts have 0.9 s of it, so the input is not stale between the bursts
    (it was: "silent 0.30 s" while its data was complete); a real silence has a stamp gap as
    long as its arrival gap and adds nothing.
    """

    name: str
    expected_period_s: float
    stale_factor: float = 2.0
    window: int = 50
    last_arrival_s: float = -math.inf
    last_valid_s: float = -math.inf
    received: int = 0
    accepted: int = 0
    rejected: int = 0
    last_reason: str = ""
    reasons: collections.Counter = field(default_factory=collections.Counter)
    _arrivals: collections.deque = field(default_factory=collections.deque)
    _intervals_sorted: list = field(default_factory=list)   # the window's gaps, ascending
    _observed_period_s: float = NAN
    _last_stamped: tuple = (NAN, NAN)         # (stamp, arrival) of the last new stamp
    _lateness: collections.deque = field(default_factory=collections.deque)

    @property
    def observed_period_s(self) -> float:
        """Median time between the recent arrivals [s] (NaN before MIN_ARRIVALS_FOR_RATE);
        computed on arrival (:meth:`arrived`), not on every staleness check."""
        return self._observed_period_s

    @property
    def period_s(self) -> float:
        """The period staleness is judged against: max(expected, observed) [s]."""
        obs = self.observed_period_s
        return max(self.expected_period_s, obs) if finite(obs) else self.expected_period_s

    @property
    def jitter_s(self) -> float:
        """Delivery jitter [s]: the largest lateness of the recent window (see the class)."""
        return min(max(self._lateness, default=0.0), MAX_DELIVERY_JITTER_S)

    @property
    def stale_after_s(self) -> float:
        return self.stale_factor * self.period_s + self.jitter_s

    def stamped(self, stamp_s: float, arrival_s: float) -> None:
        """A sample with a new (increasing) header stamp arrived at ``arrival_s``: its
        lateness against the previous one (arrival gap - stamp gap, >= 0) enters the window."""
        if not finite(stamp_s, arrival_s):
            return
        s0, a0 = self._last_stamped
        if finite(s0, a0) and stamp_s > s0 and arrival_s >= a0:
            self._lateness.append(max(0.0, (arrival_s - a0) - (stamp_s - s0)))
            if len(self._lateness) > self.window:
                self._lateness.popleft()
        self._last_stamped = (float(stamp_s), float(arrival_s))

    def arrived(self, t_s: float) -> None:
        """A message arrived at (receive or stamp) time ``t_s``."""
        self.received += 1
        if finite(t_s):
            a, gaps = self._arrivals, self._intervals_sorted
            t_s = float(t_s)
            if a and t_s < a[-1]:
                a.clear()                       # time went back: restart the rate window
                gaps.clear()
            if a:
                bisect.insort(gaps, t_s - a[-1])
            a.append(t_s)
            while len(a) > self.window:
                old = a.popleft()               # its gap to the next arrival leaves the window
                del gaps[bisect.bisect_left(gaps, a[0] - old)]
            self.last_arrival_s = t_s
            # median gap of the window (kept sorted incrementally: this runs at sensor rate)
            self._observed_period_s = gaps[len(gaps) // 2] \
                if len(a) >= MIN_ARRIVALS_FOR_RATE else NAN

    def accept(self, t_s: float) -> None:
        self.accepted += 1
        if finite(t_s):
            self.last_valid_s = float(t_s)

    def reject(self, reason: str) -> None:
        """Count a rejection under its kind: the reason up to ':' with the numbers masked
        (bounded memory: the measured values do not make new keys), at most MAX_REASONS
        kinds, then 'other'."""
        self.rejected += 1
        self.last_reason = reason
        key = _NUMBER.sub("#", reason.split(":")[0])[:60]
        if key not in self.reasons and len(self.reasons) >= MAX_REASONS:
            key = "other"
        self.reasons[key] += 1

    def rate_hz(self) -> float:
        """Mean arrival rate over the window (NaN with fewer than 2 arrivals)."""
        a = self._arrivals
        if len(a) < 2 or a[-1] <= a[0]:
            return NAN
        return (len(a) - 1) / (a[-1] - a[0])

    def silence_s(self, now_s: float) -> float:
        """Time since the last *valid* sample (inf if none yet)."""
        return now_s - self.last_valid_s

    def is_stale(self, now_s: float) -> bool:
        """Silent (no valid sample) for more than stale_factor x the expected period."""
        return self.silence_s(now_s) > self.stale_after_s

    def restart(self) -> None:
        """Forget times (after a time jump back); counters are kept."""
        self.last_arrival_s = self.last_valid_s = -math.inf
        self._arrivals.clear()
        self._intervals_sorted.clear()
        self._observed_period_s = NAN
        self._lateness.clear()
        self._last_stamped = (NAN, NAN)

    def summary(self, now_s: float) -> dict:
        rate = self.rate_hz()
        return {
            f"{self.name}.rate_hz": rate,
            f"{self.name}.expected_hz": 1.0 / self.expected_period_s,
            f"{self.name}.silence_s": self.silence_s(now_s),
            f"{self.name}.stale": self.is_stale(now_s),
            f"{self.name}.delivery_jitter_s": self.jitter_s,
            f"{self.name}.received": self.received,
            f"{self.name}.accepted": self.accepted,
            f"{self.name}.rejected": self.rejected,
            f"{self.name}.last_reject_reason": self.last_reason,
        }


# ----------------------------------------------------------------------------- battery
@dataclass(frozen=True)
class Limits:
    """Plausibility limits of the battery sensor (per cell where it says so)."""

    cells_series: int = 3
    min_cell_voltage_v: float = 2.0      # below: sensor fault / dropout (a pack under load
    max_cell_voltage_v: float = 4.5      # never reads 0); above: not a LiPo cell
    max_abs_current_a: float = 200.0     # beyond: sensor fault (not a physical load)
    ros_current_sentinel_a: float = -1.0  # PX4/MAVROS "current not measured"


@dataclass(frozen=True)
class BatteryCheck:
    """A battery sample after the checks (model sign: current positive discharging)."""

    voltage_v: float
    discharge_current_a: float   # NaN if not measured or rejected
    voltage_reason: str = ""     # non-empty: voltage unusable
    current_reason: str = ""     # non-empty: current unusable (not necessarily an error)

    @property
    def voltage_ok(self) -> bool:
        return not self.voltage_reason

    @property
    def current_ok(self) -> bool:
        return not self.current_reason


def check_battery(voltage_v: float, ros_current_a: float, limits: Limits = Limits()
                  ) -> BatteryCheck:
    """Validate a BatteryState's voltage and current (ROS sign: negative discharging).

    Voltage: finite and within cells x [min_cell, max_cell] (0 V = PX4 "no reading").
    Current: NaN = not measured (normal); exactly ``ros_current_sentinel_a`` (-1 A, PX4's
    "unknown" as MAVROS forwards it) = not measured; Inf or |I| > max_abs_current_a = fault.
    """
    v = float(voltage_v) if isinstance(voltage_v, (int, float)) else NAN
    i_ros = float(ros_current_a) if isinstance(ros_current_a, (int, float)) else NAN
    lo = limits.cells_series * limits.min_cell_voltage_v
    hi = limits.cells_series * limits.max_cell_voltage_v
    v_reason = ""
    if not math.isfinite(v):
        v_reason = f"voltage {v!r} V not finite"
    elif v == 0.0:
        v_reason = "voltage 0 V (sensor 'no reading' sentinel)"
    elif not lo <= v <= hi:
        v_reason = f"voltage {v:g} V outside plausible [{lo:g}, {hi:g}] V " \
                   f"({limits.cells_series} cells)"
    i_reason = ""
    i = NAN
    if math.isnan(i_ros):
        i_reason = "current not measured (NaN)"
    elif not math.isfinite(i_ros):
        i_reason = f"current {i_ros!r} A not finite"
    elif i_ros == limits.ros_current_sentinel_a:
        i_reason = f"current {i_ros:g} A ('not measured' sentinel)"
    elif abs(i_ros) > limits.max_abs_current_a:
        i_reason = f"current {i_ros:g} A beyond +/-{limits.max_abs_current_a:g} A"
    else:
        i = -i_ros
    return BatteryCheck(v, i, v_reason, i_reason)


# ----------------------------------------------------------------------------- flight
@dataclass(frozen=True)
class FlightCheck:
    ok: bool
    reason: str = ""


def check_flight(airspeed_mps: float, climb_rate_mps: float, altitude_m: float, t_s: float,
                 prev: tuple[float, float] | None, *, min_airspeed_mps: float = 3.0,
                 max_airspeed_mps: float = 60.0, max_climb_rate_mps: float = 30.0,
                 min_altitude_m: float = -500.0, max_altitude_m: float = 11000.0,
                 max_vertical_speed_mps: float = 50.0, altitude_jump_slack_m: float = 5.0
                 ) -> FlightCheck:
    """Plausibility of one flight-condition sample.

    ``prev`` = (t_s, altitude_m) of the previous *accepted* sample (None: no jump check);
    an altitude change larger than ``max_vertical_speed_mps`` x dt + slack is a jump
    (baro glitch, GPS/baro switch-over) and the sample is rejected.
    """
    v, c, h = airspeed_mps, climb_rate_mps, altitude_m
    if not finite(v, c, h):
        return FlightCheck(False, "non-finite airspeed/climb rate/altitude")
    if not min_airspeed_mps <= v <= max_airspeed_mps:
        return FlightCheck(False, f"airspeed {v:g} m/s outside plausible "
                                  f"[{min_airspeed_mps:g}, {max_airspeed_mps:g}] m/s")
    if abs(c) > max_climb_rate_mps:
        return FlightCheck(False, f"|climb rate| {abs(c):g} m/s beyond "
                                  f"{max_climb_rate_mps:g} m/s")
    if not min_altitude_m <= h <= max_altitude_m:
        return FlightCheck(False, f"altitude {h:g} m outside [{min_altitude_m:g}, "
                                  f"{max_altitude_m:g}] m")
    if prev is not None and finite(t_s, *prev) and t_s > prev[0]:
        dt = t_s - prev[0]
        dh = abs(h - prev[1])
        if dh > max_vertical_speed_mps * dt + altitude_jump_slack_m:
            return FlightCheck(False, f"altitude jump {dh:.1f} m in {dt:.2f} s "
                                      f"(> {max_vertical_speed_mps:g} m/s)")
    return FlightCheck(True)


class FlightGate:
    """:func:`check_flight` with memory: the previous accepted sample for the altitude-jump
    test, re-anchored after ``reanchor_after`` consecutive jump rejections (a real step of
    the altitude source, e.g. a baro/GPS switch-over, must not lock the input out)."""

    def __init__(self, reanchor_after: int = 5, **limits):
        self.limits = limits
        self.reanchor_after = int(reanchor_after)
        self.prev: tuple[float, float] | None = None
        self._jumps = 0

    def check(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
              t_s: float) -> FlightCheck:
        res = check_flight(airspeed_mps, climb_rate_mps, altitude_m, t_s, self.prev,
                           **self.limits)
        if not res.ok and res.reason.startswith("altitude jump"):
            self._jumps += 1
            if self._jumps < self.reanchor_after:
                return res
            res = FlightCheck(True, f"altitude re-anchored after {self._jumps} jumps")
        if res.ok:
            self._jumps = 0
            self.prev = (float(t_s), float(altitude_m))
        return res

    def reset(self) -> None:
        self.prev = None
        self._jumps = 0


# ----------------------------------------------------------------------------- diagnostics
@dataclass
class DiagEntry:
    """One diagnostic status, ROS-free (``ros/diagnostics.py`` turns it into a message).

    level: LEVEL_OK | LEVEL_WARN | LEVEL_ERROR | LEVEL_STALE; values: key -> number/str/bool.
    """

    name: str
    level: int
    message: str
    values: dict = field(default_factory=dict)
