"""The live dashboard's data model: messages in, one plain state object out (no ROS, no UI).

:class:`DashState` is what ``uav_prop dash`` shows. The ROS side (:mod:`.dash`) calls
:meth:`DashState.seen` for every message that arrives (counts, receive times -> rate and
staleness) and :meth:`DashState.on_message` with the decoded message (all of them for the
low-rate topics, the latest one per refresh for the high-rate ones); the renderer
(:mod:`.dash_render`) reads only this object, so both are unit-tested without a graph.
Receive times are wall-clock seconds (``time.time()``), message times are header stamps
(sim time in the demo). Unknown numbers are NaN.

Steadiness: one not-valid output (a rejected sample, a short staleness) or an estimate that
fell back from the plan to the present power does not make the screen jump. The last valid
estimate (the last plan-based one when the latest fell back to the present power), the last
valid plan forecast and the last valid PropulsionState are held for up to ``HOLD_S`` of data
time (header stamps) and shown with their age ("38 min (4 s ago)"); beyond that the latest
message is shown, marked not valid. :meth:`DashState.shown_estimate` & co. say what is shown.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from ..ros import topics as T

NAN = math.nan

# key -> (default topic in the root namespace, type); the order is the dashboard's input table
TOPICS = {key: (T.absolute(name), T.TYPES[name]) for key, name in (
    ("flight_condition", T.FLIGHT_CONDITION), ("battery", T.BATTERY),
    ("propulsion", T.PROPULSION_STATE), ("estimator_state", T.ESTIMATOR_STATE),
    ("endurance", T.ENDURANCE), ("forecast", T.PLAN_FORECAST),
    ("diagnostics", T.DIAGNOSTICS))}
# topics decoded on every message (low rate, or every message matters); RATE_ONLY: counted,
# never decoded (their values reach the screen through PropulsionState.flight)
DECODE_ALL = ("endurance", "diagnostics", "forecast")
RATE_ONLY = ("flight_condition",)

STATUS_NAMES = {0: "OK", 1: "INITIALIZING", 2: "DEGRADED", 3: "STALE", 4: "INVALID"}
DIAG_LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
HOLD_S = 10.0          # data-time seconds a not-valid gap is bridged by the last valid value
CLEARED_KEEP_S = 60.0  # wall seconds a diagnostic that returned to OK is said to have been bad


def _stamp_s(msg) -> float:
    st = msg.header.stamp
    return st.sec + 1e-9 * st.nanosec


@dataclass
class TopicStat:
    """Arrivals on one topic: count, receive times (wall s) -> rate and age."""
    topic: str
    count: int = 0
    first_rx_s: float = NAN
    last_rx_s: float = NAN
    recent: deque = field(default_factory=lambda: deque(maxlen=400))
    RATE_WINDOW_S = 5.0

    def seen(self, rx_s: float) -> None:
        self.count += 1
        if self.count == 1:
            self.first_rx_s = rx_s
        self.last_rx_s = rx_s
        self.recent.append(rx_s)

    def rate_hz(self, now_s: float) -> float:
        """Messages per wall second over the last ``RATE_WINDOW_S`` (0 when silent)."""
        if not self.count:
            return NAN
        t0 = now_s - self.RATE_WINDOW_S
        times = [t for t in self.recent if t >= t0]
        if len(times) < 2:
            return 0.0 if now_s - self.last_rx_s > self.RATE_WINDOW_S else NAN
        span = max(now_s - times[0], times[-1] - times[0])
        return (len(times) - 1) / span if span > 0 else NAN

    def age_s(self, now_s: float) -> float:
        return now_s - self.last_rx_s if self.count else NAN

    def stale_after_s(self) -> float:
        """Silent for longer than this = stale: 3 typical gaps, at least 2 s."""
        if len(self.recent) < 3:
            return 3.0
        r = list(self.recent)[-20:]
        gaps = sorted(b - a for a, b in zip(r, r[1:]))
        return max(2.0, 3.0 * gaps[len(gaps) // 2])

    def stale(self, now_s: float) -> bool:
        return not self.count or self.age_s(now_s) > self.stale_after_s()


class History:
    """(t, value) samples for a sparkline, at most ``max_points`` (halved when full)."""

    def __init__(self, max_points: int = 400):
        self.max_points = max_points
        self.points: list[tuple[float, float]] = []
        self.min_dt = 0.0

    def add(self, t: float, v: float) -> None:
        if not math.isfinite(t):
            return
        if self.points and t < self.points[-1][0]:      # time jumped back: a new run
            self.points, self.min_dt = [], 0.0
        if self.points and t - self.points[-1][0] < self.min_dt:
            return
        self.points.append((t, v))
        if len(self.points) > self.max_points:
            self.points = self.points[::2]
            span = self.points[-1][0] - self.points[0][0]
            self.min_dt = span / self.max_points

    def resample(self, n: int) -> list[float]:
        """``n`` values over the time span (the last sample of each bin; a bin without one
        holds the value before it)."""
        if not self.points or n <= 0:
            return []
        t0, t1 = self.points[0][0], self.points[-1][0]
        if t1 <= t0:
            return [self.points[-1][1]]
        out = [NAN] * n
        for t, v in self.points:
            out[min(int((t - t0) / (t1 - t0) * n), n - 1)] = v
        for k in range(1, n):            # a bin without a sample: the value held from before
            if math.isnan(out[k]):
                out[k] = out[k - 1]
        return out

    @property
    def span_s(self) -> float:
        return self.points[-1][0] - self.points[0][0] if self.points else 0.0


@dataclass
class Diag:
    name: str
    level: int
    message: str
    rx_s: float
    since_rx_s: float = NAN          # when it entered this level (wall)
    was_level: int = 0               # the last non-OK level it had, 0 = never
    was_rx_s: float = NAN            # when it last had it (wall)


@dataclass
class Shown:
    """What a panel shows: the message's values, its age behind the latest message of its
    topic (data time, 0 = the latest) and whether it is valid."""
    values: dict
    age_s: float = 0.0
    valid: bool = True

    @property
    def held(self) -> bool:
        return self.age_s > 0.0


class DashState:
    """Everything the dashboard shows; fed by :meth:`seen` and :meth:`on_message`."""

    def __init__(self, topics: dict[str, str] | None = None):
        names = {k: v[0] for k, v in TOPICS.items()}
        names.update(topics or {})
        self.stats = {k: TopicStat(names[k]) for k in TOPICS}
        self.endurance: dict = {}
        self.forecast: dict = {}
        self.power: dict = {"measured_w": NAN, "model_w": NAN, "estimator_w": NAN}
        self.voltage: dict = {"measured_v": NAN, "predicted_v": NAN, "innovation_v": NAN,
                              "nis": NAN, "current_source": "", "rejected": 0}
        self.efficiency: dict = {}
        self.last_valid_efficiency: dict = {}
        self.last_valid_endurance: dict = {}
        self.last_plan_endurance: dict = {}      # the last valid one not on the present power
        self.last_valid_forecast: dict = {}
        self.diagnostics: dict[str, Diag] = {}
        self.assumptions: dict[str, str] = {}      # the estimator's "assumptions" values
        self.soc_history = History()
        self.endurance_history = History()
        self.sim_time_s = NAN

    # ------------------------------------------------------------------ inputs
    def seen(self, key: str, rx_s: float) -> None:
        self.stats[key].seen(rx_s)

    def on_message(self, key: str, msg, rx_s: float) -> None:
        getattr(self, "_on_" + key)(msg, rx_s)

    def _on_endurance(self, m, rx_s: float) -> None:
        t = _stamp_s(m)
        self.sim_time_s = t
        self.endurance = {
            "t_s": t, "soc": m.soc, "soc_std": m.soc_std, "bound_sigma": m.bound_sigma,
            "endurance_s": m.endurance_s, "endurance_lower_s": m.endurance_lower_s,
            "endurance_upper_s": m.endurance_upper_s, "range_m": m.range_m,
            "range_lower_m": m.range_lower_m, "range_upper_m": m.range_upper_m,
            "speed_mps": m.speed_mps, "reserve_soc": m.reserve_soc, "valid": bool(m.valid),
            "status": int(m.status), "status_text": m.status_text, "limit": m.limit,
            "forecast": getattr(m, "forecast", ""), "power_w": m.power_draw_w, "rx_s": rx_s}
        self.power["estimator_w"] = m.power_draw_w
        if m.valid:
            self.last_valid_endurance = self.endurance
            if self.endurance["forecast"] != "present_power":
                self.last_plan_endurance = self.endurance
            self.soc_history.add(t, m.soc)
            # what the screen shows (the plan estimate held through a present-power fallback)
            self.endurance_history.add(t, self.shown_estimate().values["endurance_s"])

    def _on_forecast(self, m, rx_s: float) -> None:
        names = [n for n in m.get_fields_and_field_types() if n != "header"]
        self.forecast = {n: getattr(m, n) for n in names}
        self.forecast["t_s"] = _stamp_s(m)
        self.forecast["rx_s"] = rx_s
        if self.forecast.get("valid"):
            self.last_valid_forecast = self.forecast

    def _on_battery(self, m, rx_s: float) -> None:
        self.voltage["measured_v"] = m.voltage
        # sensor_msgs/BatteryState: current < 0 while discharging
        self.power["measured_w"] = m.voltage * -m.current

    def _on_propulsion(self, m, rx_s: float) -> None:
        """A PropulsionState (the latest of a refresh, and the last valid one before it when
        the latest is not valid: :meth:`.dash.DashSubscriber.flush`)."""
        e = {"propeller": m.propeller.efficiency, "motor": m.motor.efficiency,
             "esc": m.esc.efficiency, "overall": m.overall_efficiency, "rpm": m.propeller.rpm,
             "airspeed_mps": m.flight.airspeed_mps, "valid": bool(m.valid),
             "status": m.status, "model_w": m.predicted_battery_power_w,
             "t_s": _stamp_s(m), "rx_s": rx_s}
        if m.valid:
            if not self.last_valid_efficiency or \
                    e["t_s"] >= self.last_valid_efficiency["t_s"] or \
                    e["t_s"] < self.last_valid_efficiency["t_s"] - HOLD_S:   # a new run
                self.last_valid_efficiency = e
        if not self.efficiency or e["t_s"] >= self.efficiency["t_s"] or \
                e["t_s"] < self.efficiency["t_s"] - HOLD_S:
            self.efficiency = e
        shown = self.shown_propulsion()
        self.power["model_w"] = shown.values["model_w"] if shown.valid else NAN

    def _on_estimator_state(self, m, rx_s: float) -> None:
        self.voltage.update(measured_v=m.measured_voltage_v, predicted_v=m.predicted_voltage_v,
                            innovation_v=m.innovation_v, nis=m.nis,
                            current_source=m.current_source, rejected=int(m.rejected))

    def _on_diagnostics(self, m, rx_s: float) -> None:
        for st in m.status:
            level = st.level
            level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
            old = self.diagnostics.get(st.name)
            d = Diag(st.name, int(level), st.message, rx_s, rx_s)
            if old is not None:
                d.was_level, d.was_rx_s = old.was_level, old.was_rx_s
                if old.level == d.level:
                    d.since_rx_s = old.since_rx_s
                if old.level != 0:
                    d.was_level, d.was_rx_s = old.level, rx_s
            self.diagnostics[st.name] = d
            if st.name.endswith(": assumptions"):
                self.assumptions = {kv.key: kv.value for kv in st.values}

    # ------------------------------------------------------------------ derived
    @staticmethod
    def _held(latest: dict, valid: dict, better: dict | None = None) -> Shown:
        """The latest message, or the last valid one (``better``: a preferred valid one)
        while the latest is younger than it by at most HOLD_S of data time."""
        if not latest:
            return Shown({}, 0.0, False)
        for cand in (better, valid):
            age = latest["t_s"] - cand["t_s"] if cand else NAN
            if 0.0 <= age <= HOLD_S:
                return Shown(cand, age, True)
        return Shown(latest, 0.0, bool(latest.get("valid")))

    def shown_estimate(self) -> Shown:
        """The EnduranceEstimate on screen: the latest when it is valid and on the plan (or
        the learnt load); else the last plan-based valid one, else the last valid one, held
        up to HOLD_S; else the latest (not valid)."""
        e = self.endurance
        if e and e["valid"] and e["forecast"] != "present_power":
            return Shown(e, 0.0, True)
        plan = self.last_plan_endurance
        if plan and e and e["valid"] and plan["t_s"] < e["t_s"] - HOLD_S:
            plan = None                      # the plan basis ended long ago: present power
        return self._held(e, self.last_valid_endurance, plan)

    def shown_forecast(self) -> Shown:
        return self._held(self.forecast, self.last_valid_forecast)

    def shown_propulsion(self) -> Shown:
        return self._held(self.efficiency, self.last_valid_efficiency)

    def problems(self) -> list[Diag]:
        """The diagnostics not OK now, worst first."""
        return [d for d in self.worst_diagnostics(len(self.diagnostics)) if d.level != 0]

    def worst_diagnostics(self, n: int) -> list[Diag]:
        """The ``n`` most severe latest statuses (ERROR, STALE, WARN, OK; then by name, so
        the rows do not jump around between refreshes)."""
        rank = {2: 0, 3: 1, 1: 2, 0: 3}
        return sorted(self.diagnostics.values(),
                      key=lambda d: (rank.get(d.level, 0), d.name))[:n]
