"""Imports that say what they found (issue 24 item 5): 0 V / 65535 = no battery data, in the
decoder, the bridge and the .tlog import; ArduPilot logs before 3.5/3.6 (CURR, GPS records,
no BAT/POS); negative airspeed = unknown, one rule for the ULog and CSV importers."""
import math
import os
import struct

import numpy as np
import pytest

pytest.importorskip("rclpy")
os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from test_mavlink_import import DataFlash, ULogWriter, read_bag  # noqa: E402
from uav_prop_model.autopilot import decode as D  # noqa: E402
from uav_prop_model.autopilot.bridge_core import BatteryOut, BridgeConfig, BridgeCore  # noqa: E402
from uav_prop_model.bags import mavlog as mavlog2bag, ulog as ulog2bag  # noqa: E402
from uav_prop_model.bags import log_import  # noqa: E402
from uav_prop_model.bench.scripted_autopilot import HOME  # noqa: E402

AP = mav.MAVLink(None, srcSystem=1, srcComponent=1)


def wire(msg):
    dec = mav.MAVLink(None)
    return dec.parse_buffer(msg.pack(AP))[0]


def sys_status(mv, ca=-1, pct=-1):
    return wire(AP.sys_status_encode(0, 0, 0, 0, mv, ca, pct, 0, 0, 0, 0, 0, 0))


def heartbeat():
    return wire(AP.heartbeat_encode(2, 3, 128, 0, 4))       # fixed wing, ArduPilot, armed


def test_zero_volts_is_no_battery_data_in_the_decoder():
    for mv in (0, 65535):
        s = D.sys_status(sys_status(mv))
        assert math.isnan(s.voltage_v) and not s.has_data
    s = D.sys_status(sys_status(0, ca=1500))                 # a current sensor only
    assert math.isnan(s.voltage_v) and s.current_a == pytest.approx(15.0) and s.has_data
    assert D.sys_status(sys_status(12600)).has_data
    b = D.battery_status(wire(AP.battery_status_encode(
        0, 1, 1, 32767, [0] + [65535] * 9, -1, -1, -1, -1, 0, 0, [0] * 4, 0, 0)))
    assert math.isnan(b.voltage_v) and not b.has_data


def test_bridge_does_not_publish_no_battery_data_and_says_so():
    core = BridgeCore(BridgeConfig(), own_system=255, own_component=190)
    core.on_message(heartbeat(), 0.0)
    outs = [o for k in range(5) for o in core.on_message(sys_status(0), 0.1 * k)]
    assert not [o for o in outs if isinstance(o, BatteryOut)]
    link = {e.name: e for e in core.diagnostics(0.5)}["mavlink link"]
    assert link.level == 1 and "no battery data in 5 SYS_STATUS" in link.message
    assert link.values["no_battery_data"] == 5
    outs = core.on_message(sys_status(12600, 850), 1.0)
    assert outs and outs[0].sample.voltage_v == pytest.approx(12.6)


def test_tlog_without_a_battery_monitor_says_no_battery_data(tmp_path):
    log = tmp_path / "nobatt.tlog"
    with open(log, "wb") as f:
        for k in range(20):
            t = int((1.7e9 + 0.1 * k) * 1e6)
            for m in (AP.heartbeat_encode(2, 3, 128, 0, 4), AP.sys_status_encode(
                    0, 0, 0, 0, 0, -1, -1, 0, 0, 0, 0, 0, 0),
                    AP.vfr_hud_encode(15.0, 15.0, 0, 50, 100.0, 0.5)):
                f.write(struct.pack(">Q", t) + m.pack(AP))
    res = mavlog2bag.convert(log, tmp_path / "bag")
    assert "/battery" not in res.counts and res.counts["/uav_prop/flight_condition"] == 20
    assert "no battery data in 20 SYS_STATUS" in res.summary()
    assert "no /battery" in res.summary()


class OldDataFlash(DataFlash):
    """With the scaled integer formats of old ArduPilot logs (pymavlink divides them)."""

    CODES = {**DataFlash.CODES, "I": "I", "e": "i", "E": "I", "c": "h"}
    SCALE = {"e": 100, "E": 100, "c": 100, "L": 1e7}

    def write(self, name, *vals):
        typ, fmt = self.types[name]
        vals = [int(round(v * self.SCALE[c])) if c in self.SCALE else
                (v.encode() if isinstance(v, str) else v) for c, v in zip(fmt, vals)]
        self.buf += b"\xa3\x95" + bytes([typ]) + struct.pack(
            "<" + "".join(self.CODES[c] for c in fmt), *vals)


