"""Flight report data: a bag of the suite's topics -> plain arrays and an event list.

:func:`load` reads whatever the bag has of the estimator's outputs, its inputs, the simulator
truth and the navigation, and never requires more than ``/uav_prop/endurance``: a
battery-only bag has no PropulsionState, an imported real flight has no truth, a demo has no
position. Times are header stamps in seconds from the bag's first message; unknown = NaN,
and ``inf`` endurance (no load) is kept as it was published (the plots decide what to draw).

Events (:func:`events`) are the operator-relevant changes: estimate status/validity changes,
diagnostics level changes per status (WARN/ERROR/STALE, faults, model mismatch), voltage
samples rejected by the gate, PropulsionState turning invalid or saturated; :func:`collapse`
groups the repeats of one kind (same source, level and message without its numbers:
:func:`~..bags.validity.message_kind`) into one :class:`EventGroup` with its count, first and
last time. The estimates' valid share and the reasons of the others: ``validity``
(:class:`~..bags.validity.ValidityTally`, the same count as ``uav_prop offline``'s). What the run
assumed (the aircraft, the pack) is the bag's metadata (an offline run's) or the estimator's
last ``assumptions`` diagnostic (a live recording): ``custom_data``, ``assumptions``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..ros import topics as T
from ..bags.io import NS_PER_S, BagReader, deserialize, read_metadata
from ..bags.validity import ValidityTally, message_kind

ENDURANCE = T.absolute(T.ENDURANCE)
ESTIMATOR_STATE = T.absolute(T.ESTIMATOR_STATE)
PROPULSION = T.absolute(T.PROPULSION_STATE)
BATTERY = T.absolute(T.BATTERY)
TRUTH = T.absolute(T.BATTERY_TRUTH)
NAVIGATION = T.absolute(T.NAVIGATION)
FORECAST = T.absolute(T.PLAN_FORECAST)
DIAGNOSTICS = T.DIAGNOSTICS
STATUS = {0: "OK", 1: "INITIALIZING", 2: "DEGRADED", 3: "STALE", 4: "INVALID"}
LEVEL = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

# topic -> {column: function(msg)}; every topic also gets a "t" column (header stamp)
COLUMNS = {
    ENDURANCE: {"soc": lambda m: m.soc, "soc_std": lambda m: m.soc_std,
                "k": lambda m: m.bound_sigma, "endurance_s": lambda m: m.endurance_s,
                "endurance_lower_s": lambda m: m.endurance_lower_s,
                "endurance_upper_s": lambda m: m.endurance_upper_s,
                "range_m": lambda m: m.range_m,
                "range_lower_m": lambda m: m.range_lower_m,
                "range_upper_m": lambda m: m.range_upper_m,
                "speed_mps": lambda m: m.speed_mps,
                "plan_speed": lambda m: float(m.forecast == "plan"),
                "power_w": lambda m: m.power_draw_w,
                "reserve_soc": lambda m: m.reserve_soc, "valid": lambda m: float(m.valid),
                "status": lambda m: float(m.status)},
    ESTIMATOR_STATE: {"measured_v": lambda m: m.measured_voltage_v,
                      "predicted_v": lambda m: m.predicted_voltage_v,
                      "innovation_v": lambda m: m.innovation_v, "nis": lambda m: m.nis,
                      "current_a": lambda m: m.discharge_current_a,
                      "rejected": lambda m: float(m.rejected)},
    PROPULSION: {"power_w": lambda m: m.predicted_battery_power_w,
                 "propeller": lambda m: m.propeller.efficiency,
                 "motor": lambda m: m.motor.efficiency, "esc": lambda m: m.esc.efficiency,
                 "overall": lambda m: m.overall_efficiency,
                 "voltage_v": lambda m: m.esc.input_voltage_v,
                 "valid": lambda m: float(m.valid)},
    BATTERY: {"voltage_v": lambda m: m.voltage, "current_a": lambda m: -m.current,
              "power_w": lambda m: m.voltage * -m.current},
    TRUTH: {"soc": lambda m: m.percentage, "voltage_v": lambda m: m.voltage},
    NAVIGATION: {"lat": lambda m: m.latitude_deg, "lon": lambda m: m.longitude_deg,
                 "alt": lambda m: m.altitude_m, "home_lat": lambda m: m.home_latitude_deg,
                 "home_lon": lambda m: m.home_longitude_deg,
                 "landed": lambda m: float(m.landed_state)},
    FORECAST: {"pnr_s": lambda m: m.point_of_no_return_s,
               "pnr_lower_s": lambda m: m.point_of_no_return_lower_s,
               "pnr_upper_s": lambda m: m.point_of_no_return_upper_s,
               "landing_soc": lambda m: m.landing_soc,
               "landing_soc_lower": lambda m: m.landing_soc_lower,
               "landing_soc_upper": lambda m: m.landing_soc_upper,
               "valid": lambda m: float(m.valid)},
}


@dataclass
class Event:
    t_s: float
    source: str
    level: str          # OK / INFO / WARN / ERROR / STALE / DEGRADED / INVALID ...
    text: str


@dataclass
class EventGroup:
    """Every event of one kind (source, level, message without its numbers)."""
    source: str
    level: str
    text: str           # the first event's text, as published
    count: int
    first_s: float
    last_s: float


def collapse(events: list[Event]) -> list[EventGroup]:
    """One :class:`EventGroup` per kind, in the order of their first event."""
    groups: dict[tuple, EventGroup] = {}
    for e in sorted(events, key=lambda e: e.t_s):
        key = (e.source, e.level, message_kind(e.text))
        g = groups.get(key)
        if g is None:
            groups[key] = EventGroup(e.source, e.level, e.text, 1, e.t_s, e.t_s)
        else:
            g.count += 1
            g.last_s = e.t_s
    return list(groups.values())


@dataclass
class ReportData:
    bag: str
    duration_s: float
    counts: dict[str, int]
    types: dict[str, str]
    series: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    events: list[Event] = field(default_factory=list)
    assumptions: dict[str, str] = field(default_factory=dict)   # last estimator diagnostic
    custom_data: dict[str, str] = field(default_factory=dict)   # metadata.yaml's
    validity: ValidityTally = field(default_factory=ValidityTally)   # of the estimates
    coulomb: dict | None = None     # the coulomb-count reference SOC (metrics.coulomb_count)

    def has(self, topic: str) -> bool:
        s = self.series.get(topic)
        return bool(s) and len(s["t"]) > 0


def _stamp(msg, t0_s: float, log_s: float) -> float:
    h = getattr(msg, "header", None)
    if h is None:
        return log_s - t0_s
    t = h.stamp.sec + 1e-9 * h.stamp.nanosec
    return t - t0_s if t > 0 else log_s - t0_s


class _EventTracker:
    """Turns the message stream into :class:`Event` rows (changes only)."""

    def __init__(self):
        self.events: list[Event] = []
        self._status: tuple | None = None
        self._diag: dict[str, int] = {}
        self._rejected = 0.0
        self._gate: tuple[Event, int] | None = None     # the open "rejected" event, count
        self.prop_state: tuple | None = None
        self.assumptions: dict[str, str] = {}
        self.validity = ValidityTally()

    def endurance(self, t: float, m) -> None:
        self.validity.add(m.valid, m.soc, m.status_text, t)
        # the text without its numbers: "converging (SOC sigma 0.063)" is one state, not 20
        key = (int(m.status), bool(m.valid), message_kind(m.status_text))
        if key != self._status:
            self._status = key
            self.events.append(Event(t, "estimate", STATUS.get(key[0], str(key[0])),
                                     ("valid" if key[1] else "NOT valid")
                                     + (f": {m.status_text}" if m.status_text else "")))

    def diagnostics(self, t: float, m) -> None:
        for st in m.status:
            if st.name.endswith(": assumptions"):     # what the estimator ran on
                self.assumptions = {kv.key: kv.value for kv in st.values}
            lv = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
            first = st.name not in self._diag
            if self._diag.get(st.name) != lv and not (first and lv == 0):
                self.events.append(Event(t, st.name, LEVEL.get(lv, str(lv)), st.message))
            self._diag[st.name] = lv

    def estimator_state(self, t: float, m) -> None:
        if m.rejected > self._rejected:     # one event per burst (gaps < 10 s)
            n = int(m.rejected - self._rejected)
            if self._gate is not None and t - self._gate[0].t_s < 10.0:
                n += self._gate[1]
                ev = self._gate[0]
            else:
                ev = Event(t, "ekf gate", "WARN", "")
                self.events.append(ev)
            ev.text = f"{n} voltage sample(s) rejected by the innovation gate"
            self._gate = (ev, n)
        self._rejected = m.rejected

    def propulsion(self, t: float, m) -> None:
        key = (bool(m.valid), bool(m.propeller.saturated))
        if key != self.prop_state:
            if self.prop_state is not None or key != (True, False):
                text = ("valid" if key[0] else f"NOT valid: {m.status}") + \
                    (", propeller saturated" if key[1] else "")
                self.events.append(Event(t, "propulsion", "OK" if key == (True, False)
                                         else "WARN", text))
            self.prop_state = key


def load(bag: str | Path, t0_s: float | None = None) -> ReportData:
    """Read the report's series and events from ``bag`` (see module docstring).

    ``t0_s``: the time origin [s] (default: the bag's first message; 0.0: the stamps as
    published)."""
    with BagReader(bag) as r:
        r.require({ENDURANCE: "uav_prop_msgs/msg/EnduranceEstimate"})
        info = r.info
        t0 = info.start_ns / NS_PER_S if t0_s is None else t0_s
        data = ReportData(str(bag), info.duration_s,
                          {t: i.count for t, i in info.topics.items()},
                          {t: i.msgtype for t, i in info.topics.items()})
        cols = {t: {"t": [], **{c: [] for c in spec}} for t, spec in COLUMNS.items()
                if t in info.topics}
        ev = _EventTracker()
        want = list(cols) + ([DIAGNOSTICS] if DIAGNOSTICS in info.topics else [])
        # every message: decimating the 20 Hz topics saved no time (reading the MCAP dominates)
        for m in r.messages(want):
            msg = deserialize(m.data, m.msgtype)
            t = _stamp(msg, t0, m.log_time_ns / NS_PER_S)
            if m.topic == DIAGNOSTICS:
                ev.diagnostics(t, msg)
                continue
            c = cols[m.topic]
            c["t"].append(t)
            for name, fn in COLUMNS[m.topic].items():
                c[name].append(fn(msg))
            if m.topic == ENDURANCE:
                ev.endurance(t, msg)
            elif m.topic == ESTIMATOR_STATE:
                ev.estimator_state(t, msg)
            elif m.topic == PROPULSION:
                ev.propulsion(t, msg)
    data.series = {}
    for topic, c in cols.items():      # in stamp order (a late or resent message: no zigzag)
        order = np.argsort(np.asarray(c["t"], dtype=float), kind="stable")
        data.series[topic] = {k: np.asarray(v, dtype=float)[order] for k, v in c.items()}
    data.events = sorted(ev.events, key=lambda e: e.t_s)
    data.assumptions = ev.assumptions
    data.validity = ev.validity
    data.custom_data = {str(k): str(v) for k, v in
                        (read_metadata(bag).get("custom_data") or {}).items()}
    return data

