"""The ROS-free autopilot core against real pymavlink encoding: sentinels, signs, the mission
handshake (with lost packets), items -> legs, PX4/ArduPilot differences, the GCS report."""
import math
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from uav_prop_model.autopilot import decode as D  # noqa: E402
from uav_prop_model.autopilot import gcs_report as G  # noqa: E402
from uav_prop_model.autopilot.bridge_core import (BatteryOut, BridgeConfig, BridgeCore,  # noqa: E402
                                                  FlightOut, NavOut, PlanOut)
from uav_prop_model.autopilot.mission_legs import (KIND_CLIMB, KIND_CRUISE, KIND_LAND,  # noqa: E402
                                                   KIND_LOITER, ground_distance_m)
from uav_prop_model.bench.scripted_autopilot import (HOME, Profile,  # noqa: E402
                                                     ScriptedAutopilot, default_mission)

AP = mav.MAVLink(None, srcSystem=1, srcComponent=1)


def wire(msg, encoder=AP):
    """Encode to bytes and parse back, as a receiver sees it."""
    dec = mav.MAVLink(None)
    dec.robust_parsing = True
    out = dec.parse_buffer(msg.pack(encoder))
    assert out and len(out) == 1
    return out[0]


def batt(**kw):
    f = dict(id=0, battery_function=1, type=1, temperature=2510, voltages=[3700, 3710, 3720, 3730]
             + [65535] * 6, current_battery=1234, current_consumed=560, energy_consumed=-1,
             battery_remaining=76, time_remaining=0, charge_state=1, voltages_ext=[0, 0, 0, 0],
             mode=0, fault_bitmask=0)
    f.update(kw)
    return wire(AP.battery_status_encode(**f))


def test_battery_status_units_and_sign():
    s = D.battery_status(batt())
    assert s.voltage_v == pytest.approx(14.86)
    assert s.cell_voltages_v == pytest.approx((3.70, 3.71, 3.72, 3.73))
    assert s.current_a == pytest.approx(12.34)        # MAVLink: positive while discharging
    assert s.remaining == pytest.approx(0.76)
    assert s.consumed_ah == pytest.approx(0.56)
    assert s.temperature_c == pytest.approx(25.10)
    assert math.isnan(s.time_remaining_s)             # 0 = not provided


def test_battery_status_sentinels_are_nan():
    s = D.battery_status(batt(voltages=[22200] + [65535] * 9, current_battery=-1,
                              battery_remaining=-1, current_consumed=-1, temperature=32767))
    assert s.voltage_v == pytest.approx(22.2) and s.cell_voltages_v == ()
    for v in (s.current_a, s.remaining, s.consumed_ah, s.temperature_c):
        assert math.isnan(v)
    none = D.battery_status(batt(voltages=[65535] * 10))
    assert math.isnan(none.voltage_v)
    # a pack above 65.534 V: cell 0 = 65534, cell 1 = the rest
    big = D.battery_status(batt(voltages=[65534, 4466] + [65535] * 8))
    assert big.voltage_v == pytest.approx(70.0) and big.cell_voltages_v == ()
    # cells 11-14 in voltages_ext
    ext = D.battery_status(batt(voltages=[3700] * 10, voltages_ext=[3600, 3600, 0, 0]))
    assert len(ext.cell_voltages_v) == 12 and ext.voltage_v == pytest.approx(44.2)


def test_sys_status_sentinels():
    m = wire(AP.sys_status_encode(0, 0, 0, 0, 65535, -1, -1, 0, 0, 0, 0, 0, 0))
    s = D.sys_status(m)
    assert math.isnan(s.voltage_v) and math.isnan(s.current_a) and math.isnan(s.remaining)
    s = D.sys_status(wire(AP.sys_status_encode(0, 0, 0, 0, 12600, 850, 90, 0, 0, 0, 0, 0, 0)))
    assert (s.voltage_v, s.current_a, s.remaining) == pytest.approx((12.6, 8.5, 0.9))


