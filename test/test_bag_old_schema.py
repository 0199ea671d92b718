"""A bag recorded with an older definition of a uav_prop_msgs type (bags/schema.py): before
MissionLeg had ``turn_radius_m``. Its plan is read with the bag's own definition and carried
into the current type by field name -- not parsed shifted into wrong numbers -- and the run
says so."""
import math

import pytest

pytest.importorskip("rclpy")
from uav_prop_model.bags.io import BagReader, deserialize  # noqa: E402

OLD_LEG = """uint8 KIND_CRUISE=0
uint8 KIND_CLIMB=1
uint8 KIND_LOITER=2
uint8 KIND_LAND=3
uint8 kind
float64 airspeed_mps
float64 target_altitude_m
float64 climb_rate_mps
float64 length_m
float64 duration_s
float64 wind_north_mps
float64 wind_east_mps
float64 payload_power_w
float64 latitude_deg
float64 longitude_deg
int32 autopilot_item_index
"""
PLAN = """std_msgs/Header header
string name
uav_prop_msgs/MissionLeg[] legs
int32 active_leg
float64 active_leg_elapsed_s
float64 reserve_soc
"""
TOPIC = "/uav_prop/mission_plan"


def old_plan_bag(path):
    """A bag of two plans written with the old MissionLeg (rosbags, its own typestore)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    store.register({**get_types_from_msg(OLD_LEG, "uav_prop_msgs/msg/MissionLeg"),
                    **get_types_from_msg(PLAN, "uav_prop_msgs/msg/MissionPlan")})
    Leg, Plan = store.types["uav_prop_msgs/msg/MissionLeg"], store.types[
        "uav_prop_msgs/msg/MissionPlan"]
    Header, Time = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    with Writer(path, version=9) as w:
        conn = w.add_connection(TOPIC, "uav_prop_msgs/msg/MissionPlan", typestore=store)
        for k in range(2):
            legs = [Leg(kind=0, airspeed_mps=15.0 + k, target_altitude_m=100.0,
                        climb_rate_mps=math.nan, length_m=800.0, duration_s=math.nan,
                        wind_north_mps=math.nan, wind_east_mps=math.nan, payload_power_w=5.0,
                        latitude_deg=52.0, longitude_deg=4.0, autopilot_item_index=k),
                    Leg(kind=2, airspeed_mps=14.0, target_altitude_m=120.0,
                        climb_rate_mps=math.nan, length_m=math.nan, duration_s=60.0,
                        wind_north_mps=math.nan, wind_east_mps=math.nan, payload_power_w=0.0,
                        latitude_deg=52.001, longitude_deg=4.002, autopilot_item_index=7)]
            msg = Plan(header=Header(stamp=Time(sec=10 + k, nanosec=0), frame_id="map"),
                       name="old", legs=legs, active_leg=1, active_leg_elapsed_s=3.5,
                       reserve_soc=0.2)
            w.write(conn, (10 + k) * 10**9, store.serialize_cdr(msg, conn.msgtype))
    return path


def test_an_old_plan_is_read_with_its_own_definition(tmp_path):
    bag = old_plan_bag(tmp_path / "old")
    with BagReader(bag) as r:
        assert "MissionLeg (turn_radius_m at the default)" in r.schema_notes[TOPIC]
        msgs = [deserialize(m.data, m.msgtype) for m in r.messages([TOPIC])]
    assert len(msgs) == 2
    p = msgs[1]
    assert p.name == "old" and p.active_leg == 1 and p.active_leg_elapsed_s == 3.5
    assert p.reserve_soc == 0.2 and p.header.stamp.sec == 11
    a, b = p.legs
    assert (a.airspeed_mps, a.length_m, a.payload_power_w, a.autopilot_item_index) == \
        (16.0, 800.0, 5.0, 1)
    assert (b.kind, b.duration_s, b.latitude_deg, b.autopilot_item_index) == (2, 60.0, 52.001, 7)
    assert b.turn_radius_m == 0.0               # not in the old definition: the default


def test_a_current_bag_needs_no_migration(tmp_path):
    with BagReader("bags/docile") as r:
        assert r.schema_notes == {}