def old_copter_log(path, volts_cv=1620):
    """An ArduCopter 3.2 log: CURR (Volt/Curr int16 in 1/100), GPS (no POS, no BAT)."""
    df = OldDataFlash()
    df.define("MSG", "Z", "Message")
    df.define("CURR", "IhIhhhf", "TimeMS,ThrOut,ThrInt,Volt,Curr,Vcc,CurrTot")
    df.define("GPS", "BIHBcLLeeEefI", "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,"
                                      "GCrs,VZ,T")
    df.write("MSG", "ArduCopter V3.2.1 (36b405fb)")
    for k in range(30):
        ms = 10_000 + 100 * k
        df.write("GPS", 3 if k >= 5 else 1, ms, 1800, 9, 1.2, HOME[0] + 1e-5 * k, HOME[1],
                 10.0, HOME[2] + 10.0, 5.0, 90.0, -1.5, 300_000_000 + ms)
        df.write("CURR", ms + 1, 500, 1000, volts_cv - k, 1525, 5000, 10.0 * k)
    path.write_bytes(bytes(df.buf))
    return path


def test_old_ardupilot_log_reads_curr_and_gps(tmp_path):
    res = mavlog2bag.convert(old_copter_log(tmp_path / "old.bin"), tmp_path / "bag")
    bag = read_bag(tmp_path / "bag")
    bat = [m for _, m in bag["/battery"]]
    assert len(bat) == 30 and bat[0].voltage == pytest.approx(16.20)   # 1/100 V
    assert bat[0].current == pytest.approx(-15.25)                       # 1/100 A, ROS sign
    assert bat[-1].voltage == pytest.approx(15.91)
    nav = [m for _, m in bag["/uav_prop/navigation"]]
    assert len(nav) == 25                                                # 3D fix only
    assert nav[-1].latitude_deg == pytest.approx(HOME[0] + 29e-5, abs=1e-6)
    assert nav[-1].altitude_m == pytest.approx(HOME[2] + 10.0)
    s = res.summary()
    assert "30 CURR records" in s and "25 GPS records" in s and "5 GPS records without" in s
    assert res.metadata.get("uav_prop.vehicle_type")


def test_old_log_without_a_battery_monitor_is_said(tmp_path):
    res = mavlog2bag.convert(old_copter_log(tmp_path / "old.bin", volts_cv=0), tmp_path / "b")
    assert res.counts["/battery"] == 30                 # 0 V but a current: published, V NaN
    assert math.isnan(read_bag(tmp_path / "b")["/battery"][0][1].voltage)


def test_negative_airspeed_is_unknown_in_one_place():
    notes = []
    out = log_import.unknown_negative_airspeed([12.0, -0.4, 0.0, -2.0], notes)
    assert out[0] == 12.0 and out[2] == 0.0 and np.isnan(out[[1, 3]]).all()
    assert notes and "in 2 of 4 samples: unknown (NaN)" in notes[0]
    assert log_import.unknown_negative_airspeed([1.0], notes := []) == [1.0] and not notes


def test_ulog_vtol_negative_airspeed_is_unknown(tmp_path):
    w = ULogWriter()
    w.define("airspeed_validated", [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")])
    w.subscribe_all()
    for k in range(20):
        w.data("airspeed_validated", timestamp=1_000_000 + 50_000 * k,
               true_airspeed_m_s=-0.8 if k < 8 else 14.0)
    log = tmp_path / "vtol.ulg"
    log.write_bytes(bytes(w.buf))
    res = ulog2bag.convert(log, tmp_path / "bag")
    fc = [m for _, m in read_bag(tmp_path / "bag")["/uav_prop/flight_condition"]]
    assert len(fc) == 20 and all(math.isnan(m.airspeed_mps) for m in fc[:8])
    assert fc[8].airspeed_mps == pytest.approx(14.0)
    assert "in 8 of 20 samples: unknown (NaN)" in res.summary()


def test_ulog_battery_without_data_is_not_written(tmp_path):
    w = ULogWriter()
    w.define("battery_status", [("uint64_t", "timestamp"), ("float", "voltage_v"),
                                ("float", "current_a"), ("float", "remaining")])
    w.define("airspeed_validated", [("uint64_t", "timestamp"), ("float", "true_airspeed_m_s")])
    w.subscribe_all()
    for k in range(10):
        t = 1_000_000 + 100_000 * k
        w.data("battery_status", timestamp=t, voltage_v=0.0 if k < 6 else 12.3,
               current_a=-1.0, remaining=-1.0)
        w.data("airspeed_validated", timestamp=t + 1, true_airspeed_m_s=14.0)
    log = tmp_path / "nobatt.ulg"
    log.write_bytes(bytes(w.buf))
    res = ulog2bag.convert(log, tmp_path / "bag")
    assert res.counts["/battery"] == 4
    assert "no battery data (0 V and no current) in 6 of 10" in res.summary()