def test_wind_conventions_px4_and_ardupilot_agree():
    px4 = D.wind_cov(wire(AP.wind_cov_encode(0, 3.0, -4.0, 0.0, 2.0, 0.0, 100.0, 1.0, 1.0)))
    assert (px4.north_mps, px4.east_mps, px4.std_mps) == pytest.approx((3.0, -4.0, 1.0))
    # ArduPilot: the direction the wind comes FROM; blowing towards N 3, E -4 = from S-E
    from_deg = math.degrees(math.atan2(4.0, -3.0))
    ap = D.wind_ardupilot(wire(AP.wind_encode(from_deg, 5.0, 0.0)))
    assert (ap.north_mps, ap.east_mps) == pytest.approx((3.0, -4.0), abs=1e-4)
    nan = D.wind_cov(wire(AP.wind_cov_encode(0, math.nan, math.nan, 0, math.nan, 0, 0, 0, 0)))
    assert math.isnan(nan.north_mps) and math.isnan(nan.std_mps)


def test_true_airspeed_from_indicated():
    rho = 1.0
    assert D.true_airspeed_mps(20.0, rho, 0.0) == pytest.approx(20.0 * math.sqrt(1.225 / rho))
    # no measured density: ISA at the altitude (sea level: TAS = IAS)
    assert D.true_airspeed_mps(20.0, math.nan, 0.0) == pytest.approx(20.0, rel=1e-3)
    assert math.isnan(D.true_airspeed_mps(20.0, math.nan, math.nan))
    air = D.scaled_pressure(wire(AP.scaled_pressure_encode(0, 1013.25, 0.0, 1500, 0)))
    assert air.density_kgpm3 == pytest.approx(1.225, rel=2e-3)


def run_exchange(ap: ScriptedAutopilot, core: BridgeCore, seconds: float, drop=None,
                 dt: float = 0.01, t0: float = 0.0):
    """Stream ``ap`` into ``core`` over encoded bytes; answer the core's requests.
    ``drop(kind, t)`` True drops that packet (lost radio packets)."""
    enc = mav.MAVLink(None, srcSystem=1, srcComponent=191)
    to_core, to_ap = mav.MAVLink(None), mav.MAVLink(None)
    to_core.robust_parsing = to_ap.robust_parsing = True
    outs = []
    t = t0
    while t < t0 + seconds:
        pending = list(ap.stream(t))
        core.tick(t)
        for req in core.drain():
            m = getattr(enc, req.method.replace("_send", "_encode"))(**req.kwargs)
            if drop and drop(m.get_type(), t):
                continue
            for rx in to_ap.parse_buffer(m.pack(enc)) or []:
                pending += ap.answer(rx)
        for m in pending:
            if drop and drop(m.get_type(), t):
                continue
            for rx in to_core.parse_buffer(m.pack(ap.mav)) or []:
                outs += core.on_message(rx, t)
        t += dt
    return outs


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_bridge_core_streams_and_downloads_the_mission(flavour):
    ap = ScriptedAutopilot(flavour, Profile.from_mission("docile", 60.0))
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    outs = run_exchange(ap, core, 5.0)
    flight = [o for o in outs if isinstance(o, FlightOut)]
    bat = [o for o in outs if isinstance(o, BatteryOut)]
    nav = [o for o in outs if isinstance(o, NavOut)]
    plans = [o for o in outs if isinstance(o, PlanOut)]
    assert abs(len(flight) - 100) <= 2 and abs(len(bat) - 50) <= 2 and abs(len(nav) - 25) <= 2
    p = ap.profile.at(flight[-1].t_s)
    assert flight[-1].airspeed_mps == pytest.approx(p["tas_mps"], rel=2e-3)   # IAS -> TAS
    assert bat[-1].sample.battery_id == 0                   # BATTERY_STATUS, not SYS_STATUS
    assert nav[-1].wind.north_mps == pytest.approx(1.0, abs=1e-3)
    assert nav[-1].wind.east_mps == pytest.approx(-2.0, abs=1e-3)
    assert nav[-1].home.altitude_m == pytest.approx(HOME[2])
    plan = plans[-1]
    kinds = [leg.kind for leg in plan.legs]
    # takeoff, wp, wp (after the speed change), loiter position + loiter, RTL cruise + land
    assert kinds == [KIND_CLIMB, KIND_CRUISE, KIND_CRUISE, KIND_CRUISE, KIND_LOITER,
                     KIND_CRUISE, KIND_LAND]
    assert plan.legs[0].target_altitude_m == pytest.approx(HOME[2] + 120.0)   # relative frame
    assert plan.legs[1].airspeed_mps == 14.0        # the cruise parameter, asked for
    assert plan.legs[2].airspeed_mps == 16.0        # DO_CHANGE_SPEED
    assert plan.legs[1].length_m == pytest.approx(1000.0, rel=1e-3)
    assert plan.legs[4].duration_s == 60.0
    assert plan.legs[5].length_m == pytest.approx(2000.0, rel=1e-3)
    first_item = 1 if flavour == "ardupilot" else 0      # ArduPilot's item 0 is home
    assert plan.legs[0].autopilot_item_index == first_item
    want = {"px4": "FW_AIRSPD_TRIM", "ardupilot": "AIRSPEED_CRUISE"}[flavour]
    assert core.cruise.name == want
    assert "MISSION_ACK" in ap.requests and core.mission.downloads == 1


