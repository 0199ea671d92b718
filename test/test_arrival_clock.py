"""A node that was not scheduled does not call its inputs silent (issue 28, a STALE row and
STALE not-valid estimates through a healthy demo on a busy machine).

The demo's nodes share one process: when it is stopped for 0.2-0.4 s (recorded with the
process SIGSTOPped now and then, `uav_prop demo --speed 10`), the estimator's staleness timer
ran first on resuming and published "battery input silent for 0.29 s (> 2 x 0.1 s)" -- STALE,
not valid -- with the samples of the stall waiting in its queue. The estimator processor is
driven here like the node drives it: arrivals (``ScheduledClock.seen``), its staleness timer
and the diagnostics (``ScheduledClock.check``), on a fake steady clock.
"""
import math

from uav_prop_model.ros import conversions as cv
from uav_prop_model.ros.diagnostics import ScheduledClock
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor


class FakeClock:
    def __init__(self, t=1000.0):
        self.t = t

    def __call__(self):
        return self.t


def stale_outputs(stall_s: float, late_after_s: float = 0.05, stop_after_stall=False):
    """Battery samples every 0.01 s (10 Hz of stamps at 10x), the timer every 0.1 s; one stall
    of ``stall_s`` at 2 s, after which the timer runs first and then the queued samples come
    in (unless ``stop_after_stall``: the input is dead from there). The STALE outputs and the
    diagnostics' battery-input levels after the stall."""
    clock = FakeClock()
    sc = ScheduledClock(0.1, late_after_s, clock)
    est = EstimatorMsgProcessor({"initial_soc_sigma": 0.02})
    t_stamp, stale, levels = 100.0, [], []

    def sample():
        nonlocal t_stamp
        t_stamp += 0.1
        sc.seen()
        est.on_battery(cv.make_battery_state(t_stamp, 12.3, 6.0), t_stamp, clock.t)

    def timer():
        out = est.check_staleness(sc.check())
        if out is not None:
            stale.append(out.endurance.status_text)

    def diagnostics():
        d = next(d for d in est.core.diagnostics(sc.check()) if d.name == "battery input")
        levels.append(d.level)

    next_timer = clock.t + 0.1
    end = clock.t + 4.0
    stalled = False
    while clock.t < end:
        if not stalled and clock.t >= 1002.0:
            stalled = True
            clock.t += stall_s                   # the whole process stopped
            timer()                              # on resuming: the timer first ...
            diagnostics()                        # ... and the 1 Hz diagnostics
            next_timer = clock.t + 0.1
            if not stop_after_stall:
                for _ in range(int(stall_s / 0.01)):      # ... then the queued samples
                    sample()
        if not (stop_after_stall and stalled):
            sample()
        clock.t = round(clock.t + 0.01, 6)
        if clock.t >= next_timer - 1e-9:
            timer()
            next_timer += 0.1
            if stalled:
                diagnostics()
    return stale, levels


def test_a_stopped_process_does_not_make_its_inputs_stale():
    for stall in (0.06, 0.13, 0.2, 0.29, 0.4, 1.5):
        stale, levels = stale_outputs(stall)
        assert stale == [], (stall, stale)
        assert set(levels) == {0}, (stall, levels)


def test_the_same_stall_judged_on_the_plain_steady_clock_was_stale():
    """What the nodes did before (late_after_s inf: never deferred): the test above is red."""
    stale, levels = stale_outputs(0.29, late_after_s=math.inf)
    assert stale and "battery input silent for 0.30 s" in stale[0]
    assert levels[0] == 3


def test_an_input_that_stops_is_still_stale_within_a_period_more():
    stale, levels = stale_outputs(0.29, stop_after_stall=True)
    assert stale, "a dead input after a stall was never called stale"
    assert 3 in levels


def test_a_live_node_with_a_dead_input_is_judged_a_moment_late_at_most():
    clock = FakeClock()
    sc = ScheduledClock(0.1, 0.05, clock)
    sc.seen()
    lag = []
    for _ in range(8):                           # only the timer runs: every 0.1 s
        clock.t = round(clock.t + 0.1, 6)
        lag.append(round(clock.t - sc.check(), 6))
    assert max(lag) <= 0.05 + 1e-9 and 0.0 in lag, lag
    clock.t += 0.01
    sc.seen()                                    # inputs again: on the clock once the
    for _ in range(30):                          # deferral's window has passed
        clock.t = round(clock.t + 0.01, 6)
        sc.seen()
    assert sc.check() == clock.t
