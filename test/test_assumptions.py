"""Every run says what it assumed (issue 23 items 2 and 5): the aircraft and the pack with each
value's source in offline, report, the dashboard and the estimator's diagnostics; one plain
warning for a real log run on the built-in aircraft / pack; the vehicle type read from the
autopilot (HEARTBEAT, PX4 ULog MAV_TYPE, ArduPilot DataFlash firmware) and checked against
the configured aircraft's; ``-p`` / ``aircraft:=`` / ``--aircraft`` on report and the rest."""
from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
pytest.importorskip("rclpy")
from pymavlink.dialects.v20 import ardupilotmega as mav  # noqa: E402

from uav_prop_model.autopilot.bridge_core import BridgeConfig, BridgeCore  # noqa: E402
from uav_prop_model.bags.io import read_metadata  # noqa: E402
from uav_prop_model.bags.replay import setup_hint  # noqa: E402
from uav_prop_model.cli import offline as offline_cli  # noqa: E402
from uav_prop_model.estimation.estimator import EstimatorProcessor  # noqa: E402
from uav_prop_model.report import html as report  # noqa: E402
from uav_prop_model.ros import param_overrides as po  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
PX4_QUAD = SHARED / "autopilot" / "px4_quadrotor_local.ulg"
AP_COPTER = SHARED / "autopilot" / "ardupilot_copter_2023-07-06_10-12-18.bin"
PX4_SITL = SHARED / "ulog" / "px4_sitl_sample_events.ulg"
DEFAULT_WARNING = "this log is run on the built-in paper UAV"
needs_logs = pytest.mark.skipif(not (PX4_QUAD.is_file() and AP_COPTER.is_file() and
                                     PX4_SITL.is_file()), reason="shared real logs not present")


def imported(log: Path, out: Path, *extra: str) -> Path:
    from uav_prop_model.cli.main import import_log
    assert import_log([str(log), "--out", str(out), *extra]) == 0
    return out


def custom_data(bag: Path) -> dict:
    return read_metadata(bag).get("custom_data") or {}


# ------------------------------------------------------------------ the vehicle type
@needs_logs
@pytest.mark.parametrize("log, source", [
    (PX4_QUAD, "PX4 parameter MAV_TYPE 2 (quadrotor)"),
    (PX4_SITL, "PX4 parameter MAV_TYPE 2 (quadrotor)"),
    (AP_COPTER, "ArduPilot firmware ArduCopter, FRAME_CLASS 1")])
def test_the_vehicle_type_of_three_real_logs_is_read_and_recorded(tmp_path, capsys, log,
                                                                    source):
    bag = imported(log, tmp_path / "bag")
    md = custom_data(bag)
    assert md["uav_prop.vehicle_type"] == "multirotor"
    assert md["uav_prop.vehicle_type_source"] == source
    assert f"autopilot vehicle: multirotor ({source})" in capsys.readouterr().out


@needs_logs
def test_the_ardupilot_copter_log_battery_and_pack_settings_are_read(tmp_path, capsys):
    from uav_prop_model.bags.io import BagReader, deserialize
    bag = imported(AP_COPTER, tmp_path / "bag")
    assert custom_data(bag)["uav_prop.log_pack"] == "BATT_CAPACITY 10000 mAh"   # 6S 10 Ah
    with BagReader(bag) as r:
        assert r.info.topics["/battery"].count == 980
        volts = [deserialize(m.data, m.msgtype).voltage for m in r.messages(["/battery"])]
    assert 20.0 < min(volts) and max(volts) < 25.3           # a 6S pack, in volts
    assert "autopilot battery settings: BATT_CAPACITY 10000 mAh" in capsys.readouterr().out