def test_mission_download_survives_lost_packets_and_redownloads_on_change():
    ap = ScriptedAutopilot("px4", Profile.from_mission("docile", 60.0))
    core = BridgeCore(BridgeConfig(mission_timeout_s=0.2), own_system=1, own_component=191)
    lost = {"n": 0}

    def drop(kind, t):       # the first two MISSION_ITEM_INT answers are lost
        if kind == "MISSION_ITEM_INT" and lost["n"] < 2:
            lost["n"] += 1
            return True
        return False

    outs = run_exchange(ap, core, 4.0, drop)
    assert core.mission.resends >= 2 and core.mission.state == "done"
    assert len(core.plan.legs) == 7
    # a ground station uploads a shorter mission: MISSION_CURRENT.total changes -> download
    ap.set_mission(default_mission("px4")[:2])
    outs = run_exchange(ap, core, 3.0, t0=4.0)
    plans = [o for o in outs if isinstance(o, PlanOut)]
    assert plans and [leg.kind for leg in plans[-1].legs] == [KIND_CLIMB, KIND_CRUISE]
    assert core.mission.downloads == 2


def test_mission_download_gives_up_and_says_why():
    ap = ScriptedAutopilot("px4", Profile.from_mission("docile", 60.0))
    core = BridgeCore(BridgeConfig(mission_timeout_s=0.1, mission_retries=2),
                      own_system=1, own_component=191)
    run_exchange(ap, core, 1.5, drop=lambda kind, t: kind == "MISSION_COUNT")
    assert core.mission.failures >= 1
    assert "MISSION_REQUEST_LIST" in core.mission.error
    diag = {e.name: e for e in core.diagnostics(2.0)}
    assert diag["mission"].level == 2


def test_battery_selection_and_own_echo_ignored():
    ap = ScriptedAutopilot("px4", Profile.from_mission("docile", 60.0), battery_id=3)
    core = BridgeCore(BridgeConfig(battery_id=0, battery_timeout_s=0.5), own_system=1,
                      own_component=191)
    outs = run_exchange(ap, core, 3.0)
    bat = [o.sample for o in outs if isinstance(o, BatteryOut)]
    # id 3 is not the selected pack: auto falls back to SYS_STATUS (id -1)
    assert bat and all(s.battery_id == -1 for s in bat)
    core2 = BridgeCore(BridgeConfig(battery_id=3, send_battery_id=3), own_system=1,
                       own_component=191)
    outs = run_exchange(ScriptedAutopilot("px4", ap.profile, battery_id=3), core2, 2.0)
    assert all(o.sample.battery_id == -1 for o in outs if isinstance(o, BatteryOut))


