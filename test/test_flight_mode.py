"""The autopilot's flight mode decides which plan is the flight ahead (autopilot.flight_mode):
the mission only while it is flown (AUTO / Mission), a return home in RTL, a landing here in
LAND, no plan in LOITER or a manual mode; the live bridge and the .tlog importer read it from
HEARTBEAT, the DataFlash importer from MODE / ARM records. Before, the downloaded mission was
forecast as flown whatever the autopilot did (the shared ArduCopter log: LOITER and RTL,
forecast as its one LAND leg)."""
import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from test_mavlink_core import run_exchange  # noqa: E402
from test_mission_as_flown import quad  # noqa: E402
from uav_prop_model.autopilot.bridge_core import BridgeConfig, BridgeCore, PlanOut  # noqa: E402
from uav_prop_model.autopilot.decode import Home  # noqa: E402
from uav_prop_model.autopilot.flight_mode import (FlightMode, ModePlans,  # noqa: E402
                                                  flight_mode)
from uav_prop_model.autopilot.mission_legs import (KIND_CRUISE, KIND_LAND,  # noqa: E402
                                                   ground_distance_m)

PX4_AUTO = 4 << 16


@pytest.mark.parametrize("flavour,fixed_wing,number,name,kind", [
    ("ardupilot", False, 3, "AUTO", "mission"), ("ardupilot", False, 5, "LOITER", "other"),
    ("ardupilot", False, 6, "RTL", "return"), ("ardupilot", False, 9, "LAND", "land"),
    ("ardupilot", False, 16, "POSHOLD", "other"), ("ardupilot", True, 10, "AUTO", "mission"),
    ("ardupilot", True, 12, "LOITER", "other"), ("ardupilot", True, 21, "QRTL", "return"),
    ("ardupilot", True, 6, "FBWB", "other"), ("ardupilot", False, 99, "mode 99", "unknown"),
    ("px4", False, PX4_AUTO | 4 << 24, "AUTO_MISSION", "mission"),
    ("px4", False, PX4_AUTO | 5 << 24, "AUTO_RTL", "return"),
    ("px4", False, PX4_AUTO | 3 << 24, "AUTO_LOITER", "other"),
    ("px4", True, 3 << 16, "POSCTL", "other"), ("generic", False, 3, "", "unknown")])
def test_custom_mode_numbers_are_the_autopilots_modes(flavour, fixed_wing, number, name, kind):
    assert flight_mode(flavour, fixed_wing, number) == FlightMode(name, kind)


HOME = Home(47.0, 8.0, 400.0)
HERE = (47.001, 8.0, 450.0)
MISSION = PlanOut(0.0, "autopilot", [], 0)


def _modes(mode, armed=True, hovers=True):
    m = ModePlans()
    assert m.mission(MISSION) == [MISSION]          # mode unknown: the mission is flown
    return m, m.on_mode(flight_mode("ardupilot", not hovers, mode), armed, 5.0, HERE, HOME,
                        12.0, hovers)


def test_a_return_flies_home_from_here_and_lands_a_multirotor_not_a_plane():
    _, [rtl] = _modes(6)
    assert rtl.name == "autopilot RTL" and rtl.active_leg == 0
    assert [leg.kind for leg in rtl.legs] == [KIND_CRUISE, KIND_LAND]
    assert rtl.legs[0].length_m == pytest.approx(ground_distance_m(47.001, 8.0, 47.0, 8.0))
    assert rtl.legs[0].airspeed_mps == 12.0 and rtl.legs[0].target_altitude_m == 450.0
    _, [plane] = _modes(11, hovers=False)
    assert [leg.kind for leg in plane.legs] == [KIND_CRUISE]      # it loiters at home
    _, [qrtl] = _modes(21, hovers=False)
    assert [leg.kind for leg in qrtl.legs] == [KIND_CRUISE, KIND_LAND]


