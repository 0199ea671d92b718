"""Issue 27, item 3 "honest near empty": a pack whose OCV knee sits elsewhere than the configured
curve, and a weak or cold pack (estimation/weak_pack_check.py), flown through the whole
estimator (bench.fault_cases.Run) and judged against the simulated truth."""
import math

import pytest

from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.bench.fault_cases import OK, Run, _knee_file
from uav_prop_model.estimation.input_checks import DiagEntry
from uav_prop_model.estimation.weak_pack_check import knee_soc, knee_soc_sigma

WEAK = "weak or cold pack"


def _z(rows):
    return [(r, abs(r.soc - r.truth) / max(r.soc_std, 1e-9)) for r in rows if r.valid]


def _flown_to_5(sim):
    return Run(sim_params=sim).fly(6000.0, until_soc=0.05)


@pytest.mark.parametrize("shift", [0.04, -0.04])
def test_knee_elsewhere_is_covered_to_5_percent(tmp_path, shift):
    # main: the sigma shrank to 0.0006 at the knee with the SOC 7 points off (OK, 70 sigma)
    rows = _flown_to_5({"battery_file": _knee_file(tmp_path, shift)}).rows
    z = _z(rows)
    assert len(z) > 0.9 * len(rows)                       # still valid, not bought by invalid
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


@pytest.mark.parametrize("sim,max_beyond_2", [
    ({"resistance_scale": 5.0, "capacity_scale": 0.7}, 0.10),
    # initialised in flight from one loaded voltage read with the configured resistance, the
    # SOC starts 6 points low and stays 2-2.8 sigma off (DEGRADED) for minutes: 16 % (issue
    # item 2, the loaded re-initialisation, is not this module's)
    ({"resistance_scale": 5.0}, 0.20)])
def test_weak_or_cold_pack_is_named_within_60_s_and_covered(sim, max_beyond_2):
    # main: named only as a model mismatch after 1184 s / 1237 s; 145 / 1872 confidently wrong
    run = Run(sim_params=sim).fly(6000.0, until_soc=0.05)
    z = _z(run.rows)
    # the docile mission climbs at a constant current to 61 s: the filter, initialised under
    # that load, cannot tell resistance from SOC before the first current change
    assert _first_weak(run.rows) <= 61.0 + 10.0
    assert all(r.status != OK for r in run.rows if r.t > 71.0 and r.valid)
    assert sum(x > 2 for _, x in z) <= max_beyond_2 * len(z)
    assert not [r for r, x in z if x > 2 and r.status == OK and r.t > 71.0]
    faults = next(d for d in run.est.core.diagnostics(run.t) if d.name == "faults")
    assert WEAK in faults.message and faults.values["weak_pack"]


def test_weak_pack_widens_the_endurance_bounds():
    # the same weak pack, the check off (a healthy-pack limit it cannot pass) vs on: with it,
    # the capacity is in doubt, so the SOC sigma and the bounds relative to the endurance are
    # wider, and the capacity learnt is nearer the true pack's (the nameplate's is 40 % high)
    def after_600_s(check):
        run = Run(sim_params={"resistance_scale": 5.0, "capacity_scale": 0.7})
        if not check:
            run.est.core.weak.prior_k = 1e9
        run.fly(600.0)
        e = run.est.core._outputs(run.t, force=True).endurance
        cap_err = abs(run.est.core.capacity_ah - run.sim.params.c_max_c / 3600.0)
        return (e.endurance_upper_s - e.endurance_lower_s) / e.endurance_s, e.soc_std, cap_err
    off, on = after_600_s(False), after_600_s(True)
    assert on[0] > off[0] and on[1] > 1.2 * off[1] and on[2] < 0.5 * off[2]


def test_healthy_pack_not_called_weak():
    run = Run().fly(1500.0)          # the bench's nominal pack (resistance x1.1)
    assert not any(WEAK in r.text for r in run.rows)
    d = run.est.core.weak.annotate(DiagEntry("faults", 0, "none", {}))
    assert d.message == "none" and not d.values["weak_pack"]
