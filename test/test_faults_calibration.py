"""Issue 27 item 1, "what the voltage cannot tell apart is in the sigma": a wrong nameplate, a
current-scale error, a voltage drift and a voltage offset, each flown through the whole
estimator (bench.fault_cases' Run, the simulated pack as the truth) and judged on what it
published: the share of valid outputs beyond 2 sigma, valid outputs with status OK beyond
4 sigma, and the fault named (status not OK, the ``faults`` diagnostic) once the data show it.

Each case fails on the code before the calibration check (filters/calibration.py) and the
capacity prior of realistic size (initial_capacity_scale_sigma 0.05 -> 0.15): the figures of
main then are in the comments (python -m uav_prop_model.bench.fault_cases).
"""
from __future__ import annotations

import math

import pytest

from uav_prop_model.bench.fault_cases import Run, _drift, _offset, _scale, judge

OK = 0


def faults_message(run: Run) -> str:
    """The ``faults`` diagnostic's message at the end of the run."""
    diag = {d.name: d for d in run.est.core.diagnostics(run.t)}
    return diag["faults"].message


def after(rows, t0: float):
    return [r for r in rows if r.t >= t0]


def first_flag(rows, t0: float, word: str):
    """The first output from ``t0`` on with status not OK whose text names ``word``."""
    return next((r for r in after(rows, t0) if r.status != OK and word in r.text), None)


def ok_beyond(rows, k: float) -> int:
    return sum(1 for r in rows if r.valid and r.status == OK and
               abs(r.soc - r.truth) > k * max(r.soc_std, 1e-9))


@pytest.fixture(scope="module")
def nameplate():
    """Nameplate 6.6 Ah, the pack holds 4.5 Ah; flown to 5 % (main: 64.8 % of the valid
    outputs beyond 2 sigma, never flagged)."""
    return Run(sim_params={"capacity_scale": 4.5 / 6.6}).fly(3000.0, until_soc=0.05)


def test_wrong_nameplate_is_learnt_honestly_and_named(nameplate):
    res = judge("nameplate", nameplate.rows, 0.0, 0.0)
    assert res["valid_pct"] > 90.0, res
    assert res["beyond_2sigma_pct"] <= 10.0, res
    assert res["ok_beyond_4sigma"] == 0, res
    flag = first_flag(nameplate.rows, 0.0, "usable capacity")
    assert flag is not None, "the capacity against the nameplate is not named"
    assert "nameplate" in flag.text
    assert "usable capacity" in faults_message(nameplate)


def test_current_scale_error_is_covered_and_named():
    """Current sensor scale x1.25 (main: 35.8 % beyond 2 sigma, never flagged): it reads as a
    capacity 1.2x the nameplate, more than the pack holds."""
    run = Run().fly(1500.0, _scale)
    res = judge("scale", run.rows, 0.0, 0.0)
    assert res["beyond_2sigma_pct"] <= 10.0, res
    assert res["ok_beyond_4sigma"] == 0, res
    assert first_flag(run.rows, 0.0, "current sensor reading high") is not None
    assert "usable capacity" in faults_message(run)


@pytest.fixture(scope="module")
def drift():
    """+1 mV/s for 10 min from 60 s, then held at +0.6 V."""
    return Run().fly(1500.0, _drift)


def test_voltage_drift_is_detected_not_absorbed(drift):
    """+1 mV/s for 10 min from 60 s (main: never flagged, 89 % beyond 2 sigma, +28 points at
    status OK): named as a voltage fault, status not OK from then on, sigma widened."""
    run = drift
    flag = first_flag(run.rows, 60.0, "voltage")
    assert flag is not None, "the drift is never flagged"
    assert flag.t - 60.0 <= 80.0, flag      # 65 s (as a capacity 1.21x); 105.5 s before the
    #                                         data-alone test (calibration.CalibrationCheck._data_z)
    later = after(run.rows, flag.t)
    assert all(r.status != OK for r in later), "status OK again after the drift was found"
    res = judge("drift", run.rows, 60.0, 0.0)
    assert res["beyond_2sigma_pct"] <= 10.0, res
    assert res["ok_beyond_4sigma"] == 0 and res["confident_wrong"] <= 10, res
    # the widened sigma covers the error of every output after the flag
    assert all(abs(r.soc - r.truth) <= 4.0 * r.soc_std for r in later)
    assert "drift" in faults_message(run)


def test_a_suspect_voltage_leaves_the_soc_to_the_charge_drawn(drift):
    """Once the drift is named, the SOC follows the charge drawn at the nameplate's capacity
    (calibration.CalibrationCheck.bias_walk_var, scale_bounds.restore_scale_prior) and the
    drifting voltage goes to the bias b_v. Before (fb7e570): the voltage went on pulling the SOC up
    against the discharge, the SOC shown stalled at 0.93 for 1000 s while the pack fell to 0.61
    (+28 points at the end, 55 % of the outputs after the flag beyond 2 sigma)."""
    flag = first_flag(drift.rows, 60.0, "voltage")
    later = after(drift.rows, flag.t)
    beyond = sum(abs(r.soc - r.truth) > 2.0 * r.soc_std for r in later)
    assert beyond == 0, f"{beyond} of {len(later)} outputs after the flag beyond 2 sigma"
    end = later[-1]
    assert abs(end.soc - end.truth) < 0.05, end
    fell, truth_fell = later[0].soc - end.soc, later[0].truth - end.truth
    assert fell > 0.8 * truth_fell, (fell, truth_fell)
    kc = drift.est.core.filter.ekf.capacity_scale
    assert abs(kc - 1.0) < 0.05, f"k_c {kc}: learnt again from the suspect voltage"