def test_link_loss_bad_packets_and_other_systems():
    ap = ScriptedAutopilot("ardupilot", Profile.from_mission("docile", 60.0))
    core = BridgeCore(BridgeConfig(link_timeout_s=2.0), own_system=1, own_component=191)
    run_exchange(ap, core, 2.0)
    assert core.link_state == "connected"
    run_exchange(ap, core, 3.0, drop=lambda kind, t: True, t0=2.0)
    assert core.link_state == "lost"
    dec = mav.MAVLink(None)
    dec.robust_parsing = True
    junk = bytes(range(200)) + b"\xfd\x09\x00\x00\x00\x01\x01\x00\x00\x00" + b"\x00" * 20
    for m in dec.parse_buffer(junk) or []:
        core.on_message(m, 5.0)
    other = mav.MAVLink(None, srcSystem=42, srcComponent=1)
    core.on_message(wire(other.vfr_hud_encode(10, 10, 0, 0, 100, 0), other), 5.0)
    run_exchange(ap, core, 2.0, t0=5.0)
    assert core.link_state == "connected" and core.reconnects == 1
    assert core.bad_packets > 0 and core.other_system_messages >= 1
    assert core.mission.downloads == 2          # downloaded again after the reconnect


def test_gcs_report_decodes_with_pymavlink():
    gcs = mav.MAVLink(None, srcSystem=1, srcComponent=191)
    est = G.Estimate(True, 0.634, 1234.4, 17000.0, 0.2)
    req = G.battery_status(est, 9, 11.87)
    m = wire(getattr(gcs, "battery_status_encode")(**req.kwargs), gcs)
    assert (m.id, m.battery_remaining, m.time_remaining) == (9, 63, 1234)
    assert m.voltages[0] == 11870 and m.current_battery == -1
    assert m.charge_state == G.CHARGE_OK
    bad = wire(gcs.battery_status_encode(**G.battery_status(
        G.Estimate(False, 0.5, 100.0, 1.0, 0.2), 9, math.nan).kwargs), gcs)
    assert (bad.battery_remaining, bad.time_remaining, bad.voltages[0]) == (-1, 0, 65535)
    assert bad.charge_state == G.CHARGE_UNDEFINED
    assert G.charge_state(0.25, 0.2) == G.CHARGE_LOW
    assert G.charge_state(0.15, 0.2) == G.CHARGE_CRITICAL
    nv = G.named_values(est, G.Forecast(True, 321.0, 0.31, math.nan), 5000)
    names = {r.kwargs["name"].decode(): r.kwargs["value"] for r in nv}
    assert names == pytest.approx({"UP_SOC": 63.4, "UP_END_S": 1234.4, "UP_RANGE_M": 17000.0,
                                   "UP_PNR_S": 321.0, "UP_LANDSOC": 31.0})   # NaN not sent
    for r in nv:
        back = wire(gcs.named_value_float_encode(**r.kwargs), gcs)
        assert back.name == r.kwargs["name"].decode() and len(back.name) <= 10


def test_ground_distance():
    lat, lon, _ = HOME
    assert ground_distance_m(lat, lon, lat + 1.0, lon) == pytest.approx(111_195, rel=1e-4)
    assert math.isnan(ground_distance_m(math.nan, lon, lat, lon))


def test_altitude_message_preferred_while_fresh():
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    core.on_message(wire(AP.heartbeat_encode(1, 12, 0, 0, 4)), 0.0)
    core.on_message(wire(AP.altitude_encode(0, 0.0, 612.5, 0.0, 0.0, 0.0, 0.0)), 0.0)
    out = core.on_message(wire(AP.vfr_hud_encode(15, 15, 0, 50, 600.0, 1.0)), 0.5)
    assert out[0].altitude_m == pytest.approx(612.5)
    out = core.on_message(wire(AP.vfr_hud_encode(15, 15, 0, 50, 600.0, 1.0)), 5.0)
    assert out[0].altitude_m == pytest.approx(600.0)            # ALTITUDE went silent


