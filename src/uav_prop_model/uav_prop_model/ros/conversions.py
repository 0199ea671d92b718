"""Model dataclasses <-> ROS messages; NaN fill; time stamps; sensor_msgs/BatteryState signs.

The estimator's inputs and outputs (``estimation/samples.py``, ``estimation/results.py``)
are converted here field for field, without checks (the processors validate their
samples): :func:`battery_sample`, :func:`propulsion_sample`, :func:`flight_sample` in;
:func:`estimator_state_msg`, :func:`endurance_msg`, :func:`battery_estimate_msg`,
:func:`propulsion_msg` out (the forecast's in ``forecast_io``).

Sign convention. The model core (and uav_prop_msgs) count battery current **positive while
discharging**. ``sensor_msgs/BatteryState.current`` is **negative while discharging** and NaN
when not measured. Conversions happen only here: :func:`discharge_current_from_battery_state`
and :func:`make_battery_state`.

Unknown values. Message float fields default to 0.0, which would read as a measurement;
:func:`nan_fill` sets every float field (recursively, arrays too) to NaN, and every builder
here starts from a NaN-filled message so a field that is not computed stays NaN.
"""
from __future__ import annotations

import math
import os

from builtin_interfaces.msg import Time
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Header
from uav_prop_msgs.msg import (AerodynamicsState, BatteryCircuitState, EnduranceEstimate, EscState,
                              EstimatorState, FlightCondition, MotorState, PropellerState,
                              PropulsionState)

from ..estimation.input_checks import finite
from ..estimation import results as rs
from ..estimation.samples import (BatterySample, FlightConditionSample, FlightSample,
                                  PropulsionSample)

NAN = math.nan
_FLOAT_TYPES = ("double", "float")


_NAN_PLANS: dict[type, tuple] = {}


def _nan_plan(cls) -> tuple:
    """(float fields, (array field, length) pairs, nested message fields) of a message class,
    computed once per class from its field types (the introspection is the costly part)."""
    plan = _NAN_PLANS.get(cls)
    if plan is None:
        proto = cls()
        floats, arrays, nested = [], [], []
        for name, typ in cls.get_fields_and_field_types().items():
            if typ in _FLOAT_TYPES:
                floats.append(name)
            elif typ.startswith(("double[", "float[", "sequence<double", "sequence<float")):
                arrays.append((name, len(getattr(proto, name))))
            elif hasattr(getattr(proto, name), "get_fields_and_field_types"):
                nested.append(name)
        plan = _NAN_PLANS[cls] = (tuple(floats), tuple(arrays), tuple(nested))
    return plan


def nan_fill(msg):
    """Set every float field of ``msg`` (recursively, arrays too) to NaN; return ``msg``."""
    floats, arrays, nested = _nan_plan(type(msg))
    for name in floats:
        setattr(msg, name, NAN)
    for name, n in arrays:
        setattr(msg, name, [NAN] * n)
    for name in nested:
        nan_fill(getattr(msg, name))
    return msg


_CHECK_FIELDS = os.environ.get("ROS_PYTHON_CHECK_FIELDS", "") == "1"
_FIELDS: dict[type, frozenset] = {}


def new_message(cls, **fields):
    """``cls(**fields)`` without the generated ``__init__`` building (and then discarding) a
    default instance of each nested message (PropulsionState: 13 us of 20). Fields are set
    through the public properties, with the same field checks as the generated constructor
    (``ROS_PYTHON_CHECK_FIELDS``). When not every field is given (e.g. a field was added to
    the .msg), the generic way is taken: a default message, NaN-filled, then ``fields`` set.
    An unknown field raises."""
    names = _FIELDS.get(cls)
    if names is None:
        names = _FIELDS[cls] = frozenset(cls.get_fields_and_field_types())
    if fields.keys() == names:
        m = cls.__new__(cls)
        m._check_fields = _CHECK_FIELDS
    else:
        unknown = fields.keys() - names
        if unknown:
            raise TypeError(f"{cls.__name__}: unknown fields {sorted(unknown)}")
        m = nan_fill(cls())
    for name, value in fields.items():
        setattr(m, name, value)
    return m


def stamp_to_s(stamp) -> float:
    """builtin_interfaces/Time -> seconds (float)."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def s_to_stamp(t_s: float) -> Time:
    """Seconds -> builtin_interfaces/Time (t >= 0; rounded to the nanosecond)."""
    ns = int(round(max(float(t_s), 0.0) * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header_time_s(msg, fallback_s: float) -> float:
    """Header stamp in seconds, or ``fallback_s`` when the stamp is zero (not filled)."""
    h = getattr(msg, "header", None)
    if h is None or (h.stamp.sec == 0 and h.stamp.nanosec == 0):
        return float(fallback_s)
    return stamp_to_s(h.stamp)


def stamp_s_or_nan(msg) -> float:
    """Header stamp in seconds, NaN when the stamp is zero (not filled): the samples' rule."""
    st = msg.header.stamp
    return NAN if st.sec == 0 and st.nanosec == 0 else stamp_to_s(st)


