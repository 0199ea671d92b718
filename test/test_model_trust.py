"""The model earns its trust before it touches a measurement (issue 23, item 4).

Truth = the simulated pack (battery_sim) drawing the propulsion model's current, plus what a
test injects into the truth only (a payload); the estimator gets the model's prediction,
wrong on purpose where a test says so (a quadrotor through the paper's fixed-wing model)."""
import copy
import math

from test_fault_injection import Flight

from uav_prop_model.estimation.estimator import NODE_NAME, PARAMS
from uav_prop_model.params import validate_all


def _model_scaled(fl, factor):
    """The estimator's propulsion samples with the current and power x ``factor``."""
    on_prop = fl.est.on_propulsion

    def scaled(msg, t):
        m = copy.deepcopy(msg)
        m.predicted_discharge_current_a *= factor
        m.predicted_battery_power_w *= factor
        on_prop(m, t)
    fl.est.on_propulsion = scaled
    return fl


def _payload(fl, power_w, t0_s):
    """The simulated pack draws ``power_w`` more from ``t0_s`` (truth only, not the model)."""
    on_prop = fl.sim.on_propulsion

    def loaded(msg, t):
        m = copy.deepcopy(msg)
        i, p = m.predicted_discharge_current_a, m.predicted_battery_power_w
        if t >= t0_s and i > 0.0 and p > 0.0:
            m.predicted_discharge_current_a = i + power_w / (p / i)   # at the model's voltage
        return on_prop(m, t)
    fl.sim.on_propulsion = loaded
    return fl


def _valid(fl, t0=0.0):
    return [(t, e, soc) for t, e, soc, _ in fl.endurance if t >= t0 and e.valid]


def _within_2_sigma(rows):
    return sum(abs(e.soc - soc) <= 2.0 * e.soc_std for _, e, soc in rows) / len(rows)


def _rmse(rows):
    return math.sqrt(sum((e.soc - soc) ** 2 for _, e, soc in rows) / len(rows))


def _diag(fl, name):
    return {d.name: d for d in fl.est.core.diagnostics(fl.t)}[name]


def test_model_wrong_by_a_factor_never_overrules_the_measured_current():
    """A quadrotor through the fixed-wing model (current and power x 0.4, so the cruise
    model current stays above 2 A and is compared): the measured current is always used, never
    'implausible', the SOC covered, the model not trusted."""
    fl = _model_scaled(Flight(), 0.4)
    sources = []
    on_batt = fl.est.on_battery

    def spy(msg, t):
        out = on_batt(msg, t)
        sources.append(out.estimator_state.current_source)
        return out
    fl.est.on_battery = spy
    fl.run(300.0)
    assert set(sources) == {"measured"}
    assert fl.est.core.faults.current_check.detections["current sensor implausible"] == 0
    rows = _valid(fl)
    assert len(rows) > 400
    assert _within_2_sigma(rows) >= 0.95
    d = _diag(fl, "model")
    assert d.values["trusted"] is False and "not trusted" in d.message
    assert all("implausible" not in e.status_text for _, e, _ in rows)
    assert all(e.power_draw_w > 40.0 for _, e, _ in rows)      # measured, not the model's


def test_payload_step_is_an_unmodelled_load_not_a_sensor_fault():
    """+40 W drawn by the truth from 100 s, the current sensor honest: no fault, the learnt
    unmodelled load ~40 W, the SOC covered and within a point."""
    fl = _payload(Flight(), 40.0, 100.0).run(400.0)
    core = fl.est.core
    assert sum(core.faults.current_check.detections.values()) == 0
    assert core.faults.current_check.fault == "ok"
    trust = core.trust
    assert abs(trust.load_w - 40.0) <= max(2.0 * trust.load_sigma_w, 2.0), \
        (trust.load_w, trust.load_sigma_w)
    d = _diag(fl, "model")
    assert "unmodelled load +" in d.message and "payload?" in d.message
    rows = _valid(fl)
    assert _within_2_sigma(rows) >= 0.90
    assert _rmse(rows) <= 0.01
    after = _valid(fl, 160.0)
    assert all("suspect" not in e.status_text and "implausible" not in e.status_text
               for _, e, _ in after)
    assert fl.last.estimator_state.current_source == "measured"


def test_flight_condition_never_makes_battery_only_worse():
    """The same flight with a wrong model vs no propulsion samples at all: the SOC errors
    are the same (the measured current is used either way)."""
    wrong = _model_scaled(Flight(), 0.4).run(300.0)
    alone = Flight()
    alone.est.on_propulsion = lambda msg, t: None
    alone.run(300.0)
    a, b = _valid(wrong), _valid(alone)
    assert abs(len(a) - len(b)) <= 2
    assert abs(_rmse(a) - _rmse(b)) <= 1e-3
    assert abs(_within_2_sigma(a) - _within_2_sigma(b)) <= 0.01


def test_stuck_at_zero_with_an_untrusted_model():
    """The current stuck at 0 A with a model that was never trusted (x 0.5): no suspect
    substitution by it. Said what happens: the voltage decides alone."""
    def stuck(meas, t):
        if t >= 60.0:
            meas.current = 0.0
        return meas
    fl = _model_scaled(Flight(), 0.5).run(120.0, stuck)
    core = fl.est.core
    assert not core.trust.trusted
    cc = core.faults.current_check
    # the voltage arbiter found it (or not): either way the estimate says so or is measured
    if cc.detections["current sensor implausible"]:
        assert fl.last.estimator_state.current_source == "model"
        assert "unverified model" in fl.endurance[-1][1].status_text
    else:
        assert fl.last.estimator_state.current_source == "measured"


def test_trust_statistic_unit():
    from uav_prop_model.estimation.model_trust import ModelTrust
    p = validate_all(NODE_NAME, PARAMS, {})
    tr = ModelTrust(p)
    for k in range(400):                       # within the stated sigma for 40 s: trusted
        tr.observe(k * 0.1, 100.0 + (2.0 if k % 2 else -2.0), 100.0)
    assert tr.trusted and tr.rms < 1.0
    for k in range(400, 800):                  # +60 W: lost, learnt as a load within 40 s
        tr.observe(k * 0.1, 160.0, 100.0)
    assert not tr.trusted and tr.times_lost == 1
    assert abs(tr.load_w - 60.0) < 2.0 and tr.load_significant()
