"""Mission items -> legs the way the autopilot flies them (issue 24 item 2), ROS-free."""
import math

import pytest

from uav_prop_model.autopilot.decode import Home
from uav_prop_model.autopilot.mission_legs import active_leg, legs_from_items
from uav_prop_model.autopilot.mission_sync import MissionItem
from uav_prop_model.config import shared_data
from uav_prop_model.forecast.plan import (KIND_CLIMB, KIND_CRUISE, KIND_LAND, KIND_LOITER, Leg,
                                          Plan, PlanProgress, resolve)

HOME = Home(52.0, 4.0, 10.0)
LOG = shared_data("autopilot", "ardupilot_copter_2023-07-06_10-12-18.bin")


def item(seq, cmd, p1=0.0, p2=0.0, p3=0.0, p4=0.0, lat=0.0, lon=0.0, z=0.0, frame=3):
    return MissionItem(seq, frame, cmd, 0, 1, p1, p2, p3, p4, lat, lon, z)


def home_item():
    return item(0, 16, lat=HOME.latitude_deg, lon=HOME.longitude_deg, z=HOME.altitude_m,
                frame=0)


def plan_of(items, **kw):
    return legs_from_items(items, "ardupilot", HOME, 15.0, **kw)


def test_nav_delay_is_a_timed_hold():
    p = plan_of([home_item(), item(1, 22, z=30.0), item(2, 93, p1=60.0)])
    assert [leg.kind for leg in p.legs] == [KIND_CLIMB, KIND_LOITER]
    assert p.legs[1].duration_s == 60.0 and p.legs[1].autopilot_item_index == 2
    assert p.legs[1].target_altitude_m == pytest.approx(40.0)


def test_nav_delay_until_a_time_of_day_is_said():
    p = plan_of([home_item(), item(1, 22, z=30.0), item(2, 93, p1=-1.0, p2=12.0)])
    assert any("item 2" in n and "time of day" in n for n in p.notes)


def test_do_jump_is_expanded_with_its_repeat_count():
    items = [home_item(), item(1, 22, z=30.0),
             item(2, 16, lat=52.001, lon=4.0, z=30.0), item(3, 16, lat=52.002, lon=4.0, z=30.0),
             item(4, 177, p1=2, p2=2), item(5, 21)]
    p = plan_of(items)
    assert [leg.autopilot_item_index for leg in p.legs] == [1, 2, 3, 2, 3, 2, 3, 5]
    assert p.legs[3].length_m == pytest.approx(111.2, rel=1e-2)   # from item 3 back to 2


def test_infinite_do_jump_is_bounded_and_said():
    items = [home_item(), item(1, 22, z=30.0), item(2, 16, lat=52.001, lon=4.0, z=30.0),
             item(3, 16, lat=52.002, lon=4.0, z=30.0), item(4, 177, p1=2, p2=-1)]
    p = plan_of(items, max_legs=50)
    assert len(p.legs) == 50
    assert any("item 4" in n and "forever" in n for n in p.notes)


def test_do_change_speed_and_acceptance_radius():
    items = [home_item(), item(1, 22, z=30.0), item(2, 178, p1=0, p2=9.0),
             item(3, 16, p2=20.0, lat=52.001, lon=4.0, z=30.0)]
    p = plan_of(items)
    assert p.legs[1].airspeed_mps == 9.0
    assert p.legs[1].length_m == pytest.approx(111.2 - 20.0, rel=1e-2)


def test_loiter_kinds_carry_their_turn_radius():
    items = [home_item(), item(1, 22, z=30.0),
             item(2, 18, p1=2.0, p3=50.0), item(3, 19, p1=30.0, p3=-60.0), item(4, 17)]
    p = plan_of(items, default_loiter_radius_m=70.0)
    loiters = [leg for leg in p.legs if leg.kind == KIND_LOITER]
    assert [leg.turn_radius_m for leg in loiters] == [50.0, 60.0, 70.0]
    assert loiters[0].duration_s == pytest.approx(2 * 2 * math.pi * 50.0 / 15.0)
    assert loiters[1].duration_s == 30.0 and math.isinf(loiters[2].duration_s)