def test_vehicle_type_of_mav_types_and_firmware():
    from uav_prop_model.autopilot.vehicle_type import from_ardupilot, from_mav_type
    assert from_mav_type(1).vehicle_type == "fixed_wing"
    assert {from_mav_type(n).vehicle_type for n in (2, 13, 14, 15)} == {"multirotor"}
    assert {from_mav_type(n).vehicle_type for n in (19, 20, 21, 22)} == {"vtol"}
    assert from_mav_type(10).vehicle_type == ""                     # a rover
    assert from_ardupilot("ArduPlane V4.5.0", {"Q_ENABLE": 1}).vehicle_type == "vtol"
    assert from_ardupilot("ArduPlane V4.5.0").vehicle_type == "fixed_wing"
    assert from_ardupilot("ChibiOS: 66e5de0d") is None


AP = mav.MAVLink(None, srcSystem=1, srcComponent=1)


def heartbeat(mav_type: int):
    dec = mav.MAVLink(None)
    return dec.parse_buffer(AP.heartbeat_encode(mav_type, 12, 0, 0, 4).pack(AP))[0]


def vehicle_entry(core: BridgeCore):
    return next(d for d in core.diagnostics(1.0) if d.name == "vehicle")


def test_the_bridge_says_the_heartbeat_type_and_warns_on_a_mismatch():
    from uav_prop_model.autopilot.vehicle_type import vehicle_diag
    core = BridgeCore(BridgeConfig(aircraft="paper_uav", vehicle_type="fixed_wing"))
    assert vehicle_entry(core).values["vehicle_type"] == "unknown"
    core.on_message(heartbeat(2), 0.5)                             # a PX4 quadrotor
    d = vehicle_entry(core)
    assert d.level == 1 and d.values["vehicle_type"] == "multirotor"
    assert "paper_uav is fixed_wing" in d.message and "flies a multirotor" in d.message
    assert "HEARTBEAT type 2 (quadrotor)" in d.message
    assert "multirotor: airspeed is the ground speed" in d.message   # kept, but marked
    assert d.values["airspeed_is_ground_speed"] is True
    plane = BridgeCore(BridgeConfig(aircraft="paper_uav", vehicle_type="fixed_wing"))
    plane.on_message(heartbeat(1), 0.5)
    d = vehicle_entry(plane)
    assert d.level == 0 and "ground speed" not in d.message and "fixed_wing" in d.message
    assert vehicle_diag(21, "paper_uav", "fixed_wing").level == 1        # a VTOL: WARN


# ------------------------------------------------------------------ argument shorthands
def test_aircraft_shorthands_are_the_aircraft_parameter():
    aircraft_args, node_aircraft_args = po.aircraft_args, po.node_aircraft_args
    assert aircraft_args(["bag", "aircraft:=generic_quad"]) == ["bag", "-p",
                                                                "aircraft:=generic_quad"]
    assert aircraft_args(["--aircraft", "x", "--aircraft=y"]) == ["-p", "aircraft:=x", "-p",
                                                                  "aircraft:=y"]
    assert aircraft_args(["-p", "aircraft:=z"]) == ["-p", "aircraft:=z"]     # left alone
    assert aircraft_args(["aircraft:=q"], to="--aircraft") == ["--aircraft", "q"]
    assert node_aircraft_args(["bridge", "aircraft:=q"]) == ["bridge", "--ros-args", "-p",
                                                             "aircraft:=q"]
    assert node_aircraft_args(["bridge", "--aircraft", "q", "--ros-args", "-p", "baud:=1"]) \
        == ["bridge", "--ros-args", "-p", "baud:=1", "-p", "aircraft:=q"]


def test_bad_aircraft_arguments_give_one_line(tmp_path, capsys):
    bag = ROOT / "bags" / "docile"
    assert report.main([str(bag), "--out", str(tmp_path / "r"), "aircraft:="]) == 2
    assert report.main([str(bag), "--out", str(tmp_path / "r"), "--aircraft", "nope"]) == 2
    assert offline_cli.main([str(bag), "--out", str(tmp_path / "o"), "-p",
                             "pack_capacity:=4.5"]) == 2
    err = capsys.readouterr().err
    assert "give the aircraft" in err and "unknown aircraft 'nope'" in err
    assert "unknown parameter 'pack_capacity'" in err and "Traceback" not in err


