"""The dashboard stays steady through what a healthy run on a busy machine produces (no graph):
a short not-valid gap (a staleness-forced output, a rejected sample), an estimate that fell back
from the plan to the present power, an invalid plan forecast, an invalid PropulsionState as
the latest of a refresh. Message sequences shaped like the ones recorded from `uav_prop demo
--speed 10` with the process stalled for 0.2-0.4 s now and then (endurance 2 Hz, forecast
1 Hz, stamps in sim time): the displayed status does not flip, the endurance does not jump to
the present power's value, held values say how old they are, invalid ones are marked; the
diagnostics are a list of their own under the topic table, worst first, messages in full.
"""
from __future__ import annotations

import math
import re

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from uav_prop_msgs.msg import EnduranceEstimate, PlanForecast, PropulsionState

from uav_prop_model.bags.io import serialize
from uav_prop_model.cli.dash import DashSubscriber, _names
from uav_prop_model.cli.dash_render import render_text
from uav_prop_model.cli.dash_state import DashState

WALL0 = 1_800_000_000.0
SPEED = 10.0                     # sim s per wall s, as in `make demo SPEED=10`
PLAN_S, PRESENT_S = 38 * 60.0, 71 * 60.0
STALE_TEXT = "battery input silent for 0.29 s (> 2 x 0.1 s); battery input stale"


def stamp(m, t: float):
    m.header.stamp.sec, m.header.stamp.nanosec = int(t), int(round((t % 1) * 1e9))
    return m


def estimate(t: float, *, valid=True, basis="plan", status=0, text="ok") -> EnduranceEstimate:
    e = stamp(EnduranceEstimate(), t)
    end = PLAN_S - t if basis == "plan" else PRESENT_S
    e.soc, e.soc_std, e.bound_sigma = 0.9 - t / 3000, 0.01, 1.64
    e.endurance_s, e.endurance_lower_s, e.endurance_upper_s = end, 0.9 * end, 1.1 * end
    e.range_m, e.range_lower_m, e.range_upper_m = 14.0 * end, 12.0 * end, 16.0 * end
    e.valid, e.status, e.status_text, e.forecast = valid, status, text, basis
    e.limit, e.reserve_soc, e.power_draw_w = "reserve_soc", 0.2, 73.0
    return e


def forecast(t: float, valid=True) -> PlanForecast:
    f = stamp(PlanForecast(), t)
    f.valid = valid
    if valid:
        f.plan_name, f.active_leg, f.plan_remaining_s = "docile", 3, 600.0 - t
        f.landing_soc, f.landing_soc_lower, f.landing_soc_upper = 0.73, 0.71, 0.76
        f.time_to_reserve_s = PLAN_S - t
        f.time_to_reserve_lower_s, f.time_to_reserve_upper_s = 0.9 * (PLAN_S - t), math.inf
    else:
        f.status_text, f.active_leg = "battery estimate not valid", -1
        for k in ("landing_soc", "landing_soc_lower", "landing_soc_upper", "time_to_reserve_s",
                  "time_to_reserve_lower_s", "time_to_reserve_upper_s", "plan_remaining_s"):
            setattr(f, k, math.nan)
    for k in ("point_of_no_return_s", "point_of_no_return_lower_s", "point_of_no_return_upper_s",
              "home_distance_m", "return_time_s", "return_airspeed_mps"):
        setattr(f, k, math.nan)
    f.best_endurance_airspeed_mps, f.best_endurance_s = 10.9, 2700.0
    f.best_range_airspeed_mps, f.best_range_m = 14.0, 33600.0
    return f


def propulsion(t: float, valid=True) -> PropulsionState:
    p = stamp(PropulsionState(), t)
    p.valid = valid
    p.status = "ok" if valid else "invalid: propeller saturated"
    eff = 1.0 if valid else math.nan
    p.propeller.efficiency, p.motor.efficiency = 0.702 * eff, 0.810 * eff
    p.esc.efficiency, p.overall_efficiency = 0.827 * eff, 0.470 * eff
    p.propeller.rpm, p.flight.airspeed_mps = 5103.0 * eff, 14.0
    p.predicted_battery_power_w = 73.0 * eff
    return p