def test_loiter_has_no_plan_and_auto_brings_the_mission_back():
    m, [held] = _modes(5)
    assert held.legs == [] and held.name == "autopilot LOITER"
    assert "not being flown" in held.notes[0]
    assert m.mission(PlanOut(6.0, "autopilot", [], 1)) == []     # held back, kept
    [back] = m.on_mode(flight_mode("ardupilot", False, 3), True, 9.0, HERE, HOME, 12.0, True)
    assert back.t_s == 9.0 and back.active_leg == 1 and math.isnan(back.active_leg_elapsed_s)
    assert m.on_mode(flight_mode("ardupilot", False, 3), True, 10.0, HERE, HOME, 12.0,
                     True) == []                                   # no change: nothing sent


def test_a_disarmed_vehicle_keeps_the_mission_and_land_lands_here():
    assert _modes(5, armed=False)[1] == []          # the pre-flight view: the mission
    _, [land] = _modes(9)
    assert [leg.kind for leg in land.legs] == [KIND_LAND]
    assert (land.legs[0].latitude_deg, land.legs[0].longitude_deg) == HERE[:2]


def test_the_bridge_publishes_the_plan_of_the_heartbeats_mode():
    ap = quad()
    ap.custom_mode = 3                              # AUTO
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    outs = run_exchange(ap, core, 4.0)
    plans = [o for o in outs if isinstance(o, PlanOut)]
    assert plans and plans[-1].name == "autopilot" and plans[-1].legs
    ap.custom_mode = 5                              # LOITER
    plans = [o for o in run_exchange(ap, core, 2.0, t0=4.0) if isinstance(o, PlanOut)]
    assert [(p.name, len(p.legs)) for p in plans] == [("autopilot LOITER", 0)]
    diag = [d for d in core.diagnostics(6.0) if d.name == "mission"][0]
    assert "not flown (LOITER)" in diag.message and diag.values["mission_flown"] is False
    ap.custom_mode = 6                              # RTL: from where the vehicle is
    plans = [o for o in run_exchange(ap, core, 2.0, t0=6.0) if isinstance(o, PlanOut)]
    assert [p.name for p in plans] == ["autopilot RTL"]
    lat, lon, _ = core.position
    home = core.home
    assert plans[0].legs[0].length_m == pytest.approx(
        ground_distance_m(lat, lon, home.latitude_deg, home.longitude_deg), abs=50.0)
    ap.custom_mode = 3                              # AUTO again: the mission
    plans = [o for o in run_exchange(ap, core, 2.0, t0=8.0) if isinstance(o, PlanOut)]
    assert [p.name for p in plans] == ["autopilot"] and plans[0].legs == core.plan.legs


def test_the_dataflash_mode_records_give_the_plan_of_each_mode(tmp_path):
    from test_mavlink_import import DataFlash
    from uav_prop_model.bags import mavlog
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.bench.scripted_autopilot import HOME as H
    df = DataFlash()
    for name in ("POS", "ORGN", "BAT", "CMD", "MODE", "ARM", "MSG"):
        df.define(name)
    df.write("MSG", 1000, "ArduCopter V4.3.6 (a multirotor: a return lands)")
    df.write("ORGN", 2000, 1, H[0], H[1], H[2])
    mission = [(16, 0, H[0], H[1], H[2]), (22, 3, 0.0, 0.0, 50.0),
               (16, 3, H[0] + 0.005, H[1], 50.0), (21, 3, H[0], H[1], 0.0)]
    for i, (cid, frame, lat, lon, alt) in enumerate(mission):
        df.write("CMD", 3000 + i, len(mission), i, cid, 0.0, 0.0, 0.0, 0.0, lat, lon, alt, frame)
    modes = {5: ("MODE", 3), 20: ("MODE", 5), 40: ("MODE", 6), 60: ("MODE", 3),
             70: ("ARM", 0)}
    for k in range(80):
        t = 1_000_000 + k * 100_000
        if k in modes:
            kind, v = modes[k]
            df.write(*(("MODE", t, v, v, 1) if kind == "MODE" else ("ARM", t, v, 0, 0, 0)))
        df.write("POS", t + 1, H[0] + 0.00005 * k, H[1], H[2] + 50.0)
        df.write("BAT", t + 2, 0, 12.2 - 0.001 * k, 15.0, 10.0 * k, 30.0, 90.0)
    log = tmp_path / "modes.bin"
    log.write_bytes(bytes(df.buf))
    res = mavlog.convert(log, tmp_path / "bag")
    assert any(n.startswith("flight modes: AUTO, LOITER, RTL") for n in res.notes)
    with BagReader(tmp_path / "bag") as r:
        plans = [deserialize(m.data, m.msgtype) for m in r.messages(["/uav_prop/mission_plan"])]
    assert [(p.name, len(p.legs)) for p in plans] == [
        ("autopilot", 3), ("autopilot LOITER", 0), ("autopilot RTL", 2), ("autopilot", 3)]
    rtl = plans[2].legs[0]        # from the position at k = 39 (the last POS before it)
    assert rtl.length_m == pytest.approx(ground_distance_m(H[0] + 0.00005 * 39, H[1],
                                                           H[0], H[1]), rel=1e-6)