def test_autopilot_core_imports_without_ros():
    import subprocess
    import sys
    from pathlib import Path
    src = Path(__file__).resolve().parents[1] / "src" / "uav_prop_model"
    code = ("import sys; sys.path.insert(0, %r)\n"
            "import uav_prop_model.autopilot.bridge_core, uav_prop_model.autopilot.link\n"
            "import uav_prop_model.autopilot.gcs_report\n"
            "print(sorted(k for k in sys.modules if k.split('.')[0] in "
            "('rclpy', 'uav_prop_msgs', 'sensor_msgs')))" % str(src))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_serial_link_on_a_pty_and_reopen_after_an_error():
    """MavlinkLink over a real pyserial port (a pseudo-terminal): receive, send, and reopen
    after the device fails."""
    import pty
    from uav_prop_model.autopilot.link import MavlinkLink
    from uav_prop_model.autopilot.mission_sync import Request
    master, slave = pty.openpty()
    try:
        link = MavlinkLink(os.ttyname(slave), baud=115200, reopen_period_s=0.05)
        link.open()
        os.write(master, AP.heartbeat_encode(1, 12, 128, 0, 4).pack(AP)
                 + batt().pack(AP))
        got = []
        for _ in range(20):
            m = link.recv(0.1)
            if m is not None:
                got.append(m.get_type())
            if "BATTERY_STATUS" in got:
                break
        assert got[:2] == ["HEARTBEAT", "BATTERY_STATUS"]
        assert link.send(Request("mission_request_list_send", {
            "target_system": 1, "target_component": 1, "mission_type": 0}))
        time.sleep(0.05)
        dec = mav.MAVLink(None)
        rx = dec.parse_buffer(os.read(master, 1024))
        assert [m.get_type() for m in rx] == ["MISSION_REQUEST_LIST"]
        link.conn.close()                     # the device goes away under the link
        link.conn.port = None
        assert link.recv(0.05) is None and link.io_errors == 1 and link.conn is None
        time.sleep(0.06)
        link.recv(0.05)                       # reopened
        assert link.reopens == 1 and link.conn is not None
        link.close()
    finally:
        os.close(master)
        os.close(slave)


def test_tcp_link_reconnects_after_the_peer_closes():
    """tcp: the autopilot side (as ArduPilot SITL's TCP port) drops the connection and
    accepts again: the link keeps receiving (pymavlink's reconnect)."""
    import socket
    import threading
    from uav_prop_model.autopilot.link import MavlinkLink
    srv = socket.socket()
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)

    def serve(n):
        c, _ = srv.accept()
        for _ in range(n):
            c.sendall(AP.heartbeat_encode(1, 12, 0, 0, 4).pack(AP))
            time.sleep(0.02)
        c.close()

    link = MavlinkLink(f"tcp:127.0.0.1:{srv.getsockname()[1]}", reopen_period_s=0.05)
    try:
        for session in range(2):
            th = threading.Thread(target=serve, args=(5,))
            th.start()
            if session == 0:
                link.open()
            got, t_end = 0, time.monotonic() + 3.0
            while got < 5 and time.monotonic() < t_end:
                got += link.recv(0.05) is not None
            th.join()
            assert got == 5, (session, got, link.last_error)
    finally:
        link.close()
        srv.close()


def test_active_leg_follows_mission_current_and_slow_rates_warn():
    ap = ScriptedAutopilot("px4", Profile.from_mission("docile", 60.0),
                           rates_hz={"VFR_HUD": 4.0})
    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    run_exchange(ap, core, 3.0)
    core.diagnostics(3.0)
    run_exchange(ap, core, 2.0, t0=3.0)
    rates = {e.name: e for e in core.diagnostics(5.0)}["mavlink rates"]
    assert rates.level == 1 and "VFR_HUD" in rates.message      # 4 Hz, 20 Hz wanted
    assert core.plan.active_leg == 0
    ap.mission_current = 3                                      # the aircraft moves on
    outs = run_exchange(ap, core, 1.5, t0=5.0)
    plans = [o for o in outs if isinstance(o, PlanOut)]
    assert plans and plans[-1].active_leg == 2                  # legs 0,1 end at items 0,1
    assert plans[-1].active_leg_elapsed_s == 0.0
    assert plans[-1].legs == core.plan.legs