def diagnostics(level=b"\x00") -> DiagnosticArray:
    d = DiagnosticArray()
    d.status = [DiagnosticStatus(name=f"estimator_node: {n}", level=level if n == "time"
                                 else b"\x00", message=m)
                for n, m in (("battery input", "100.0 Hz"), ("propulsion input", "200.0 Hz"),
                             ("ekf", "SOC 0.786 +/- 0.016"), ("time", "0 resets"),
                             ("model", "model trusted (RMS error 0.05 x its stated sigma)"))]
    return d


def wall(t: float) -> float:
    return WALL0 + t / SPEED


def feed(s: DashState, key: str, msg, t: float) -> None:
    s.seen(key, wall(t))
    s.on_message(key, msg, wall(t))


def header_status(frame: str) -> str:
    """The status word(s) after the clock on the first line ('OK', 'STALE, not valid')."""
    first = frame.splitlines()[0]
    m = re.search(r"\d\d:\d\d:\d\d  ([A-Z]+(?:, not valid)?)", first)
    return m.group(1) if m else first


def shown_endurance_min(frame: str) -> float:
    return float(re.search(r"endur\.\s+([\d.]+) min \[", frame).group(1))


def busy_healthy_run(s: DashState, t0: float, t1: float, gaps=(82.3, 91.1, 113.9, 155.4)):
    """Endurance every 0.5 s (plan basis); at each of ``gaps`` a STALE not-valid output on
    the present power (the estimator's staleness timer after a stall), then one valid
    present-power output (the plan forecast catching up); a forecast every 1 s (the one after
    a gap not valid: "battery estimate not valid"), diagnostics every 10 s. Yields (sim
    time, the basis of the latest endurance: plan | stale | present) after each one."""
    events = [(round(t0 + 0.5 * k, 6), False) for k in range(int((t1 - t0) / 0.5) + 1)]
    events = sorted(events + [(g, True) for g in gaps if t0 <= g <= t1])
    after_gap = False
    for t, stale in events:
        after_prev = after_gap
        if stale:
            feed(s, "endurance", estimate(t, valid=False, basis="present_power", status=3,
                                          text=STALE_TEXT), t)
        else:
            feed(s, "endurance", estimate(t, basis="present_power" if after_gap else "plan"),
                 t)
        after_gap = stale
        if not stale and t == int(t):
            feed(s, "forecast", forecast(t, valid=not any(0 <= t - g < 1 for g in gaps)), t)
        if not stale and t % 10.0 == 0.0:
            feed(s, "diagnostics", diagnostics(), t)
        yield t, "stale" if stale else "present" if after_prev else "plan"


def test_short_invalid_gaps_do_not_flip_the_status_nor_the_endurance():
    s = DashState()
    frames = []
    for t, basis in busy_healthy_run(s, 60.0, 170.0):
        frames.append((basis, render_text(s, wall(t))))
    statuses = {header_status(f) for _, f in frames}
    assert statuses == {"OK"}, statuses
    shown = [shown_endurance_min(f) for _, f in frames]
    assert max(shown) < 40.0, "the present power's 71 min reached the screen"
    held = [f for basis, f in frames if basis != "plan"]
    assert len(held) == 2 * 4
    assert held and all(re.search(r"held \d", f.splitlines()[0]) for f in held), held[0]
    assert all("ago)" in f for f in held)                     # the age of what is shown
    assert all("NOT VALID" not in f for _, f in frames)
    # the forecast panel keeps the plan through its invalid forecasts: never "leg -1"
    assert all("docile · leg 3" in f and "leg -1" not in f for _, f in frames)
    for _, f in frames:
        lines = f.rstrip("\n").splitlines()
        assert len(lines) <= 24 and max(map(len, lines)) <= 80, f


