"""The fast message builders give the same messages as the generic NaN-fill-then-set way."""
import math

import numpy as np
import pytest

pytest.importorskip("rclpy")

from rclpy.serialization import serialize_message  # noqa: E402
from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState, PropulsionState  # noqa: E402

from uav_prop_model.propulsion.aerodynamics import FlightCondition as FC  # noqa: E402
from uav_prop_model.propulsion.powertrain import Powertrain  # noqa: E402
from uav_prop_model.ros import conversions as cv  # noqa: E402

_FLOAT = ("double", "float")


def _nan_fill_reference(msg):
    """The original introspective NaN fill."""
    for name, typ in msg.get_fields_and_field_types().items():
        if typ in _FLOAT:
            setattr(msg, name, math.nan)
        elif typ.startswith(("double[", "float[", "sequence<double", "sequence<float")):
            setattr(msg, name, [math.nan] * len(getattr(msg, name)))
        else:
            val = getattr(msg, name)
            if hasattr(val, "get_fields_and_field_types"):
                _nan_fill_reference(val)
    return msg


def _op_msg_reference(op, flight_msg, battery_state=None, circuit=None, measured=False):
    """The original operating_point_to_msg (NaN-filled default message, fields set)."""
    m = _nan_fill_reference(PropulsionState())
    m.header = flight_msg.header
    m.flight = flight_msg
    m.battery_measured = bool(measured)
    a, p, mo, e = op.aero, op.propeller, op.motor, op.esc
    m.aero.air_density_kgpm3 = a.density_kgpm3
    m.aero.flight_path_angle_rad = a.gamma_rad
    m.aero.cl, m.aero.cd = a.cl, a.cd
    m.aero.lift_n, m.aero.drag_n = a.lift_n, a.drag_n
    m.aero.thrust_required_n = a.thrust_required_n
    m.propeller.rpm = p.rpm
    m.propeller.advance_ratio = p.advance_ratio
    m.propeller.ct, m.propeller.cq, m.propeller.cp = p.ct, p.cq, p.cp
    m.propeller.thrust_n, m.propeller.torque_nm = p.thrust_n, p.torque_nm
    m.propeller.shaft_power_w = p.shaft_power_w
    m.propeller.efficiency = p.efficiency
    m.propeller.saturated = bool(p.saturated)
    m.propeller.regime = p.regime
    m.motor.voltage_v, m.motor.current_a = mo.voltage_v, mo.current_a
    m.motor.power_in_w, m.motor.power_out_w = mo.power_in_w, mo.power_out_w
    m.motor.efficiency = mo.efficiency
    m.esc.power_setting, m.esc.efficiency = e.power_setting, e.efficiency
    m.esc.input_voltage_v = op.battery_voltage_v
    m.esc.input_current_a = e.input_current_a
    m.esc.input_power_w = e.input_power_w
    b = m.battery
    b.terminal_voltage_v = op.battery_voltage_v
    b.discharge_current_a = op.battery_current_a
    b.power_w = op.battery_power_w
    if battery_state is not None and circuit is not None:
        cv.fill_circuit_state(b, circuit, battery_state)
    m.payload_power_w = op.payload_power_w
    m.overall_efficiency = op.overall_efficiency
    m.predicted_discharge_current_a = op.battery_current_a
    m.predicted_battery_power_w = op.battery_power_w
    m.valid = all(math.isfinite(v) for v in (op.battery_current_a, op.battery_power_w,
                                             op.battery_voltage_v))
    return m


def _same(a, b) -> bool:
    return serialize_message(a) == serialize_message(b)


@pytest.mark.parametrize("cls", [PropulsionState, EstimatorState, EnduranceEstimate])
def test_nan_fill_plan_equals_introspection(cls):
    assert _same(cv.nan_fill(cls()), _nan_fill_reference(cls()))


