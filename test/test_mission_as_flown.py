"""Issue 24 item 2 follow-ups: the live bridge and the .tlog importer build the mission plan
with what the autopilot says (HEARTBEAT vehicle type -> hovers, MISSION_CURRENT -> the plan's
start, PARAM_VALUE MIS_OPTIONS -> continue after a landing)."""
import math
import os
import struct

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from test_mavlink_core import run_exchange  # noqa: E402
from uav_prop_model.autopilot.bridge_core import BridgeConfig, BridgeCore, PlanOut  # noqa: E402
from uav_prop_model.autopilot.mission_legs import KIND_LAND, KIND_LOITER  # noqa: E402
from uav_prop_model.bench.scripted_autopilot import HOME, Profile, ScriptedAutopilot  # noqa: E402

LAT, LON, ALT = HOME
MISSION = [dict(command=16, frame=0, x=LAT, y=LON, z=ALT),                 # 0 home
           dict(command=22, frame=3, z=30.0),                              # 1 takeoff
           dict(command=93, frame=2, param1=20.0),                         # 2 NAV_DELAY 20 s
           dict(command=16, frame=3, x=LAT + 0.002, y=LON, z=30.0),        # 3 waypoint
           dict(command=21, frame=3, x=LAT + 0.002, y=LON, z=0.0),         # 4 LAND (stops)
           dict(command=22, frame=3, z=40.0),                              # 5 takeoff
           dict(command=16, frame=3, x=LAT, y=LON, z=40.0),                # 6 waypoint
           dict(command=21, frame=3, x=LAT, y=LON, z=0.0)]                 # 7 LAND


def quad(mis_options=None):
    ap = ScriptedAutopilot("ardupilot", Profile.from_mission("docile", 60.0),
                           mission=MISSION, fixed_wing=False)
    if mis_options is not None:
        ap.params["MIS_OPTIONS"] = float(mis_options)
    return ap


def test_a_quadrotor_bridge_plans_the_nav_delay_as_a_hover_at_zero_airspeed():
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    run_exchange(quad(), core, 4.0)
    legs = core.plan.legs
    delay = [leg for leg in legs if leg.autopilot_item_index == 2]
    assert len(delay) == 1 and delay[0].kind == KIND_LOITER
    assert delay[0].airspeed_mps == 0.0 and math.isnan(delay[0].turn_radius_m)
    assert legs[0].airspeed_mps == 5.0                 # WPNAV_SPEED 500 cm/s
    assert legs[-1].kind == KIND_LAND and legs[-1].autopilot_item_index == 4   # LAND stops


def test_the_bridge_asks_for_mis_options_and_continues_after_the_landing():
    ap = quad(mis_options=4)
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    run_exchange(ap, core, 4.0)
    assert "PARAM_REQUEST_READ" in ap.requests
    assert core.plan.legs[-1].autopilot_item_index == 7
    assert any("MIS_OPTIONS bit 2" in n for n in core.plan.notes)


def test_mission_current_moves_the_plans_start_past_a_stopping_land():
    ap = quad()
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    run_exchange(ap, core, 4.0)
    assert core.plan.legs[-1].autopilot_item_index == 4
    ap.mission_current = 3                  # within the plan: only the active leg moves
    outs = run_exchange(ap, core, 1.5, t0=4.0)
    assert core.plan.legs[-1].autopilot_item_index == 4 and core.plan.active_leg > 0
    ap.mission_current = 5                  # re-armed after the landing: the rest is flown
    outs = run_exchange(ap, core, 1.5, t0=5.5)
    plans = [o for o in outs if isinstance(o, PlanOut)]
    assert plans and plans[-1].legs[0].autopilot_item_index == 5
    assert plans[-1].legs[-1].autopilot_item_index == 7 and plans[-1].active_leg == 0


def test_a_mission_downloaded_mid_flight_starts_at_the_current_item():
    ap = quad()
    ap.mission_current = 3
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    run_exchange(ap, core, 4.0)
    assert core.plan.legs[0].autopilot_item_index == 3 and core.plan.active_leg == 0


@pytest.mark.parametrize("mis_options", [4, None])
def test_tlog_of_a_quadrotor_gives_the_hover_the_start_and_mis_options(tmp_path, mis_options):
    """A .tlog (8-byte big-endian microseconds + packet) of a quadrotor: the autopilot tells
    MIS_OPTIONS (PARAM_VALUE), a ground station uploads the mission at item 0, the autopilot
    later flies item 5 (past the first LAND)."""
    pytest.importorskip("rclpy")
    from test_mavlink_import import read_bag
    from uav_prop_model.bags import mavlog
    ap = quad()
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    t0 = 1.7e9
    with open(tmp_path / "q.tlog", "wb") as f:
        def rec(t, msg, enc):
            f.write(struct.pack(">Q", int((t0 + t) * 1e6)) + msg.pack(enc))

        for k in range(500):
            t = k * 0.01
            ap.mission_current = 5 if k >= 300 else 0
            for m in ap.stream(t):
                rec(t, m, ap.mav)
            if k == 50 and mis_options is not None:
                rec(t, ap.mav.param_value_encode(b"MIS_OPTIONS", float(mis_options),
                                                 mav.MAV_PARAM_TYPE_INT16, 900, 5), ap.mav)
            if k == 200:
                rec(t, gcs.mission_count_encode(1, 1, len(MISSION), 0), gcs)
                for i, it in enumerate(MISSION):
                    rec(t, gcs.mission_item_int_encode(
                        1, 1, i, it["frame"], it["command"], 0, 1, it.get("param1", 0.0), 0,
                        0, 0, int(it.get("x", 0) * 1e7), int(it.get("y", 0) * 1e7), it.get("z", 0.0),
                        0), gcs)
                rec(t, ap.mav.mission_ack_encode(255, 190, 0, 0), ap.mav)
    assert mavlog.main([str(tmp_path / "q.tlog"), "--out", str(tmp_path / "bag")]) == 0
    plans = [m for _, m in read_bag(tmp_path / "bag")["/uav_prop/mission_plan"]]
    first, last = plans[0], plans[-1]
    hover = [leg for leg in first.legs if leg.autopilot_item_index == 2]
    assert len(hover) == 1 and hover[0].airspeed_mps == 0.0
    if mis_options:                    # continues after the landing: one plan, leg moves on
        assert first.legs[-1].autopilot_item_index == 7
        assert [g.autopilot_item_index for g in last.legs] == \
            [g.autopilot_item_index for g in first.legs]
        assert last.legs[last.active_leg].autopilot_item_index == 5
    else:                              # stops at the LAND; item 5 later: rebuilt from there
        assert first.legs[-1].autopilot_item_index == 4
        assert last.legs[0].autopilot_item_index == 5 and last.active_leg == 0
        assert last.legs[-1].autopilot_item_index == 7
