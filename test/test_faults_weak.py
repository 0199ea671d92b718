"""Issue 27, item 3 "honest near empty": a pack whose OCV knee sits elsewhere than the configured
curve, and a weak or cold pack (estimation/weak_pack_check.py), flown through the whole
estimator (bench.fault_cases.Run) and judged against the simulated truth."""
import math

import pytest

from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.bench.fault_cases import OK, Run, _knee_file, _sag_beyond
from uav_prop_model.estimation.input_checks import DiagEntry
from uav_prop_model.estimation.weak_pack_check import knee_soc, knee_soc_sigma

WEAK = "weak or cold pack"


def _z(rows):
    return [(r, abs(r.soc - r.truth) / max(r.soc_std, 1e-9)) for r in rows if r.valid]


def _flown_to_5(sim):
    return Run(sim_params=sim).fly(6000.0, until_soc=0.05)


@pytest.mark.parametrize("shift", [
    0.04,    # was xfail: 11.7 % beyond 2 sigma before the current instrument
    -0.04])
def test_knee_elsewhere_is_covered_to_5_percent(tmp_path, shift):
    # main: the sigma shrank to 0.0006 at the knee with the SOC 7 points off (OK, 70 sigma)
    rows = _flown_to_5({"battery_file": _knee_file(tmp_path, shift)}).rows
    z = _z(rows)
    # Valid, or not valid and saying why: the calibration check (filters/calibration.py) may
    # find the SOC held up against the charge drawn where the true curve is flatter than the
    # configured one and widen the sigma (a real model mismatch, said); what is valid is honest
    assert len(z) > 0.4 * len(rows)
    after = [r for r in rows if r.t > 120.0 and not r.valid]
    assert all(r.status != OK and r.text and r.text != "ok" for r in after)
    assert sum(x > 2 for _, x in z) <= 0.10 * len(z)
    assert not [r for r, x in z if x > 4 and r.status == OK]
    assert not [r for r, x in z if x > 2 and abs(r.soc - r.truth) > 0.05]


def test_knee_sigma_floor_shape():
    c = BatteryCircuit(BatteryParams())
    f = c.ocv_at_soc_v
    k = knee_soc(f)
    assert 0.1 < k < 0.35          # the paper's LiPo: the slope twice the plateau's near 0.2
    assert knee_soc_sigma(f, 0.05, 0.04) == pytest.approx(0.04)
    assert knee_soc_sigma(f, k + 0.04, 0.04) == pytest.approx(0.04)
    assert 0.0 < knee_soc_sigma(f, k + 0.08, 0.04) < 0.04
    assert knee_soc_sigma(f, 0.6, 0.04) == 0.0 == knee_soc_sigma(f, 0.05, 0.0)
    assert knee_soc_sigma(f, math.nan, 0.04) == 0.0


def _first_weak(rows, onset=0.0):
    return next((r.t - onset for r in rows if r.t >= onset and WEAK in r.text), math.nan)


def test_sag_the_learnt_resistance_does_not_explain_is_named():
    # a cell failing at 300 s: 0.03 ohm more (~2.7x the pack's DC resistance) than the filter
    # has learnt; its prediction, with the resistance learnt, is 0.3 V high under load
    # Since the swap detector judges a step of the innovation (h27reinit), the step comes to it
    # first and is named a hot plug: the re-initialisation's honest sigma and status cover it
    # (a step that scales with the current is not yet told from a swap: a known limit)
    run, onset = _sag_beyond(0.03, 300.0)()
    assert not any(WEAK in r.text for r in run.rows if r.t < onset)
    named = next((r.t - onset for r in run.rows if r.t >= onset and
                  (WEAK in r.text or "swap" in r.text)), math.nan)
    assert named <= 10.0
    assert all(r.status != OK for r in run.rows if onset + 10.0 < r.t < onset + 120.0 and r.valid)
    z = [(r, abs(r.soc - r.truth) / r.soc_std) for r in run.rows if r.valid and r.t > onset]
    assert not [r for r, x in z if x > 4.0 and r.status == OK]


@pytest.mark.xfail(strict=True, reason="not separable from a healthy pack: the filter learns "
                   "the resistance (4.2-4.6x) and predicts the voltage (mean innovation 0.0 "
                   "sigma), as on the 21 real M100 packs (4.4-5.9x the nameplate-scaled pack, "
                   "SOC within 0.003 of the coulomb count); the resistance alone is no fault")
def test_weak_pack_resistance_x5_capacity_x07_named():
    run = Run(sim_params={"resistance_scale": 5.0, "capacity_scale": 0.7}).fly(
        6000.0, until_soc=0.05)
    assert _first_weak(run.rows) <= 61.0 + 10.0


def test_weak_pack_widens_the_endurance_bounds():
    # the same weak pack, judged weak at 60 s (declare) vs not: with it, the capacity is in
    # doubt, so the SOC sigma and the bounds relative to the endurance are wider, and the
    # capacity learnt is nearer the true pack's (the nameplate's is 40 % high)
    def after_600_s(check):
        run = Run(sim_params={"resistance_scale": 5.0, "capacity_scale": 0.7}).fly(60.0)
        if check:
            run.est.core.weak.declare(run.t, "test", run.est.core.filter.ekf)
        run.fly(540.0)
        e = run.est.core._outputs(run.t, force=True).endurance
        cap_err = abs(run.est.core.capacity_ah - run.sim.params.c_max_c / 3600.0)
        return (e.endurance_upper_s - e.endurance_lower_s) / e.endurance_s, e.soc_std, cap_err
    off, on = after_600_s(False), after_600_s(True)
    # (with the 0.15 capacity prior the widening to 0.2 adds less than with the old 0.05;
    # the capacity error measured: 0.41 Ah declared vs 0.78 Ah not)
    assert on[0] > off[0] and on[1] > off[1] and on[2] < 0.6 * off[2]


@pytest.mark.parametrize("sim", [
    {},                         # the bench's nominal pack (resistance x1.1)
    # 5x the configured resistance, learnt and predicting the voltage: as the real M100 packs
    # learn 4.4-5.9x the nameplate-scaled pack (they were called weak by a resistance limit)
    {"resistance_scale": 5.0}])
def test_healthy_pack_not_called_weak(sim):
    run = Run(sim_params=sim).fly(1500.0)
    assert not any(WEAK in r.text for r in run.rows)
    d = run.est.core.weak.annotate(DiagEntry("faults", 0, "none", {}))
    assert d.message == "none" and not d.values["weak_pack"]