def test_a_multirotor_holds_position_on_a_timed_loiter():
    p = plan_of([home_item(), item(1, 22, z=30.0), item(2, 19, p1=30.0)], hovers=True)
    assert math.isnan(p.legs[1].turn_radius_m)


def test_rtl_ends_the_mission_and_names_what_follows():
    items = [home_item(), item(1, 22, z=30.0), item(2, 16, lat=52.001, lon=4.0, z=30.0),
             item(3, 20), item(4, 16, lat=52.002, lon=4.0, z=30.0)]
    p = plan_of(items)
    assert [leg.kind for leg in p.legs] == [KIND_CLIMB, KIND_CRUISE, KIND_CRUISE, KIND_LAND]
    assert any("item 4" in n for n in p.notes)


def test_vtol_transition_and_unknown_items_are_named():
    items = [home_item(), item(1, 84, z=30.0), item(2, 3000, p1=4), item(3, 4242),
             item(4, 16, lat=52.001, lon=4.0, z=30.0)]
    p = plan_of(items)
    assert any("item 2" in n and "fixed-wing" in n for n in p.notes)
    assert any("item 3" in n and "4242" in n for n in p.notes)


def test_active_leg_prefers_the_exact_item():
    legs = [Leg(KIND_CRUISE, autopilot_item_index=i) for i in (11, 16, 17, 8, 9, 10)]
    assert active_leg(legs, 9) == 4 and active_leg(legs, 16) == 1


def _shared_items():
    mavutil = pytest.importorskip("pymavlink.mavutil")
    if not LOG.exists():
        pytest.skip(f"shared log not found: {LOG}")
    m = mavutil.mavlink_connection(str(LOG))
    cmds = {}
    while True:
        r = m.recv_match(type="CMD")
        if r is None or len(cmds) == r.CTot:
            break
        cmds[r.CNum] = MissionItem(r.CNum, r.Frame, r.CId, 0, 1, r.Prm1, r.Prm2, r.Prm3,
                                   r.Prm4, r.Lat, r.Lng, r.Alt)
    return [cmds[k] for k in sorted(cmds)]


def test_shared_arducopter_mission_stops_at_its_first_land():
    """MIS_OPTIONS 0 (as in the log): ArduCopter disarms when the LAND at item 1 completes;
    the items after it are named, not silently dropped."""
    items = _shared_items()
    assert len(items) == 21
    p = legs_from_items(items, "ardupilot", None, 4.0, hovers=True)
    assert [(leg.kind, leg.autopilot_item_index) for leg in p.legs] == [(KIND_LAND, 1)]
    assert any("item 1" in n and "2-20" in n and "MIS_OPTIONS" in n for n in p.notes)


def test_shared_arducopter_mission_continued_after_land():
    """MIS_OPTIONS bit 2 and a TAKEOFF next: the mission goes on; NAV_DELAY is a timed hold;
    the DO_JUMP at 12 (to 16, x1) and at 20 (to 8, x1) are flown; the LAND at item 4 is
    followed by a WAYPOINT, so the mission stops there."""
    items = _shared_items()
    p = legs_from_items(items, "ardupilot", None, 4.0, hovers=True, continue_after_land=True)
    seq = [leg.autopilot_item_index for leg in p.legs]
    assert seq == [1, 2, 3, 4]
    assert p.legs[2].kind == KIND_LOITER and p.legs[2].duration_s == 60.0
    assert any("item 4" in n and "5-20" in n for n in p.notes)
    # from the current item 5 on (a re-arm after item 4): jumps expanded
    p = legs_from_items(items, "ardupilot", None, 4.0, hovers=True, continue_after_land=True,
                        current_item=5)
    seq = [leg.autopilot_item_index for leg in p.legs]
    assert seq == [5, 6, 7, 8, 9, 10]
    p = legs_from_items(items, "ardupilot", None, 4.0, hovers=True, continue_after_land=True,
                        current_item=11)
    seq = [leg.autopilot_item_index for leg in p.legs]
    # 11, jump to 16 (x1), 16 17 18(LAND, next nav is a WAYPOINT: stop)
    assert seq == [11, 16, 17, 18]
    assert [p.legs[i].kind for i in (2, 3)] == [KIND_LOITER, KIND_LAND]


