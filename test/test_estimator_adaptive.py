"""estimator_node with adapt_parameters: adaptive filter in the processor, adapted
parameters in EstimatorState and in the state file (v2), NIS model-mismatch -> DEGRADED."""
import json

import pytest

from uav_prop_model.filters.fixed import BatteryEKF
from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
from uav_prop_model.estimation.input_checks import LEVEL_WARN
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
from uav_prop_msgs.msg import EnduranceEstimate

from test_fault_injection import Flight


def test_adaptive_filter_built_and_published():
    fl = Flight(est_params={"adapt_parameters": True}).run(120.0)
    e = fl.est
    assert isinstance(e.core.ekf, AdaptiveBatteryEKF)
    st = fl.last.estimator_state
    assert st.capacity_ah == pytest.approx(e.core.ekf.usable_capacity_c / 3600.0)
    assert st.resistance_scale == pytest.approx(e.core.ekf.resistance_scale)
    assert abs(e.core.ekf.soc - fl.sim.soc) < 0.02
    end = fl.endurance[-1][1]
    assert end.valid and end.endurance_lower_s <= end.endurance_s <= end.endurance_upper_s
    assert isinstance(EstimatorMsgProcessor().core.ekf, AdaptiveBatteryEKF)   # default: adaptive
    assert isinstance(EstimatorMsgProcessor({"adapt_parameters": False}).core.ekf, BatteryEKF)


def test_adapted_parameters_persist_across_restart(tmp_path):
    path = tmp_path / "state.json"
    fl = Flight(est_params={"state_file": str(path), "adapt_parameters": True}).run(60.0)
    d = json.loads(path.read_text())
    assert d["version"] == 2 and len(d["x"]) == 7 and len(d["P"]) == 7
    assert set(d["adapted"]) >= {"capacity_ah", "capacity_scale", "resistance_scale"}
    # pretend the pack had been learnt as aged: the restart must restore exactly that
    d["adapted"].update(capacity_scale=0.9, resistance_scale=1.3)
    path.write_text(json.dumps(d))
    est2 = EstimatorMsgProcessor({"state_file": str(path), "adapt_parameters": True})
    assert est2.core.resumed, est2.core.state_message
    assert est2.core.ekf.capacity_scale == pytest.approx(0.9)
    assert est2.core.ekf.resistance_scale == pytest.approx(1.3)
    assert est2.core.capacity_ah == pytest.approx(0.9 * est2.core.filter.capacity_nominal_ah)
    snap = est2.core.snapshot()
    assert snap.adapted["capacity_scale"] == pytest.approx(0.9, abs=1e-3)
    fl.est = est2
    fl.run(1.0)   # k_r then moves on towards the truth's (a 0.03/sqrt(s) random walk)
    assert fl.last.estimator_state.resistance_scale == pytest.approx(est2.core.ekf.resistance_scale)
    # a fixed-parameter node does not take the adaptive file (config hash), says why
    fixed = EstimatorMsgProcessor({"state_file": str(path), "adapt_parameters": False})
    assert not fixed.core.resumed and "different pack" in fixed.core.state_message


@pytest.mark.parametrize("adapt", [False, True])
def test_model_mismatch_degrades_status_and_diagnostics(adapt):
    fl = Flight(est_params={"adapt_parameters": adapt}).run(60.0)
    end = fl.endurance[-1][1]
    assert end.status == EnduranceEstimate.STATUS_OK and "mismatch" not in end.status_text
    mon = fl.est.core.ekf.monitor
    mon.nis_mean, mon.nis_mismatch = 60.0, True  # as after a run of large innovations
    fl.run(1.0)
    end = fl.endurance[-1][1]
    assert end.status == EnduranceEstimate.STATUS_DEGRADED
    assert "model mismatch: NIS=" in end.status_text, end.status_text
    ekf = next(d for d in fl.est.core.diagnostics(fl.t) if d.name == "ekf")
    assert ekf.level == LEVEL_WARN and "model mismatch" in ekf.message
    assert ekf.values["model_mismatch"] is True and ekf.values["nis_mean"] > 8.0
