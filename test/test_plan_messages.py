"""A plan through uav_prop_msgs/MissionPlan keeps what the forecast needs of each leg, the
loiter's turn radius included (issue 24 item 2: the load factor of a banked loiter was in the
core's legs but lost on the topic, so a plan from the bridge or a bag forecast level flight)."""
import math

import pytest

pytest.importorskip("rclpy")
from uav_prop_model.autopilot.bridge_plan import PlanOut  # noqa: E402
from uav_prop_model.forecast.plan import KIND_CRUISE, KIND_LOITER, Leg, Plan, resolve  # noqa: E402
from uav_prop_model.ros.forecast_io import plan_sample, plan_to_msg  # noqa: E402
from uav_prop_model.ros.mavlink_bridge_node import plan_msg  # noqa: E402

LEGS = (Leg(KIND_CRUISE, 15.0, length_m=800.0, latitude_deg=52.0, longitude_deg=4.0),
        Leg(KIND_LOITER, 15.0, duration_s=120.0, latitude_deg=52.0, longitude_deg=4.0,
            turn_radius_m=40.0, autopilot_item_index=3))


def test_the_turn_radius_survives_the_plan_topic():
    for msg in (plan_to_msg(Plan("p", LEGS, 0.2), 10.0, 0, 0.0),
                plan_msg(PlanOut(10.0, "autopilot", list(LEGS), 0, []))):
        assert [m.turn_radius_m for m in msg.legs][1] == 40.0
        legs = plan_sample(msg).plan.legs
        assert math.isnan(legs[0].turn_radius_m) and legs[1].turn_radius_m == 40.0
        banked = resolve(Plan("p", legs), 0, 0.0, 100.0)[1]
        assert banked.bank_angle_rad > 0.3       # tan(phi) = v^2 / (g r) = 0.57 at 15 m/s, 40 m


def test_a_plan_message_without_a_radius_flies_straight():
    """A third party's MissionPlan leaves the field at its default 0: no turn, no bank."""
    msg = plan_to_msg(Plan("p", LEGS, 0.2), 10.0, 0, 0.0)
    msg.legs[1].turn_radius_m = 0.0
    banked = resolve(Plan("p", plan_sample(msg).plan.legs), 0, 0.0, 100.0)[1]
    assert banked.bank_angle_rad == 0.0
