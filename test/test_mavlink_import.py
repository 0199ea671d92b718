"""Log import: the real PX4 SITL ULog through ulog2bag; a pymavlink-written .tlog (with a
mission download in it) and an ArduPilot DataFlash .bin through mavlog2bag; the offline
runner on the imported bags; clear errors for bad input."""
import math
import os
import struct
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from uav_prop_model.bags.io import BagReader, deserialize  # noqa: E402
from uav_prop_model.bags.offline import run_offline  # noqa: E402
from uav_prop_model.bags import mavlog as mavlog2bag, ulog as ulog2bag
from uav_prop_model.bench.scripted_autopilot import HOME, Profile, ScriptedAutopilot  # noqa: E402

ULOG = Path(__file__).resolve().parents[2] / "shared" / "data" / "ulog" / \
    "px4_sitl_sample_events.ulg"


def read_bag(path) -> dict[str, list]:
    out: dict[str, list] = {}
    with BagReader(path) as r:
        for m in r.messages():
            out.setdefault(m.topic, []).append((m.log_time_ns, deserialize(m.data, m.msgtype)))
    return out


@pytest.mark.skipif(not ULOG.is_file(), reason="shared PX4 ULog fixture not present")
def test_ulog2bag_real_px4_log(tmp_path, capsys):
    from pyulog import ULog
    out = tmp_path / "px4"
    assert ulog2bag.main([str(ULOG), "--out", str(out)]) == 0
    assert "not measured (PX4 -1)" in capsys.readouterr().out
    bag = read_bag(out)
    u = ULog(str(ULOG))
    d = {x.name: x.data for x in u.data_list if x.multi_id == 0}
    bs = d["battery_status"]
    bat = bag["/battery"]
    assert len(bat) == len(bs["timestamp"]) == 157
    # log time = ULog microseconds; voltage as logged; PX4's current -1 -> NaN, never +1 A
    assert [t for t, _ in bat] == [int(t) * 1000 for t in bs["timestamp"]]
    assert [m.voltage for _, m in bat] == pytest.approx(list(bs["voltage_v"]))
    assert all(math.isnan(m.current) for _, m in bat)
    assert bat[0][1].percentage == pytest.approx(float(bs["remaining"][0]))
    assert bat[0][1].header.stamp.sec == int(bs["timestamp"][0]) // 1_000_000
    nav = bag["/uav_prop/navigation"]
    gp = d["vehicle_global_position"]
    assert len(nav) == len(gp["timestamp"])
    assert nav[-1][1].latitude_deg == pytest.approx(float(gp["lat"][-1]))
    assert nav[-1][1].home_altitude_m == pytest.approx(float(d["home_position"]["alt"][-1]))
    landed = {m.landed_state for _, m in nav}
    assert landed <= {1, 2} and 2 in landed and 1 in landed   # took off, landed in the log
    assert "/uav_prop/flight_condition" not in bag            # a multicopter: no airspeed
    # the offline runner takes the (battery-only) imported bag
    res = run_offline(out, tmp_path / "px4_off")
    assert res.counts["/uav_prop/estimator_state"] == 157


class ULogWriter:
    """A minimal ULog writer (header, flag bits, formats, subscriptions, data), read back by
    pyulog: for the fixed-wing topics the real SITL log (a multicopter) does not have."""

    TYPES = {"uint64_t": "Q", "float": "f", "double": "d", "uint8_t": "B", "bool": "B",
             "int32_t": "i", "uint16_t": "H"}

    def __init__(self):
        self.buf = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", 0))
        self._msg("B", bytes(40))
        self.defs: dict[str, list] = {}
        self.ids: dict[str, int] = {}

    def _msg(self, kind, payload):
        self.buf += struct.pack("<HB", len(payload), ord(kind)) + payload

    def define(self, name, fields):
        self.defs[name] = fields
        self._msg("F", (name + ":" + "".join(f"{t} {n};" for t, n in fields)).encode())

    def subscribe_all(self):
        for i, name in enumerate(self.defs):
            self.ids[name] = i
            self._msg("A", struct.pack("<BH", 0, i) + name.encode())

    def data(self, name, **vals):
        fields = self.defs[name]
        fmt = "<" + "".join(self.TYPES[t] for t, _ in fields)
        self._msg("D", struct.pack("<H", self.ids[name]) + struct.pack(
            fmt, *(vals[n] for _, n in fields)))