def test_a_loiter_turn_raises_the_power_by_the_load_factor():
    from uav_prop_model.propulsion.aerodynamics import G0_MPS2, coordinated_turn_bank_rad
    v, r = 15.0, 40.0
    phi = coordinated_turn_bank_rad(v, r)
    assert math.tan(phi) == pytest.approx(v * v / (G0_MPS2 * r))
    plan = Plan("p", (Leg(KIND_LOITER, v, duration_s=60.0, turn_radius_m=r),))
    tl = resolve(plan, 0, 0.0, 100.0)[0]
    assert tl.bank_angle_rad == pytest.approx(phi)
    from uav_prop_model.propulsion.aerodynamics import Aircraft
    ac = Aircraft.from_yaml()
    level, turn = ac.evaluate(v), ac.evaluate(v, bank_angle_rad=tl.bank_angle_rad)
    assert turn.lift_n / level.lift_n == pytest.approx(1.0 / math.cos(phi))
    from uav_prop_model.forecast.power_model import PowerModel
    from uav_prop_model.propulsion.powertrain import Powertrain
    pm = PowerModel(Powertrain.from_config())
    p0 = pm.battery_power_w(v, 0.0, 100.0, 0.8)
    p1 = pm.battery_power_w(v, 0.0, 100.0, 0.8, bank_angle_rad=phi)
    assert p1 > p0 * 1.01


def test_plan_progress_clear_forgets_the_items():
    plan = Plan("p", (Leg(KIND_LOITER, 15.0, duration_s=60.0, autopilot_item_index=4),
                      Leg(KIND_LOITER, 15.0, duration_s=60.0, autopilot_item_index=5)))
    pr = PlanProgress()
    pr.set_plan(plan, 0, 0.0, 0.0, 100.0)
    pr.clear()
    assert pr._leg_by_item == {}


def test_a_multirotor_hover_is_planned_at_zero_airspeed():
    """Issue 24 item 2: NAV_DELAY / a timed loiter on a multirotor is a hover: 0 m/s, also
    after resolve (airspeed 0 is not 'use the default' for a vehicle that hovers)."""
    from uav_prop_model.forecast.plan import PlanDefaults
    p = plan_of([home_item(), item(1, 22, z=30.0), item(2, 93, p1=20.0), item(3, 19, p1=30.0),
                 item(4, 18, p1=2.0, p3=30.0)], hovers=True)
    hover = [leg for leg in p.legs if leg.kind == KIND_LOITER and math.isnan(leg.turn_radius_m)]
    assert len(hover) == 2 and all(leg.airspeed_mps == 0.0 for leg in hover)
    assert p.legs[-1].airspeed_mps == 15.0                      # LOITER_TURNS circles
    timed = resolve(Plan("p", tuple(p.legs)), 0, 0.0, 488.0,
                    defaults=PlanDefaults(hovers=True))
    hovering = [i for i, leg in enumerate(p.legs) if leg in hover]
    assert [timed[i].airspeed_mps for i in hovering] == [0.0, 0.0]
    assert timed[-1].airspeed_mps == 15.0
    assert timed[1].duration_s == 20.0 and timed[1].bank_angle_rad == 0.0


def test_a_fixed_wing_zero_airspeed_leg_still_means_the_default():
    from uav_prop_model.forecast.plan import PlanDefaults
    p = plan_of([home_item(), item(1, 22, z=30.0), item(2, 93, p1=20.0)])
    assert p.legs[1].airspeed_mps == 15.0                       # a circle at cruise
    plan = Plan("p", (Leg(KIND_LOITER, 0.0, duration_s=60.0),))
    assert resolve(plan, 0, 0.0, 100.0)[0].airspeed_mps == 14.0
    assert resolve(plan, 0, 0.0, 100.0, defaults=PlanDefaults(hovers=True)
                   )[0].airspeed_mps == 0.0


def test_the_forecast_of_a_rotorcraft_plans_hovers_at_zero():
    from uav_prop_model.forecast.processor import ForecastProcessor

    class Hovering:
        hovers = True

    assert ForecastProcessor(Hovering()).defaults.hovers
    assert not ForecastProcessor(object()).defaults.hovers