def test_no_mission_in_manual_modes_publishes_nothing_a_mission_arriving_unflown_says_so():
    m = ModePlans()
    loiter = flight_mode("ardupilot", False, 5)
    assert m.on_mode(loiter, True, 1.0, HERE, HOME, 12.0, True) == []   # nothing to replace
    [held] = m.mission(PlanOut(2.0, "autopilot", [], 0))      # downloaded in LOITER
    assert held.name == "autopilot LOITER" and held.legs == [] and held.t_s == 2.0
    m2 = ModePlans()
    [rtl] = m2.on_mode(flight_mode("px4", False, PX4_AUTO | 5 << 24), True, 1.0, HERE, HOME,
                       5.0, True)                              # no mission, a return: its plan
    [cleared] = m2.on_mode(flight_mode("px4", False, PX4_AUTO | 4 << 24), True, 3.0, HERE,
                           HOME, 5.0, True)                    # mission mode, mission unknown
    assert rtl.legs and cleared.legs == [] and "no mission known" in cleared.notes[0]


def test_a_px4_ulog_gives_the_plan_of_its_return(tmp_path):
    """PX4 does not log the mission; vehicle_status.nav_state still says when it returns."""
    from uav_prop_model.bags import ulog
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.config import shared_data
    log = shared_data("ulog", "px4_sitl_sample_events.ulg")
    if not log.is_file():
        pytest.skip("shared PX4 SITL log absent")
    res = ulog.convert(log, tmp_path / "bag")
    assert any(n.startswith("flight modes: AUTO_LOITER, AUTO_TAKEOFF, AUTO_RTL")
               for n in res.notes)
    with BagReader(tmp_path / "bag") as r:
        plans = [deserialize(m.data, m.msgtype) for m in r.messages(["/uav_prop/mission_plan"])]
    assert [(p.name, [leg.kind for leg in p.legs]) for p in plans] == [
        ("autopilot AUTO_RTL", [KIND_CRUISE, KIND_LAND]), ("autopilot AUTO_LOITER", [])]
    assert plans[0].legs[0].airspeed_mps == 5.0                 # MPC_XY_CRUISE


def test_the_mission_diagnostic_in_a_mode_with_nothing_sent_yet():
    """LOITER before any plan was sent (nothing to replace): the diagnostic says so (it
    dereferenced the plan sent, None there)."""
    from types import SimpleNamespace
    from uav_prop_model.autopilot.bridge_plan import mission_diag
    m = ModePlans()
    assert m.on_mode(flight_mode("ardupilot", False, 5), True, 1.0, HERE, HOME, 12.0,
                     True) == []
    ms = SimpleNamespace(state="downloading", error="", items=[], downloads=0, failures=0,
                         resends=0)
    d = mission_diag(ms, None, -1, 12.0, None, m)
    assert d.message == "downloading; not flown (LOITER): no plan sent"
    assert d.values["mission_flown"] is False
