"""Property-based fuzz of both processors (hypothesis): random FlightCondition / BatteryState
sequences with NaN/Inf/negatives/sentinels and random stamps (duplicates, out-of-order,
backwards jumps, gaps), and steady stretches of plausible battery samples among them. >= 10k messages per run (examples x sequence length).

Asserted after every message: no exception and no internal error caught by a processor
(their last-line ``try`` would otherwise make "no exception" hold by construction); no
NaN/Inf in any published float of an output flagged valid; valid False whenever the input
was invalid or the input is stale; a battery input cut for more than 2x its period flagged
STALE by the staleness check; the EKF covariance symmetric positive definite; the published
SOC sigma of a valid output never below the floor the voltage calibration alone leaves
(``fault_checks.soc_sigma_floor`` at the configured ``voltage_calibration_std_v``: a sigma below
it is overconfident whatever the data). Currents over the full signed range (charging,
discharging, beyond the plausibility limit).
"""
import math

import pytest

hyp = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from uav_prop_model.estimation.fault_checks import soc_sigma_floor  # noqa: E402
from uav_prop_model.ros import conversions as cv  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor  # noqa: E402
from uav_prop_model.estimation.pack_filter import min_eigenvalue  # noqa: E402
from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor  # noqa: E402

BAD = [math.nan, math.inf, -math.inf, 0.0, -1.0, -1e9, 1e9, 1e308]
SEQ_LEN = 130
EXAMPLES = 120         # 120 x 130 = 15600 events (~8/9 of them messages) messages (plus the propulsion -> estimator links)


def _val(good):
    return st.one_of(good, good, good, st.sampled_from(BAD))


airspeed = _val(st.floats(10.0, 25.0))
climb = _val(st.floats(-2.0, 2.5))
altitude = _val(st.floats(0.0, 400.0))
voltage = _val(st.floats(10.5, 12.6))
# ROS sign (negative discharging): the usual range and the full signed range of the check
current_ros = _val(st.one_of(st.floats(-20.0, 0.5), st.floats(-200.0, 200.0)))
dt = st.one_of(*[st.just(0.05)] * 6, st.just(0.1), st.just(0.0), st.floats(-0.5, 0.0),
               st.floats(-500.0, -1.0), st.floats(0.0, 30.0))

_fc = st.tuples(st.just("fc"), dt, airspeed, climb, altitude,
                st.sampled_from([math.nan, 14.0, -3.0, math.inf]))
_batt = st.tuples(st.just("batt"), dt, voltage, current_ros)
# a steady stretch (n samples at 20 Hz, one plausible voltage and current): validity is earned
# from data, never from one voltage (issue 27 item 2), so the invariants on valid outputs need
# stretches like these among the random samples
_steady = st.tuples(st.just("steady"), st.integers(10, 25), st.floats(10.5, 12.6),
                    st.floats(-20.0, 0.5))
event = st.one_of(_fc, _batt, _fc, _batt, _fc, _batt, _fc, _batt, _steady,
                  st.tuples(st.just("silence"), st.floats(0.0, 5.0)))


def _expanded(events):
    for ev in events:
        if ev[0] == "steady":
            yield from [("batt", 0.05, ev[2], ev[3])] * ev[1]
        else:
            yield ev

PROP_FLOATS = ("predicted_discharge_current_a", "predicted_battery_power_w", "payload_power_w")
END_FLOATS = ("soc", "soc_std", "endurance_s", "endurance_lower_s", "endurance_upper_s",
              "power_draw_w", "reserve_soc", "bound_sigma")
END_UNBOUNDED = ("endurance_s", "endurance_lower_s", "endurance_upper_s")


@pytest.fixture(autouse=True)
def _no_local_constants(monkeypatch):
    """Hypothesis (>= 6.131) mixes into its draws the literals of every local module imported
    so far (``providers._get_local_constants``), so the examples -- and the tally below --
    changed with the test order (test_realdata first imports the bench: 30 -> 8 valid
    endurance outputs) and with any literal anywhere in the package. The fuzz draws from its
    strategies alone: the same examples whatever ran before."""
    from hypothesis.internal.conjecture import providers
    if hasattr(providers, "_get_local_constants"):
        monkeypatch.setattr(providers, "_get_local_constants", providers.Constants)


def _plausible_fc(a, c, h):
    return all(math.isfinite(v) for v in (a, c, h)) and 3.0 <= a <= 60.0 and abs(c) < a


TALLY = {"messages": 0, "valid_endurance": 0, "valid_propulsion": 0, "resets": 0,
         "stale_flagged": 0, "floor_checked": 0}


def _processors():
    # construction is ~30 ms each (config cached): fresh processors per example
    # (initial SOC sigma small so that short sequences reach valid outputs)
    return PropulsionMsgProcessor(), EstimatorMsgProcessor({"initial_soc_sigma": 0.02})