FUZZ_TYPES = ["VFR_HUD", "BATTERY_STATUS", "SYS_STATUS", "GLOBAL_POSITION_INT", "HOME_POSITION",
              "WIND_COV", "WIND", "SCALED_PRESSURE", "ALTITUDE", "EXTENDED_SYS_STATE",
              "MISSION_CURRENT", "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ACK",
              "PARAM_VALUE", "HEARTBEAT"]


def frame(name: str, payload: bytes, seq: int = 0) -> bytes:
    """A MAVLink 2 frame of message ``name`` with ``payload`` and a correct CRC: random field
    values of the right types, as a faulty autopilot could send them."""
    import struct
    from pymavlink.generator.mavcrc import x25crc
    cls = getattr(mav, f"MAVLink_{name.lower()}_message")
    msgid = cls.id
    hdr = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, seq & 0xFF, 1, 1,
                      msgid & 0xFFFF, msgid >> 16)
    crc = x25crc(hdr[1:] + payload)
    crc.accumulate(struct.pack("B", cls.crc_extra))
    return hdr + payload + struct.pack("<H", crc.crc)


def test_fuzz_random_field_values_and_bytes_never_raise():
    from hypothesis import given, settings, strategies as st

    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    core.on_message(wire(AP.heartbeat_encode(1, 12, 128, 0, 4)), 0.0)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    sizes = {n: getattr(mav, f"MAVLink_{n.lower()}_message").unpacker.size
             for n in FUZZ_TYPES}
    seen = set()

    @settings(max_examples=250, deadline=None, database=None)
    @given(st.sampled_from(FUZZ_TYPES), st.data(), st.binary(max_size=64))
    def one(name, data, junk):
        payload = data.draw(st.binary(min_size=sizes[name], max_size=sizes[name]))
        for m in parser.parse_buffer(frame(name, payload) + junk) or []:
            seen.add(m.get_type())
            for o in core.on_message(m, 1.0):      # must not raise
                assert o.t_s == 1.0
        core.tick(2.0)
        core.drain()

    one()
    assert len(seen & set(FUZZ_TYPES)) >= 12       # the frames really decoded
    assert core.diagnostics(3.0)


def test_fuzzed_outputs_convert_to_ros_messages():
    """Whatever the core accepts also becomes a ROS message that serialises (publishes)."""
    pytest.importorskip("rclpy")
    from hypothesis import given, settings, strategies as st
    from rclpy.serialization import serialize_message
    from uav_prop_model.ros.mavlink_bridge_node import output_to_msg

    core = BridgeCore(BridgeConfig(), own_system=1, own_component=191)
    core.on_message(wire(AP.heartbeat_encode(1, 12, 128, 0, 4)), 0.0)
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    sizes = {n: getattr(mav, f"MAVLink_{n.lower()}_message").unpacker.size
             for n in FUZZ_TYPES}
    kinds = set()

    @settings(max_examples=200, deadline=None, database=None)
    @given(st.sampled_from(["VFR_HUD", "BATTERY_STATUS", "SYS_STATUS", "GLOBAL_POSITION_INT",
                            "HOME_POSITION", "WIND_COV", "EXTENDED_SYS_STATE",
                            "MISSION_CURRENT"]), st.data())
    def one(name, data):
        payload = data.draw(st.binary(min_size=sizes[name], max_size=sizes[name]))
        for m in parser.parse_buffer(frame(name, payload)) or []:
            for o in core.on_message(m, 1.0):
                topic, msg = output_to_msg(o)
                serialize_message(msg)                  # what publish() does
                kinds.add(topic)

    one()
    assert {"uav_prop/flight_condition", "battery", "uav_prop/navigation"} <= kinds