def test_operating_point_to_msg_equals_reference():
    pt = Powertrain.from_config()
    x = pt.initial_state(0.8)
    x = np.array([x[0], 12.0, 80.0])
    for v, climb, h in ((14.0, 0.0, 300.0), (22.0, 2.0, 1000.0), (10.0, -1.5, 50.0),
                        (40.0, 8.0, 300.0)):   # the last one saturates the propeller
        op = pt.solve(FC(v, climb, h), x)
        fm = cv.make_flight_condition(12.5, v, climb, h)
        for args in ((x, pt.battery, False), (None, None, True)):
            new = cv.operating_point_to_msg(op, fm, *args)
            ref = _op_msg_reference(op, fm, *args)
            assert _same(new, ref), (v, climb, h, args[2])
            assert new.valid == ref.valid and new.status == ref.status == ""
    inv = cv.operating_point_to_msg(None, fm)
    assert not inv.valid and math.isnan(inv.aero.cl) and math.isnan(inv.battery.soc)


def test_new_message_all_fields_or_nan_filled():
    from uav_prop_msgs.msg import MotorState
    with pytest.raises(TypeError, match="unknown"):
        cv.new_message(MotorState, voltage=1.0)
    part = cv.new_message(MotorState, voltage_v=1.0)     # missing fields: NaN
    assert part.voltage_v == 1.0 and math.isnan(part.current_a)
    m = cv.new_message(MotorState, voltage_v=1.0, current_a=2.0, power_in_w=3.0,
                       power_out_w=4.0, efficiency=0.5)
    assert _same(m, MotorState(voltage_v=1.0, current_a=2.0, power_in_w=3.0, power_out_w=4.0,
                               efficiency=0.5))


def test_clearly_pd_never_disagrees_with_eigvalsh():
    from uav_prop_model.estimation.pack_filter import _clearly_pd, min_eigenvalue
    rng = np.random.default_rng(3)
    n_pd = 0
    for k in range(3000):
        scale = np.diag([10 ** rng.uniform(-2, 6), 10 ** rng.uniform(-6, 3),
                         10 ** rng.uniform(-6, 3)])
        A = rng.normal(size=(3, 3))
        P = scale @ (A @ A.T + rng.uniform(-1.0, 1.0) * np.eye(3)) @ scale
        if k % 7 == 0:       # rank-deficient / borderline
            v = rng.normal(size=3)
            P = scale @ np.outer(v, v) @ scale + rng.uniform(-1e-12, 1e-12) * np.eye(3)
        Pt = tuple(tuple(float(x) for x in row) for row in P)
        if _clearly_pd(Pt):
            n_pd += 1
            assert min_eigenvalue(Pt) > 0.0, P
    assert n_pd > 200


def test_estimator_state_message_fields():
    from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
    from sensor_msgs.msg import BatteryState
    proc = EstimatorMsgProcessor({"initial_soc": 0.9})
    m = BatteryState()
    m.header.stamp.sec = 5
    m.voltage, m.current = 12.0, -6.0
    st = proc.on_battery(m, 5.0).estimator_state
    ref = _nan_fill_reference(EstimatorState())
    assert st.header.stamp.sec == 5 and st.header.frame_id == "battery"
    assert st.qb_c == pytest.approx(proc.core.ekf.charges_c[0]) and len(st.covariance) == 9
    assert st.current_source == "measured" and st.updates == proc.core.ekf.n_updates
    assert math.isnan(st.predicted_voltage_v)       # first sample: initialisation only
    assert set(ref.get_fields_and_field_types()) == set(st.get_fields_and_field_types())
    from uav_prop_model.estimation.outputs import UsedSample
    empty = EstimatorMsgProcessor({}).core.outputs.filter_state(1.0, UsedSample())  # NaN numbers
    assert all(math.isnan(v) for v in (empty.qb_c, empty.nis, empty.innovation_v))
    assert all(math.isnan(v) for v in empty.covariance)


def test_yaml_dump_of_fixed_arrays_is_plain_numbers():
    """float64[9] items come back from rclpy as numpy scalars: the echo shows plain floats."""
    import yaml
    from uav_prop_msgs.msg import EstimatorState
    from uav_prop_model.ros import msg_yaml

    m = EstimatorState()
    m.covariance = [float(k) + 0.5 for k in range(9)]
    text = msg_yaml.to_yaml(m)
    assert "np." not in text
    assert yaml.safe_load(text)["covariance"] == [k + 0.5 for k in range(9)]