# ----------------------------------------------------------------------------- flight
def flight_sample(msg: FlightCondition) -> FlightConditionSample:
    """The flight condition as sent (the propulsion processor checks it)."""
    return FlightConditionSample(stamp_s_or_nan(msg), msg.airspeed_mps, msg.climb_rate_mps,
                                 msg.altitude_m, msg.air_density_kgpm3, msg.ground_speed_mps,
                                 msg.header.frame_id)


def flight_msg(s: FlightConditionSample) -> FlightCondition:
    return make_flight_condition(s.stamp_s, s.airspeed_mps, s.climb_rate_mps, s.altitude_m,
                                 s.ground_speed_mps, s.air_density_kgpm3, s.frame_id)


def make_flight_condition(t_s: float, airspeed_mps: float, climb_rate_mps: float,
                          altitude_m: float, ground_speed_mps: float = NAN,
                          air_density_kgpm3: float = NAN,
                          frame_id: str = "base_link") -> FlightCondition:
    m = FlightCondition()
    m.header.stamp = s_to_stamp(t_s)
    m.header.frame_id = frame_id
    m.airspeed_mps = float(airspeed_mps)
    m.climb_rate_mps = float(climb_rate_mps)
    m.altitude_m = float(altitude_m)
    m.air_density_kgpm3 = float(air_density_kgpm3)
    m.ground_speed_mps = float(ground_speed_mps)
    return m


# ----------------------------------------------------------------------------- propulsion
def operating_point_to_msg(op, flight_msg: FlightCondition, battery_state=None,
                           circuit=None, battery_measured: bool = False) -> PropulsionState:
    """PropulsionState from a powertrain OperatingPoint (``op`` None: all NaN, invalid).

    ``battery_state``/``circuit`` fill the circuit sub-message (charges, OCV, SOC) when the
    node integrates its own battery; with a measured battery they are left NaN.
    Built directly (every field given, :func:`new_message`): same message as NaN-filling a
    default one and setting the computed fields, at a third of the cost.
    """
    if op is None:
        m = nan_fill(PropulsionState())
        m.header = flight_msg.header
        m.flight = flight_msg
        m.battery_measured = bool(battery_measured)
        m.valid = False
        return m
    a, p, mo, e = op.aero, op.propeller, op.motor, op.esc
    vb, ib, pb = op.battery_voltage_v, op.battery_current_a, op.battery_power_w
    aero = AerodynamicsState(
        air_density_kgpm3=a.density_kgpm3, flight_path_angle_rad=a.gamma_rad, cl=a.cl,
        cd=a.cd, lift_n=a.lift_n, drag_n=a.drag_n, thrust_required_n=a.thrust_required_n)
    prop = PropellerState(
        rpm=p.rpm, advance_ratio=p.advance_ratio, ct=p.ct, cq=p.cq, cp=p.cp,
        thrust_n=p.thrust_n, torque_nm=p.torque_nm, shaft_power_w=p.shaft_power_w,
        efficiency=p.efficiency, saturated=bool(p.saturated), regime=p.regime)
    motor = MotorState(voltage_v=mo.voltage_v, current_a=mo.current_a,
                       power_in_w=mo.power_in_w, power_out_w=mo.power_out_w,
                       efficiency=mo.efficiency)
    esc = EscState(power_setting=e.power_setting, efficiency=e.efficiency,
                   input_voltage_v=vb, input_current_a=e.input_current_a,
                   input_power_w=e.input_power_w)
    if battery_state is not None and circuit is not None:
        b = _circuit_state(circuit, battery_state, vb, ib, pb)
    else:
        b = BatteryCircuitState(terminal_voltage_v=vb, discharge_current_a=ib, power_w=pb,
                                soc=NAN, open_circuit_voltage_v=NAN, qb_c=NAN, qcp_c=NAN,
                                qcs_c=NAN, vcp_v=NAN, vcs_v=NAN)
    return new_message(
        PropulsionState, header=flight_msg.header, flight=flight_msg, aero=aero,
        propeller=prop, motor=motor, esc=esc, battery=b,
        payload_power_w=op.payload_power_w, overall_efficiency=op.overall_efficiency,
        predicted_discharge_current_a=ib, predicted_battery_power_w=pb,
        battery_measured=bool(battery_measured),
        valid=math.isfinite(ib) and math.isfinite(pb) and math.isfinite(vb), status="")


def propulsion_msg(p: rs.PropulsionPrediction, flight_msg: FlightCondition,
                   circuit) -> PropulsionState:
    """The PropulsionState of a prediction for the input ``flight_msg`` (header and flight
    sub-message); ``circuit`` gives the own battery's sub-message when it was used."""
    own = p.battery_state is not None
    m = operating_point_to_msg(p.op, flight_msg, p.battery_state if own else None,
                               circuit if own else None, p.battery_measured)
    m.status = p.status
    return m


def _circuit_state(circuit, x, vt: float, i: float, p: float) -> BatteryCircuitState:
    return fill_circuit_state(BatteryCircuitState(terminal_voltage_v=vt, discharge_current_a=i,
                                                  power_w=p), circuit, x)


