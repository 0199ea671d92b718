"""Every custom message travels through rclpy/DDS between two nodes and arrives intact."""
import math
import time

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy

from uav_prop_msgs import msg as M

ALL_TYPES = [M.FlightCondition, M.AerodynamicsState, M.PropellerState, M.MotorState, M.EscState,
             M.BatteryCircuitState, M.PropulsionState, M.EnduranceEstimate, M.EstimatorState]


def _filled(cls):
    """An instance whose every float field holds a distinct value, recursively."""
    m = cls()
    counter = [1.25]
    def fill(obj):
        for name, typ in obj.get_fields_and_field_types().items():
            val = getattr(obj, name)
            if typ == "double":
                counter[0] += 1.0
                setattr(obj, name, counter[0])
            elif typ.startswith("double["):
                setattr(obj, name, [counter[0] + k for k in range(len(val))])
            elif typ == "string":
                setattr(obj, name, f"{name}-ok")
            elif typ == "boolean":
                setattr(obj, name, True)
            elif hasattr(val, "get_fields_and_field_types"):
                fill(val)
    fill(m)
    if hasattr(m, "header"):
        m.header.frame_id = "base_link"
        m.header.stamp.sec = 42
    return m


@pytest.mark.parametrize("cls", ALL_TYPES, ids=lambda c: c.__name__)
def test_message_round_trip_between_two_nodes(rclpy_context, cls):
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub_node = rclpy.create_node("roundtrip_pub", context=rclpy_context)
    sub_node = rclpy.create_node("roundtrip_sub", context=rclpy_context)
    topic = f"/test_roundtrip/{cls.__name__}"
    received = []
    sub_node.create_subscription(cls, topic, received.append, qos)
    pub = pub_node.create_publisher(cls, topic, qos)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(pub_node)
    executor.add_node(sub_node)
    sent = _filled(cls)
    deadline = time.monotonic() + 10.0
    try:
        while not received and time.monotonic() < deadline:
            pub.publish(sent)
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()
        pub_node.destroy_node()
        sub_node.destroy_node()
    assert received, f"{cls.__name__} was not received within 10 s"
    assert received[0] == sent


def test_default_messages_have_documented_units():
    """Every float field name carries a unit suffix or is a dimensionless coefficient."""
    dimensionless = {"cl", "cd", "ct", "cq", "cp", "advance_ratio", "efficiency", "soc", "soc_std",
                     "power_setting", "overall_efficiency", "reserve_soc", "bound_sigma",
                     "resistance_scale", "nis", "covariance"}
    units = ("_mps", "_m", "_s", "_n", "_nm", "_w", "_v", "_a", "_c", "_kgpm3", "_rad", "_ah", "rpm")
    for cls in ALL_TYPES:
        for name, typ in cls.get_fields_and_field_types().items():
            if typ.startswith("double"):
                assert name in dimensionless or name.endswith(units), f"{cls.__name__}.{name}"