def check_endurance(e, input_bad: bool, stale: bool, core=None):
    if e is None:
        return
    if e.valid:
        TALLY["valid_endurance"] += 1
        no_load = e.power_draw_w <= 0.0     # not flying: the endurance is unbounded, said
        for f in END_FLOATS:
            if no_load and f in END_UNBOUNDED:
                assert getattr(e, f) == math.inf and "not flying" in e.status_text, (f, e)
            else:
                assert math.isfinite(getattr(e, f)), (f, e)
        if core is not None:    # the sigma covers at least the voltage sensor's calibration
            floor = soc_sigma_floor(core.filter.circuit.ocv_at_soc_v, e.soc,
                                    core.filter.p.voltage_calibration_std_v)
            assert e.soc_std >= floor * (1.0 - 1e-9), (e.soc, e.soc_std, floor)
            TALLY["floor_checked"] += floor > 0.0
        if math.isfinite(e.speed_mps):
            assert all(math.isfinite(v) for v in (e.range_m, e.range_lower_m, e.range_upper_m))
        assert e.endurance_lower_s <= e.endurance_s <= e.endurance_upper_s
        assert not input_bad, e.status_text
        assert not stale, e.status_text


LATENCY_S = 0.02     # receive time (node clock) = stamp + this: stamps != receive times


def run_sequence(events):
    prop, est = _processors()
    t = 100.0
    arr = 5.0e4          # the steady arrival clock: its own origin, never going back
    n = 0
    for ev in _expanded(events):
        kind = ev[0]
        if kind == "silence":
            cut = est.core.inputs.batt_in.last_valid_s if est.core.ekf.initialized else -math.inf
            t += ev[1]
            arr += ev[1]
            out = est.check_staleness(arr)
            if out is not None:
                check_endurance(out.endurance, True, True, est.core)
            # an input cut for more than 2x its period is flagged by that check, never later
            if arr - cut > est.core.inputs.batt_in.stale_after_s + 1e-6 and math.isfinite(cut):
                assert out is not None and out.endurance.status == \
                    out.endurance.STATUS_STALE, (arr - cut, est.core.inputs.batt_in.stale_after_s)
                TALLY["stale_flagged"] += 1
            ps = prop.check_staleness(arr)
            if ps is not None:
                assert not ps.valid
            continue
        t += ev[1]
        arr += max(ev[1], 1e-3)   # stamps may repeat or jump back; arrivals do not
        n += 1
        t_rx = max(t, 0.0) + LATENCY_S
        if kind == "fc":
            _, _, a, c, h, gs = ev
            msg = cv.make_flight_condition(max(t, 0.0), a, c, h, ground_speed_mps=gs)
            ps = prop.on_flight_condition(msg, t_rx, arr)
            if not _plausible_fc(a, c, h):
                assert not ps.valid, ps.status
            if ps.valid:
                TALLY["valid_propulsion"] += 1
                for f in PROP_FLOATS:
                    assert math.isfinite(getattr(ps, f)), (f, ps.status)
            est.on_propulsion(ps, t_rx, arr)
        else:
            _, _, v, i = ev
            msg = cv.make_battery_state(max(t, 0.0), v)
            msg.current = i
            prop.on_battery(msg, t_rx, arr)
            out = est.on_battery(msg, t_rx, arr)
            bad_v = not (math.isfinite(v) and 6.0 <= v <= 13.5)
            check_endurance(out.endurance, bad_v, False, est.core)
        if est.core.ekf.initialized:
            P = est.core.ekf.charge_covariance_c2.tolist()
            assert all(math.isfinite(x) for row in P for x in row)
            assert abs(P[0][1] - P[1][0]) <= 1e-9 * max(abs(P[0][1]), 1.0)
            assert min_eigenvalue(P) > 0.0
        for entry in est.core.diagnostics(arr) + prop.core.diagnostics(arr):
            assert entry.name and isinstance(entry.level, int)
        # both processors catch everything: "no exception" alone holds by construction;
        # an internal error is a bug and must not happen at all
        assert est.core.internal_errors == 0 and prop.core.internal_errors == 0, est.core.last_reset_reason
    TALLY["messages"] += n
    TALLY["resets"] += est.core.resets
    return n


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.large_base_example])
@given(st.lists(event, min_size=SEQ_LEN, max_size=SEQ_LEN))
def test_fuzz_both_processors(events):
    run_sequence(events)


def test_fuzz_message_count():
    """The fuzz above fed >= 10k messages and exercised valid outputs and resets."""
    assert EXAMPLES * SEQ_LEN >= 10_000
    if TALLY["messages"]:           # run together with the fuzz test
        assert TALLY["messages"] >= 10_000, TALLY
        assert TALLY["valid_propulsion"] > 100, TALLY
        assert TALLY["valid_endurance"] > 10, TALLY
        assert TALLY["floor_checked"] > 10, TALLY
        assert TALLY["resets"] > 10, TALLY
        assert TALLY["stale_flagged"] > 20, TALLY
