"""/diagnostics: processor entries -> DiagnosticArray; nodes publish it; runtime parameter
changes refused with a reason; invalid start-up parameter gives node/key/range."""
import math
import time

import pytest

from uav_prop_model.estimation.input_checks import DiagEntry
from uav_prop_model.ros import conversions as cv

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from uav_prop_model.ros.diagnostics import to_array  # noqa: E402
from uav_prop_model.ros.estimator_node import EstimatorNode, EstimatorMsgProcessor  # noqa: E402
from uav_prop_model.params import ParameterError  # noqa: E402
from uav_prop_model.ros.propulsion_node import PropulsionNode, PropulsionMsgProcessor  # noqa: E402


def test_to_array_levels_and_values():
    arr = to_array([DiagEntry("battery input", 3, "silent", {"rate_hz": math.nan, "n": 3,
                                                            "stale": True, "x": 1.23456789})],
                   "estimator_node", 12.5)
    st = arr.status[0]
    assert st.level == DiagnosticStatus.STALE and st.hardware_id == "estimator_node"
    kv = {k.key: k.value for k in st.values}
    assert kv == {"rate_hz": "nan", "n": "3", "stale": "true", "x": "1.23457"}
    assert arr.header.stamp.sec == 12


def test_processor_entries_cover_rates_staleness_innovation_rejections_saturation():
    e = EstimatorMsgProcessor()
    p = PropulsionMsgProcessor()
    for k in range(30):
        t = 0.1 * k
        fc = cv.make_flight_condition(t, 14.0, 0.0 if k < 20 else 12.0, 100.0)
        e.on_propulsion(p.on_flight_condition(fc, t), t)
        e.on_battery(cv.make_battery_state(t, 12.3 if k != 15 else 0.0, 6.0), t)
    d = {x.name: x for x in e.core.diagnostics(3.0)}
    assert {"battery input", "propulsion input", "ekf", "time", "state_file"} <= set(d)
    assert d["battery input"].values["battery.rate_hz"] == pytest.approx(10.0, rel=0.05)
    assert d["battery input"].values["battery.rejected"] == 1
    for key in ("innovation_v", "innovation_std_v", "nis", "gate_rejected",
                "covariance_min_eigenvalue_c2"):
        assert key in d["ekf"].values
    assert d["ekf"].values["covariance_min_eigenvalue_c2"] > 0
    dp = {x.name: x for x in p.core.diagnostics(3.0)}
    assert dp["model"].values["propeller_saturated_outputs"] >= 1   # 12 m/s climb at 14 m/s
    assert dp["model"].level == 1


def _spin(ctx, nodes, cond, timeout=5.0):
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    t_end = time.monotonic() + timeout
    while not cond() and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    ex.shutdown()
    return cond()


def test_nodes_publish_diagnostics_and_refuse_bad_runtime_params(rclpy_context):
    ctx = rclpy_context
    est = EstimatorNode(context=ctx)
    prop = PropulsionNode(context=ctx)
    listener = rclpy.create_node("diag_listener", context=ctx)
    got = {}
    listener.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: got.update({s.hardware_id: s for s in m.status}), 10)
    try:
        assert _spin(ctx, [est, prop, listener],
                     lambda: {"estimator_node", "propulsion_node"} <= set(got), 6.0)
        # runtime change out of range: refused with the range in the reason
        res = est.set_parameters([Parameter("gate_sigma", value=0.2)])[0]
        # (the descriptor's range refuses first; our callback gives the same text otherwise)
        assert not res.successful and "gate_sigma" in res.reason
        assert "1e+06" in res.reason or "1000000" in res.reason
        res = est.set_parameters([Parameter("gate_sigma", value=4.0)])[0]
        assert res.successful and est.proc.filter.cfg.gate_sigma == 4.0
        res = est.set_parameters([Parameter("battery_file", value="x.yaml")])[0]
        assert not res.successful and "read-only" in res.reason.lower()
        res = prop.set_parameters([Parameter("max_airspeed_mps", value=500.0)])[0]
        assert not res.successful and "max_airspeed_mps" in res.reason
        res = prop.set_parameters([Parameter("min_airspeed_mps", value=70.0)])[0]
        assert not res.successful and "below max_airspeed_mps" in res.reason
    finally:
        for n in (est, prop, listener):
            n.destroy_node()


def test_invalid_start_parameter_clear_error(rclpy_context):
    with pytest.raises(ParameterError) as exc:
        EstimatorNode(context=rclpy_context,
                      parameter_overrides=[Parameter("reserve_soc", value=1.5)])
    t = str(exc.value)
    assert "estimator_node" in t and "reserve_soc" in t and "[0, 0.9]" in t