# ------------------------------------------------------------------ offline and report
@needs_logs
def test_offline_names_aircraft_and_pack_and_warns_once_on_a_real_log(tmp_path, capsys):
    bag = imported(PX4_QUAD, tmp_path / "quad")
    capsys.readouterr()
    assert offline_cli.main([str(bag), "--out", str(tmp_path / "o"), "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "aircraft: paper_uav (built-in default, fixed_wing, not calibrated)" in out
    assert "pack: 8S 6.6 Ah lipo (cells: detected 8S from a rest voltage of" in out
    assert "capacity: built-in default" in out
    assert out.count(DEFAULT_WARNING) == 1 and out.count("warning:") == 2, out
    assert "the paper's 3S 6.6 Ah pack" in out and "-p pack_capacity_ah:=AH" in out
    assert "vehicle type mismatch: the aircraft paper_uav is fixed_wing, the autopilot " \
           "flies a multirotor (PX4 parameter MAV_TYPE 2 (quadrotor))" in out
    md = custom_data(tmp_path / "o")           # recorded for the report
    assert md["uav_prop.pack_capacity_ah"] == "6.6" and md["uav_prop.real_log"] == "true"
    assert md["uav_prop.pack_cells_series"] == "8"


@needs_logs
def test_offline_runs_a_log_on_its_autopilots_pack_capacity(tmp_path, capsys):
    """The ArduCopter log's BATT_CAPACITY (10 Ah) is the pack's capacity where nothing else
    gives one (it was the built-in 6.6 Ah with a warning), said as the log's; a parameter
    still wins; the PX4 log has none set and stays on the built-in default."""
    bag = imported(AP_COPTER, tmp_path / "copter")
    assert custom_data(bag)["uav_prop.log_capacity_ah"] == "10"
    capsys.readouterr()
    assert offline_cli.main([str(bag), "--out", str(tmp_path / "o"), "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "pack: 6S 10 Ah lipo" in out, out
    assert "capacity: the log's autopilot (BATT_CAPACITY 10000 mAh)" in out
    assert "-p pack_capacity_ah:=AH" not in out and "6.6 Ah assumed" not in out
    md = custom_data(tmp_path / "o")
    assert md["uav_prop.pack_capacity_ah"] == "10.0"
    assert md["uav_prop.pack_capacity_source"] == "the log's autopilot (BATT_CAPACITY 10000 mAh)"
    assert offline_cli.main([str(bag), "--out", str(tmp_path / "p"), "--no-report",
                             "-p", "pack_capacity_ah:=5.0"]) == 0
    assert "6S 5 Ah lipo (cells: detected 6S from a rest voltage of 24.96 V; capacity: " \
           "parameter" in capsys.readouterr().out
    quad = custom_data(imported(PX4_QUAD, tmp_path / "q"))
    assert "uav_prop.log_capacity_ah" not in quad
    # a replay cannot set the nodes' parameters: it says what to start them with
    hint = setup_hint(custom_data(bag))
    assert "start them with -p pack_capacity_ah:=10 " in hint, hint
    assert "(its autopilot: BATT_CAPACITY 10000 mAh)" in hint
    assert setup_hint(quad) == ""


def test_the_replay_hint_names_the_aircraft_and_the_capacity():
    md = {"uav_prop.aircraft": "dji_m100", "uav_prop.log_capacity_ah": "4.5"}
    assert "start them with -p aircraft:=dji_m100 -p pack_capacity_ah:=4.5 " in setup_hint(md)
    assert setup_hint({"uav_prop.log_capacity_ah": "junk"}) == ""


def test_a_simulated_bag_does_not_warn(tmp_path, capsys):
    assert offline_cli.main([str(ROOT / "bags" / "docile"), "--out", str(tmp_path / "o"),
                             "--remap", "/mavros/battery:=/battery", "--no-report",
                             "--duration", "20"]) == 0
    out = capsys.readouterr().out
    assert "aircraft: paper_uav (built-in default" in out and "warning:" not in out


@needs_logs
def test_report_takes_p_and_aircraft_and_reports_the_runs_pack(tmp_path, capsys):
    bag = imported(PX4_QUAD, tmp_path / "quad")
    assert report.main([str(bag), "--out", str(tmp_path / "r1")]) == 0
    assert report.main([str(bag), "--out", str(tmp_path / "r2"), "aircraft:=paper_uav",
                        "-p", "pack_capacity_ah:=4.5"]) == 0
    out = capsys.readouterr().out
    s1 = json.loads((tmp_path / "r1" / "report.json").read_text())
    s2 = json.loads((tmp_path / "r2" / "report.json").read_text())
    assert s1["assumptions"]["pack_capacity_ah"] == "6.6"
    assert s1["assumptions"]["pack_capacity_source"] == "built-in default"
    assert s2["assumptions"]["pack_capacity_ah"] == "4.5"
    assert s2["assumptions"]["pack_capacity_source"] == "parameter"
    # the report's endurance is the one of the pack the run used: proportional to the
    # capacity times the SOC above the reserve at a similar power (the two runs' SOC differ:
    # the 6.6 Ah nameplate is not this pack's)
    from uav_prop_model.filters.settings import EstimatorConfig
    reserve = EstimatorConfig().reserve_soc
    ratio = s2["final_endurance_s"] / s1["final_endurance_s"]
    expected = 4.5 * (s2["final_soc"] - reserve) / (6.6 * (s1["final_soc"] - reserve))
    assert ratio < 0.8 and abs(ratio / expected - 1.0) < 0.2, (ratio, expected)
    assert any(DEFAULT_WARNING in w for w in s1["warnings"])
    assert "  pack: 8S 4.5 Ah lipo (cells: detected" in out and "capacity: parameter" in out
    html = (tmp_path / "r2" / "report.html").read_text()
    assert "8S 4.5 Ah lipo" in html and "vehicle type mismatch" in html
    # an offline output bag is reported with the pack its run recorded
    assert offline_cli.main([str(bag), "--out", str(tmp_path / "o"), "-p",
                             "pack_capacity_ah:=4.5", "--report", str(tmp_path / "r3")]) == 0
    s3 = json.loads((tmp_path / "r3" / "report.json").read_text())
    assert s3["assumptions"]["pack_capacity_ah"] == "4.5"


# ------------------------------------------------------------------ estimator, dashboard
def test_the_estimator_diagnostics_say_aircraft_and_pack():
    from uav_prop_model.assumptions import Assumptions
    est = EstimatorProcessor({"pack_capacity_ah": 4.5})
    d = next(e for e in est.diagnostics(0.0) if e.name == "assumptions")
    assert d.level == 0
    assert d.message.startswith("aircraft paper_uav (built-in default, fixed_wing")
    assert "capacity: parameter" in d.message and "to be detected" in d.message
    a = Assumptions.from_values(d.values)
    assert a.pack_capacity_ah == 4.5 and a.pack_cells_source == "detected"
    plain = next(e for e in EstimatorProcessor({"pack_cells_series": 3}).diagnostics(0.0)
                 if e.name == "assumptions")
    assert "3S 6.6 Ah lipo (cells: parameter; capacity: built-in default" in plain.message


def test_the_dashboard_names_aircraft_and_pack():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from uav_prop_model.cli.dash_render import render_text
    from uav_prop_model.cli.dash_state import DashState
    s = DashState()
    assert "aircraft, pack: not known yet" in render_text(s, 0.0)
    d = next(e for e in EstimatorProcessor({"pack_cells_series": 6, "pack_capacity_ah": 4.5})
             .diagnostics(0.0) if e.name == "assumptions")
    arr = DiagnosticArray()
    arr.status = [DiagnosticStatus(name="estimator_node: assumptions", level=b"\x00",
                                   message=d.message, values=[KeyValue(key=k, value=v)
                                                              for k, v in d.values.items()])]
    s.on_message("diagnostics", arr, 0.0)
    text = render_text(s, 0.0)
    assert "paper_uav (built-in aircraft) · 6S 4.5 Ah: capacity parameter, cells " \
           "parameter" in text
    assert len(text.rstrip("\n").splitlines()) <= 24