# -0.3 V: 769 s; it was 685.5 s while the iterated update's noise-driven walk along the
# SOC-bias ridge (kernel.ITERATE_MIN_SLOPE_CHANGE) happened to help it (696 s without noise)
@pytest.mark.parametrize("dv, named_by_s", [(0.3, 400.0), (-0.3, 800.0)])
def test_voltage_offset_found_as_the_charge_is_drawn(dv, named_by_s):
    """+/-0.3 V on a pack at 70 % (main: never flagged, 1677 / 1406 valid OK outputs beyond
    4 sigma). The offset reads as another SOC at the first voltage and cannot be told apart
    from it then; as the charge is drawn the OCV curve's shape makes the learnt capacity more
    than the pack holds: named, status not OK, and the voltage's calibration fault held in
    the sigma, which then covers the error."""
    run = Run(sim_params={"initial_soc": 0.7}).fly(900.0, _offset(dv))
    flag = next((r for r in run.rows if r.status != OK and ("calibration" in r.text or
                                                             "voltage drift" in r.text)), None)
    assert flag is not None, "the offset is never flagged"
    assert flag.t <= named_by_s, flag    # +0.3 V: 318 s (514.5 s with the posterior's own z)
    later = after(run.rows, flag.t)
    assert ok_beyond(later, 2.0) == 0
    assert all(abs(r.soc - r.truth) <= 3.0 * r.soc_std for r in later)


@pytest.mark.parametrize("kc, sigma, named", [(1.25, 0.086, True), (1.25, 0.145, False),
                                               (0.80, 0.05, True), (0.80, 0.14, False)])
def test_the_capacity_tests_count_the_data_not_the_prior(kc, sigma, named):
    """The capacity against the nameplate is judged on the flight's data alone (the prior
    1 +/- 0.15 divided out): a posterior 1.25 +/- 0.086 (the +0.3 V offset at 500 s) is
    only 2.9 of its own sigmas from the prior it was shrunk towards, but the data put it 3.3
    sigma out; the same k_c at nearly the prior's sigma is the prior speaking, not the data."""
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.battery.circuit import BatteryCircuit
    from uav_prop_model.filters.adaptive_settings import AdaptiveConfig
    from uav_prop_model.filters.calibration import CalibrationCheck

    check = CalibrationCheck(AdaptiveConfig(), BatteryCircuit(BatteryParams.from_yaml()))
    check.observe(0.6, 0.02, kc, sigma)
    assert bool(check.reason) == named, check.reason
    assert check.voltage_suspect == (named and kc > 1.0)


def test_nominal_flight_stays_valid_and_unflagged():
    """The guard: a nominal flight is not taken for a calibration fault (passes on main too)."""
    run = Run().fly(1500.0)
    res = judge("nominal", run.rows, math.inf, 0.0)
    assert res["valid_pct"] > 95.0 and res["beyond_2sigma_pct"] == 0.0, res
    assert not any("calibration" in r.text or "voltage drift" in r.text for r in run.rows)
    assert "calibration" not in faults_message(run)



def test_what_the_calibration_check_found_is_in_the_state_file():
    """A restart from the state file in the same flight (kill -9) keeps what the calibration
    check had found -- the named fault and the voltage's calibration fault in the SOC sigma --
    also a finding the restored k_c does not show again at once (the drift test's). Before,
    the resumed filter forgot it: status OK, the sigma floor gone, until found again."""
    from uav_prop_model.estimation.estimator_params import NODE_NAME, PARAMS
    from uav_prop_model.estimation.pack_filter import PackFilter
    from uav_prop_model.params import validate_all

    def pack_filter():
        return PackFilter(validate_all(NODE_NAME, PARAMS, {"initial_soc": 0.8}))

    old = pack_filter()
    old.initialize(11.9, 0.0)
    old.ekf.calibration._flag("voltage drift or offset: test", True)
    sigma_flagged = old.ekf.soc_sigma
    snap = old.get_state(100.0, {})
    new = pack_filter()
    assert new.set_state(snap) == ""
    cal = new.ekf.calibration
    assert cal.voltage_suspect and cal.reason.startswith("voltage drift")
    assert new.ekf.monitor.calibration_reason == cal.reason
    assert new.ekf.soc_sigma == pytest.approx(sigma_flagged)
    floor = cal.soc_sigma_floor(new.ekf.soc)
    assert floor > 0.02, floor       # 2 % of the pack voltage as SOC: several points