def fill_circuit_state(b: BatteryCircuitState, circuit, x) -> BatteryCircuitState:
    """Charges, branch voltages, OCV and SOC of circuit state ``x`` into ``b``."""
    qb, qcp, qcs = float(x[0]), float(x[1]), float(x[2])
    b.qb_c, b.qcp_c, b.qcs_c = qb, qcp, qcs
    b.soc = circuit.soc(x)
    b.open_circuit_voltage_v = circuit.open_circuit_voltage_v(x)
    b.vcp_v, b.vcs_v = circuit.branch_voltages_v(x)
    return b


# ----------------------------------------------------------------------------- battery
def discharge_current_from_battery_state(msg: BatteryState) -> float:
    """BatteryState.current (negative discharging, NaN unknown) -> positive discharging."""
    i = float(msg.current)
    return -i if math.isfinite(i) else NAN


def make_battery_state(t_s: float, voltage_v: float, discharge_current_a: float = NAN,
                       soc: float = NAN, capacity_ah: float = NAN,
                       design_capacity_ah: float = NAN, cells: int = 0,
                       present: bool = True, frame_id: str = "battery",
                       location: str = "", serial_number: str = "") -> BatteryState:
    """A standard sensor_msgs/BatteryState (ROS sign: current negative while discharging).

    ``percentage`` is SOC in [0, 1] (clipped; NaN if unknown), ``charge`` = SOC x capacity [Ah].
    """
    m = BatteryState()
    m.header.stamp = s_to_stamp(t_s)
    m.header.frame_id = frame_id
    m.voltage = float(voltage_v)
    m.temperature = NAN
    m.current = -float(discharge_current_a) if math.isfinite(discharge_current_a) else NAN
    socc = min(max(float(soc), 0.0), 1.0) if math.isfinite(soc) else NAN
    m.percentage = socc
    m.capacity = float(capacity_ah)
    m.design_capacity = float(design_capacity_ah)
    m.charge = socc * capacity_ah if finite(socc, capacity_ah) else NAN
    m.power_supply_status = BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
    m.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN
    m.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_LIPO
    m.present = bool(present)
    m.cell_voltage = [NAN] * int(cells)
    m.cell_temperature = [NAN] * int(cells)
    m.location = location
    m.serial_number = serial_number
    return m


# ----------------------------------------------------------------------------- estimator
def battery_sample(msg: BatteryState) -> BatterySample:
    """The reading as sent (ROS sign: current negative discharging, NaN not measured)."""
    return BatterySample(stamp_s_or_nan(msg), msg.voltage, msg.current, msg.present,
                         msg.serial_number, tuple(msg.cell_voltage))


def propulsion_sample(msg: PropulsionState) -> PropulsionSample:
    f = msg.flight
    return PropulsionSample(stamp_s_or_nan(msg), msg.valid, msg.predicted_discharge_current_a,
                            msg.predicted_battery_power_w,
                            FlightSample(f.airspeed_mps, f.climb_rate_mps, f.altitude_m,
                                         f.ground_speed_mps), msg.status)


def estimator_state_msg(r: rs.FilterState) -> EstimatorState:
    """Built directly (:func:`new_message`, every field given)."""
    return new_message(
        EstimatorState, header=Header(stamp=s_to_stamp(r.stamp_s), frame_id=r.frame_id),
        qb_c=r.qb_c, qcp_c=r.qcp_c, qcs_c=r.qcs_c, covariance=r.covariance,
        capacity_ah=r.capacity_ah, resistance_scale=r.resistance_scale,
        measured_voltage_v=r.measured_voltage_v, predicted_voltage_v=r.predicted_voltage_v,
        innovation_v=r.innovation_v, innovation_std_v=r.innovation_std_v, nis=r.nis,
        discharge_current_a=r.discharge_current_a, current_source=r.current_source,
        updates=r.updates, rejected=r.rejected)


def endurance_msg(r: rs.Endurance) -> EnduranceEstimate:
    return new_message(
        EnduranceEstimate, header=Header(stamp=s_to_stamp(r.stamp_s), frame_id=r.frame_id),
        soc=r.soc, soc_std=r.soc_std, endurance_s=r.endurance_s,
        endurance_lower_s=r.endurance_lower_s, endurance_upper_s=r.endurance_upper_s,
        range_m=r.range_m, range_lower_m=r.range_lower_m, range_upper_m=r.range_upper_m,
        speed_mps=r.speed_mps, power_draw_w=r.power_draw_w, reserve_soc=r.reserve_soc,
        bound_sigma=r.bound_sigma, valid=r.valid, status=r.status, status_text=r.status_text,
        limit=r.limit, forecast=r.forecast)


def battery_estimate_msg(r: rs.BatteryStateEstimate) -> BatteryState:
    return make_battery_state(r.stamp_s, r.voltage_v, r.discharge_current_a, r.soc,
                              r.capacity_ah, r.design_capacity_ah, r.cells_series,
                              frame_id=r.frame_id, location=r.location)