def test_ulog2bag_fixed_wing_topics(tmp_path):
    w = ULogWriter()
    w.define("airspeed_validated", [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")])
    w.define("vehicle_local_position", [("uint64_t", "timestamp"), ("float", "vx"),
                                        ("float", "vy"), ("float", "vz")])
    w.define("vehicle_global_position", [("uint64_t", "timestamp"), ("double", "lat"),
                                         ("double", "lon"), ("float", "alt")])
    w.define("vehicle_air_data", [("uint64_t", "timestamp"), ("float", "baro_alt_meter"),
                                  ("float", "rho")])
    w.define("battery_status", [("uint64_t", "timestamp"), ("float", "voltage_v"),
                                ("float", "current_a"), ("float", "remaining"),
                                ("uint8_t", "cell_count"), ("float", "voltage_cell_v[0]"),
                                ("float", "voltage_cell_v[1]"), ("float", "voltage_cell_v[2]")])
    w.define("wind", [("uint64_t", "timestamp"), ("float", "windspeed_north"),
                      ("float", "windspeed_east"), ("float", "variance_north"),
                      ("float", "variance_east")])
    w.define("home_position", [("uint64_t", "timestamp"), ("double", "lat"), ("double", "lon"),
                               ("float", "alt"), ("bool", "valid_hpos")])
    w.define("vehicle_land_detected", [("uint64_t", "timestamp"), ("bool", "landed")])
    w.subscribe_all()
    w.data("home_position", timestamp=500_000, lat=HOME[0], lon=HOME[1], alt=HOME[2],
           valid_hpos=1)
    w.data("vehicle_land_detected", timestamp=500_000, landed=0)
    w.data("wind", timestamp=500_000, windspeed_north=2.0, windspeed_east=-1.0,
           variance_north=0.5, variance_east=0.5)
    for k in range(100):
        t = 1_000_000 + k * 50_000
        w.data("vehicle_air_data", timestamp=t, baro_alt_meter=600.0, rho=1.15)
        w.data("vehicle_local_position", timestamp=t + 1, vx=12.0, vy=5.0, vz=-1.5)
        if k >= 10:      # no GNSS for the first 10 samples: the baro altitude is used
            w.data("vehicle_global_position", timestamp=t + 2, lat=HOME[0], lon=HOME[1],
                   alt=HOME[2] + 100.0)
        w.data("airspeed_validated", timestamp=t + 3, true_airspeed_m_s=15.0)
        if k % 2 == 0:
            w.data("battery_status", timestamp=t + 4, voltage_v=12.1,
                   current_a=-1.0 if k == 50 else 14.5, remaining=0.8, cell_count=3,
                   **{"voltage_cell_v[0]": 4.03, "voltage_cell_v[1]": 4.03,
                      "voltage_cell_v[2]": 4.04})
    log = tmp_path / "fw.ulg"
    log.write_bytes(bytes(w.buf))
    out = tmp_path / "fw"
    assert ulog2bag.main([str(log), "--out", str(out)]) == 0
    bag = read_bag(out)
    fc = [m for _, m in bag["/uav_prop/flight_condition"]]
    assert len(fc) == 100
    assert fc[0].altitude_m == pytest.approx(600.0)             # baro until GNSS
    assert fc[-1].altitude_m == pytest.approx(HOME[2] + 100.0)
    assert (fc[-1].airspeed_mps, fc[-1].climb_rate_mps) == pytest.approx((15.0, 1.5))
    assert fc[-1].ground_speed_mps == pytest.approx(13.0)
    assert fc[-1].air_density_kgpm3 == pytest.approx(1.15)
    bat = [m for _, m in bag["/battery"]]
    assert len(bat) == 50 and bat[0].current == pytest.approx(-14.5)   # ROS sign
    assert math.isnan(bat[25].current)                                 # PX4 -1: not measured
    assert list(bat[0].cell_voltage) == pytest.approx([4.03, 4.03, 4.04])
    nav = [m for _, m in bag["/uav_prop/navigation"]]
    assert len(nav) == 90 and nav[-1].landed_state == 2
    assert (nav[-1].wind_north_mps, nav[-1].wind_east_mps) == pytest.approx((2.0, -1.0))
    assert nav[-1].wind_std_mps == pytest.approx(math.sqrt(0.5))
    assert nav[-1].home_altitude_m == pytest.approx(HOME[2])
    res = run_offline(out, tmp_path / "fw_off")
    assert res.counts["/uav_prop/propulsion_state"] == 100


def tlog_flight(path: Path, flavour: str, seconds: float):
    """A .tlog as a ground station writes it: 8-byte big-endian microseconds + the packet;
    the GCS (sysid 255) downloads the mission during the log."""
    ap = ScriptedAutopilot(flavour, Profile.from_mission("docile", 300.0))
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    to_ap = mav.MAVLink(None)
    t0 = 1.7e9
    sent = []
    with open(path, "wb") as f:
        def rec(t, msg, enc):
            f.write(struct.pack(">Q", int((t0 + t) * 1e6)) + msg.pack(enc))

        pending_req = []
        t = 0.0
        while t < seconds:
            for m in ap.stream(t):
                rec(t, m, ap.mav)
                sent.append((t, m))
            if abs(t - 2.0) < 1e-9:
                pending_req = [gcs.mission_request_list_encode(1, 1, 0)]
            for req in pending_req:
                rec(t, req, gcs)
                for rx in to_ap.parse_buffer(req.pack(gcs)) or []:
                    for ans in ap.answer(rx):
                        rec(t, ans, ap.mav)
                        if ans.get_type() == "MISSION_COUNT":
                            pending_req = [gcs.mission_request_int_encode(1, 1, 0, 0)]
                        elif ans.get_type() == "MISSION_ITEM_INT":
                            nxt = ans.seq + 1
                            pending_req = ([gcs.mission_request_int_encode(1, 1, nxt, 0)]
                                           if nxt < len(ap.mission) else
                                           [gcs.mission_ack_encode(1, 1, 0, 0)])
                        break
                    else:
                        pending_req = []
                break
            t = round(t + 0.01, 6)
        f.write(b"\x00\x00\x00\x01\x02\x03\x04\x05\xfd\xff")     # a truncated last record
    return ap, sent, t0


@pytest.mark.parametrize("flavour", ["px4", "ardupilot"])
def test_tlog_round_trip(tmp_path, flavour):
    ap, sent, t0 = tlog_flight(tmp_path / "f.tlog", flavour, 30.0)
    out = tmp_path / "bag"
    assert mavlog2bag.main([str(tmp_path / "f.tlog"), "--out", str(out)]) == 0
    bag = read_bag(out)
    fc = bag["/uav_prop/flight_condition"]
    hud = [(t, m) for t, m in sent if m.get_type() == "VFR_HUD"]
    assert len(fc) == len(hud)
    for (t_ns, msg), (t, m) in zip(fc, hud):
        assert t_ns == pytest.approx((t0 + t) * 1e9, abs=1e3)
        assert msg.climb_rate_mps == pytest.approx(m.climb, abs=1e-6)
        assert msg.airspeed_mps == pytest.approx(ap.profile.at(t)["tas_mps"], rel=2e-3)
    bat = bag["/battery"]
    bsent = [m for _, m in sent if m.get_type() == "BATTERY_STATUS"]
    assert len(bat) == len(bsent)
    assert [m.voltage for _, m in bat] == pytest.approx([m.voltages[0] / 1000 for m in bsent])
    assert [-m.current for _, m in bat] == pytest.approx([m.current_battery / 100 for m in bsent])
    plan = bag["/uav_prop/mission_plan"][-1][1]
    assert len(plan.legs) == 7 and plan.legs[2].airspeed_mps == 16.0
    nav = bag["/uav_prop/navigation"][-1][1]
    assert nav.home_altitude_m == pytest.approx(HOME[2])
    res = run_offline(out, tmp_path / "off")
    assert res.counts["/uav_prop/propulsion_state"] == len(fc)
    assert res.counts["/uav_prop/estimator_state"] == len(bat)


def test_tlog_with_a_mission_upload(tmp_path):
    """The ground station uploads a mission during the log (the autopilot asks for each item
    and accepts): that mission becomes the plan; a rejected upload does not."""
    ap = ScriptedAutopilot("ardupilot", Profile.from_mission("docile", 300.0))
    gcs = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    lat, lon, alt = HOME
    upload = [dict(command=16, frame=0, x=lat, y=lon, z=alt),            # ArduPilot home
              dict(command=22, frame=3, z=80.0),
              dict(command=16, frame=3, x=lat + 0.005, y=lon, z=80.0),
              dict(command=21, frame=3, x=lat, y=lon, z=0.0)]
    t0 = 1.7e9
    with open(tmp_path / "u.tlog", "wb") as f:
        def rec(t, msg, enc):
            f.write(struct.pack(">Q", int((t0 + t) * 1e6)) + msg.pack(enc))

        def send_upload(t, accept):
            rec(t, gcs.mission_count_encode(1, 1, len(upload), 0), gcs)
            for i, it in enumerate(upload):
                rec(t, ap.mav.mission_request_int_encode(255, 190, i, 0), ap.mav)
                rec(t, gcs.mission_item_int_encode(
                    1, 1, i, it["frame"], it["command"], 0, 1, 0, 0, 0, 0,
                    int(it.get("x", 0) * 1e7), int(it.get("y", 0) * 1e7), it["z"], 0), gcs)
            rec(t, ap.mav.mission_ack_encode(255, 190, 0 if accept else 1, 0), ap.mav)

        for k in range(500):
            t = k * 0.01
            for m in ap.stream(t):
                rec(t, m, ap.mav)
            if k == 100:
                send_upload(t, accept=False)
            if k == 200:
                send_upload(t, accept=True)
    out = tmp_path / "bag"
    assert mavlog2bag.main([str(tmp_path / "u.tlog"), "--out", str(out)]) == 0
    plans = read_bag(out)["/uav_prop/mission_plan"]
    assert len(plans) == 1 and plans[0][0] == pytest.approx((t0 + 2.0) * 1e9, abs=1e3)
    legs = plans[0][1].legs
    assert [leg.kind for leg in legs] == [1, 0, 3]
    assert legs[0].target_altitude_m == pytest.approx(HOME[2] + 80.0)
    assert legs[1].length_m == pytest.approx(556.0, rel=1e-3)


class DataFlash:
    """A minimal ArduPilot DataFlash writer (FMT records, then data), read back by pymavlink's
    DFReader: the format, not ArduPilot's content."""

    CODES = {"Q": "Q", "f": "f", "B": "B", "h": "h", "i": "i", "L": "i", "n": "4s",
             "N": "16s", "Z": "64s", "H": "H"}

    def __init__(self):
        self.buf = bytearray()
        self.types: dict[str, tuple[int, str]] = {}
        self._fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def _fmt(self, typ, name, fmt, cols):
        size = 3 + struct.calcsize("<" + "".join(self.CODES[c] for c in fmt))
        self.buf += b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", typ, size, name.encode(),
                                                  fmt.encode(), cols.encode())
        self.types[name] = (typ, fmt)

    # ArduPilot's formats of the records the importer reads (define(name) takes them)
    FORMATS = {"POS": ("QLLf", "TimeUS,Lat,Lng,Alt"),
               "ORGN": ("QBLLf", "TimeUS,Type,Lat,Lng,Alt"),
               "BAT": ("QBfffff", "TimeUS,Inst,Volt,Curr,CurrTot,Temp,RemPct"),
               "CMD": ("QHHHffffLLfB",
                       "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame"),
               "MODE": ("QBBB", "TimeUS,Mode,ModeNum,Rsn"),
               "ARM": ("QBiBB", "TimeUS,ArmState,ArmChecks,Forced,Method"),
               "MSG": ("QZ", "TimeUS,Message")}

    def define(self, name, fmt=None, cols=None):
        fmt, cols = (fmt, cols) if fmt else self.FORMATS[name]
        self._fmt(129 + len(self.types), name, fmt, cols)

    def write(self, name, *vals):
        typ, fmt = self.types[name]
        vals = [int(round(v * 1e7)) if c == "L" else (v.encode() if isinstance(v, str) else v)
                for c, v in zip(fmt, vals)]
        self.buf += b"\xa3\x95" + bytes([typ]) + struct.pack(
            "<" + "".join(self.CODES[c] for c in fmt), *vals)


def test_dataflash_bin(tmp_path):
    df = DataFlash()
    df.define("PARM", "QNf", "TimeUS,Name,Value")
    df.define("BAT", "QBfffff", "TimeUS,Inst,Volt,Curr,CurrTot,Temp,RemPct")
    df.define("BARO", "QBffff", "TimeUS,I,Alt,Press,Temp,CRt")
    df.define("ARSP", "QBf", "TimeUS,I,Airspeed")
    df.define("GPS", "QBf", "TimeUS,I,Spd")
    df.define("POS", "QLLf", "TimeUS,Lat,Lng,Alt")
    df.define("ORGN", "QBLLf", "TimeUS,Type,Lat,Lng,Alt")
    df.define("XKF2", "QBff", "TimeUS,C,VWN,VWE")
    df.define("CMD", "QHHHffffLLfB", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame")
    df.write("PARM", 1000, "AIRSPEED_CRUISE", 18.0)
    df.write("ORGN", 2000, 1, HOME[0], HOME[1], HOME[2])
    mission = [(16, 0, HOME[0], HOME[1], HOME[2]), (22, 3, 0.0, 0.0, 100.0),
               (16, 3, HOME[0] + 0.01, HOME[1], 100.0), (21, 3, HOME[0], HOME[1], 0.0)]
    for i, (cid, frame, lat, lon, alt) in enumerate(mission):
        df.write("CMD", 3000 + i, len(mission), i, cid, 0.0, 0.0, 0.0, 0.0, lat, lon, alt, frame)
    rho = 101325.0 * 0.9 / (287.05287 * (15.0 + 273.15))
    for k in range(50):
        t = 1_000_000 + k * 100_000
        df.write("BARO", t, 0, 50.0, 101325.0 * 0.9, 15.0, 1.5)
        df.write("GPS", t + 1, 0, 17.0)
        df.write("XKF2", t + 2, 0, 1.0, -2.0)
        df.write("POS", t + 3, HOME[0], HOME[1], HOME[2] + 50.0)
        df.write("BAT", t + 4, 0, 12.2 - 0.001 * k, 15.0, 10.0 * k, 30.0, 90.0)
        df.write("BAT", t + 5, 1, 5.0, 0.5, 1.0, 30.0, 90.0)        # another pack: not used
        df.write("ARSP", t + 6, 0, 15.0)
    log = tmp_path / "00000001.BIN"
    log.write_bytes(bytes(df.buf))
    out = tmp_path / "bag"
    assert mavlog2bag.main([str(log), "--out", str(out)]) == 0
    bag = read_bag(out)
    bat = [m for _, m in bag["/battery"]]
    assert len(bat) == 50 and bat[0].voltage == pytest.approx(12.2)
    assert bat[0].current == pytest.approx(-15.0) and bat[0].percentage == pytest.approx(0.9)
    fc = [m for _, m in bag["/uav_prop/flight_condition"]]
    assert len(fc) == 50
    assert fc[-1].airspeed_mps == pytest.approx(15.0 * math.sqrt(1.225 / rho), rel=1e-4)
    assert fc[-1].air_density_kgpm3 == pytest.approx(rho, rel=1e-4)
    assert (fc[-1].climb_rate_mps, fc[-1].ground_speed_mps) == pytest.approx((1.5, 17.0))
    assert fc[-1].altitude_m == pytest.approx(HOME[2] + 50.0)
    nav = bag["/uav_prop/navigation"][-1][1]
    assert (nav.wind_north_mps, nav.wind_east_mps) == pytest.approx((1.0, -2.0))
    assert nav.home_altitude_m == pytest.approx(HOME[2])
    plan = bag["/uav_prop/mission_plan"][-1][1]
    assert [leg.kind for leg in plan.legs] == [1, 0, 3]           # home item 0 skipped
    assert plan.legs[0].target_altitude_m == pytest.approx(HOME[2] + 100.0)
    assert plan.legs[1].airspeed_mps == 18.0                      # PARM AIRSPEED_CRUISE
    assert plan.legs[1].length_m == pytest.approx(1112.0, rel=1e-3)
    res = run_offline(out, tmp_path / "off")
    assert res.counts["/uav_prop/propulsion_state"] == 50
    assert res.counts["/uav_prop/estimator_state"] == 50


def test_dataflash_commands_started_in_auto_are_the_current_item(tmp_path, capsys):
    """ArduPilot writes the mission as CMD records 0..CTot-1 and then a CMD record for each
    command it starts in AUTO: those are the current item (the navigation's, and the plan's
    active leg from then on, elapsed 0), not the mission again (each was read as a new
    mission: the plan re-sent from its first leg, the current item never known)."""
    df = DataFlash()
    df.define("POS", "QLLf", "TimeUS,Lat,Lng,Alt")
    df.define("ORGN", "QBLLf", "TimeUS,Type,Lat,Lng,Alt")
    df.define("BAT", "QBfffff", "TimeUS,Inst,Volt,Curr,CurrTot,Temp,RemPct")
    df.define("CMD", "QHHHffffLLfB", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame")
    df.write("ORGN", 2000, 1, HOME[0], HOME[1], HOME[2])
    mission = [(16, 0, HOME[0], HOME[1], HOME[2]), (22, 3, 0.0, 0.0, 50.0),
               (16, 3, HOME[0] + 0.005, HOME[1], 50.0), (16, 3, HOME[0] + 0.005,
                                                          HOME[1] + 0.005, 50.0),
               (21, 3, HOME[0], HOME[1], 0.0)]

    def cmd(t_us, i):
        cid, frame, lat, lon, alt = mission[i]
        df.write("CMD", t_us, len(mission), i, cid, 0.0, 0.0, 0.0, 0.0, lat, lon, alt, frame)
    for i in range(len(mission)):
        cmd(3000 + i, i)                                  # the mission, at log start
    started = {10: 1, 30: 2, 60: 3}                       # sample -> item started in AUTO
    for k in range(80):
        t = 1_000_000 + k * 100_000
        if k in started:
            cmd(t, started[k])
        df.write("POS", t + 1, HOME[0], HOME[1], HOME[2] + min(50.0, k))
        df.write("BAT", t + 2, 0, 12.2 - 0.001 * k, 15.0, 10.0 * k, 30.0, 90.0)
    log = tmp_path / "auto.bin"
    log.write_bytes(bytes(df.buf))
    assert mavlog2bag.main([str(log), "--out", str(tmp_path / "bag")]) == 0
    assert "no mission command started" not in capsys.readouterr().out
    bag = read_bag(tmp_path / "bag")
    plans = [m for _, m in bag["/uav_prop/mission_plan"]]
    assert [len(p.legs) for p in plans] == [4] * 4         # one mission, never re-read
    assert [p.active_leg for p in plans] == [-1, 0, 1, 2]   # takeoff, WP, WP
    assert [p.legs[p.active_leg].autopilot_item_index for p in plans[1:]] == [1, 2, 3]
    assert all(p.active_leg_elapsed_s == 0.0 for p in plans[1:])
    items = [m.mission_current_item for _, m in bag["/uav_prop/navigation"]]
    assert items[:10] == [-1] * 10 and items[10] == 1 and items[30] == 2 and items[-1] == 3


def test_dataflash_command_past_a_landing_starts_the_plan_there(tmp_path):
    """A LAND ends the plan (ArduPilot disarms there); when the log then starts the item
    after it (a take-off again, re-armed in AUTO), the plan is built from that item."""
    df = DataFlash()
    df.define("POS", "QLLf", "TimeUS,Lat,Lng,Alt")
    df.define("ORGN", "QBLLf", "TimeUS,Type,Lat,Lng,Alt")
    df.define("CMD", "QHHHffffLLfB", "TimeUS,CTot,CNum,CId,Prm1,Prm2,Prm3,Prm4,Lat,Lng,Alt,Frame")
    df.write("ORGN", 2000, 1, HOME[0], HOME[1], HOME[2])
    mission = [(16, 0, HOME[0], HOME[1], HOME[2]), (21, 3, 0.0, 0.0, 0.0),
               (22, 3, 0.0, 0.0, 40.0), (16, 3, HOME[0] + 0.005, HOME[1], 40.0),
               (21, 3, HOME[0], HOME[1], 0.0)]

    def cmd(t_us, i):
        cid, frame, lat, lon, alt = mission[i]
        df.write("CMD", t_us, len(mission), i, cid, 0.0, 0.0, 0.0, 0.0, lat, lon, alt, frame)
    for i in range(len(mission)):
        cmd(3000 + i, i)
    for k in range(40):
        t = 1_000_000 + k * 100_000
        if k in (5, 20):
            cmd(t, {5: 1, 20: 2}[k])                     # the landing, then the take-off
        df.write("POS", t + 1, HOME[0], HOME[1], HOME[2] + 10.0)
    log = tmp_path / "land.bin"
    log.write_bytes(bytes(df.buf))
    assert mavlog2bag.main([str(log), "--out", str(tmp_path / "bag")]) == 0
    plans = [m for _, m in read_bag(tmp_path / "bag")["/uav_prop/mission_plan"]]
    assert [[leg.autopilot_item_index for leg in p.legs] for p in plans] == [[1], [1], [2, 3, 4]]
    assert [p.active_leg for p in plans] == [-1, 0, 0]


def test_dataflash_record_without_a_needed_field_is_skipped_and_said(tmp_path, capsys):
    df = DataFlash()
    df.define("BAT", "QBff", "TimeUS,Inst,Volt,Curr")
    df.define("ARSP", "QB", "TimeUS,I")                 # an ARSP without Airspeed
    for k in range(5):
        df.write("BAT", 1000 + k, 0, 12.0, 10.0)
        df.write("ARSP", 2000 + k, 0)
    log = tmp_path / "odd.bin"
    log.write_bytes(bytes(df.buf))
    assert mavlog2bag.main([str(log), "--out", str(tmp_path / "b")]) == 0
    out = capsys.readouterr().out
    assert "5 ARSP records skipped (KeyError: 'Airspeed')" in out
    assert len(read_bag(tmp_path / "b")["/battery"]) == 5


def test_bad_input_is_a_clear_error(tmp_path, capsys):
    assert ulog2bag.main([str(tmp_path / "missing.ulg"), "--out", str(tmp_path / "o")]) == 2
    assert "does not exist" in capsys.readouterr().err
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(b"not a ulog at all" * 10)
    assert ulog2bag.main([str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "not a readable ULog" in capsys.readouterr().err
    txt = tmp_path / "x.csv"
    txt.write_text("a,b\n")
    assert mavlog2bag.main([str(txt), "--out", str(tmp_path / "o")]) == 2
    assert ".bin/.tlog" in capsys.readouterr().err
    empty = tmp_path / "e.tlog"
    empty.write_bytes(b"")
    assert mavlog2bag.main([str(empty), "--out", str(tmp_path / "o")]) == 2
    assert "nothing to import" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit):
        mavlog2bag.main(["--help"])