def test_a_long_invalid_run_is_shown_as_it_is_and_marked():
    s = DashState()
    for _ in busy_healthy_run(s, 60.0, 80.0, gaps=()):
        pass
    t = 80.0
    while t < 80.0 + 15.0:                          # 15 s of sim time not valid (> hold)
        t += 0.5
        feed(s, "endurance", estimate(t, valid=False, basis="present_power", status=3,
                                      text=STALE_TEXT), t)
        if abs(t - round(t)) < 1e-6:
            feed(s, "forecast", forecast(t, valid=False), t)
    frame = render_text(s, wall(t))
    assert header_status(frame) == "STALE, not valid", frame
    assert "battery: NOT VALID" in frame and "plan forecast: NOT VALID" in frame
    assert f"{PRESENT_S / 60:.1f} min" in frame          # the latest, not a held one
    assert "battery estimate not val" in frame and "leg -1" not in frame


def test_the_last_valid_propulsion_state_is_shown_with_its_age():
    s = DashState()
    for k in range(40):
        t = 100.0 + 0.05 * k
        feed(s, "propulsion", propulsion(t, valid=k not in (17, 39)), t)   # 38 of 40 valid
    frame = render_text(s, wall(t))
    assert "prop 70.2  motor 81.0  ESC 82.7  overall 47.0" in frame, frame
    assert "(0.05 s ago)" in frame                       # it is the one before the latest
    assert "73 model" in frame                           # the model power, not "—"


def test_the_subscriber_decodes_the_last_valid_propulsion_state_behind_an_invalid_one():
    class Node:                                          # no ROS graph: only the callbacks
        def create_subscription(self, *args, **kwargs):
            return None
    s = DashState()
    sub = DashSubscriber(Node(), s, _names({}))
    for k in range(10):                                  # one refresh: 9 valid, then 1 not
        sub._on_raw("propulsion", serialize(propulsion(200.0 + 0.05 * k, valid=k < 9)))
    sub.flush()
    frame = render_text(s)
    assert "prop 70.2  motor 81.0" in frame and "73 model" in frame, frame


def test_diagnostics_have_their_own_list_worst_first_with_full_messages():
    s = DashState()
    for _ in busy_healthy_run(s, 60.0, 70.0, gaps=()):
        pass
    long = ("stamps differ from the node clock by +3600.0 s (bag without --clock, "
            "use_sim_time without /clock, or unsynchronised clocks); staleness is judged "
            "on arrival; 0 resets")
    d = diagnostics()
    d.status[3].level, d.status[3].message = b"\x01", long
    d.status.append(DiagnosticStatus(name="propulsion_node: flight condition input",
                                     level=b"\x03", message="silent 1.82 s"))
    d.status.append(DiagnosticStatus(name="estimator_node: faults", level=b"\x02",
                                     message="current sensor stuck at 0.0 A for 12 s"))
    feed(s, "diagnostics", d, 70.0)
    frame = render_text(s, wall(71.0))
    lines = frame.rstrip("\n").splitlines()
    assert len(lines) <= 24 and max(map(len, lines)) <= 80, frame
    rule = next(i for i, x in enumerate(lines) if x.startswith("── diagnostics"))
    topic_rows = [i for i, x in enumerate(lines) if x.startswith("flight_condition")]
    assert topic_rows and topic_rows[0] < rule, frame          # the table, then the list
    # no topic row carries a diagnostic, no diagnostic row a topic's rate
    assert not any(re.search(r"\b(OK|WARN|STALE|ERROR)\b", x) for x in lines[1:rule])
    below = lines[rule + 1:]
    levels = [x.split()[0] for x in below if x.split() and x.split()[0] in
              ("ERROR", "STALE", "WARN")]
    assert levels == ["ERROR", "STALE", "WARN"], frame
    words = " ".join(x[6:].strip() for x in below)            # the WARN message, wrapped
    assert long in words, frame
