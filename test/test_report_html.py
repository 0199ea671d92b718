"""`uav_prop report`: the HTML flight report of (a) an inputs-only bag (the first 3 min of
bags/docile: the offline pipeline runs first) and (b) a battery-only real flight (CMU DJI M100
flight 1: measured V and I, GNSS track, no flight condition) with NaN and inf estimates and
diagnostics; the HTML renders in headless Chromium (screenshot) when one is installed."""
from __future__ import annotations

import csv
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import EnduranceEstimate, NavigationState

from uav_prop_model.bags.io import NS_PER_S, BagReader, BagWriter, deserialize
from uav_prop_model.report.html import main as report_main
from uav_prop_model.report.html import write_report

ROOT = Path(__file__).resolve().parents[1]
CMU = ROOT.parent / "shared" / "data" / "flights" / "cmu_m100" / "flight_001.csv"
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome")
                 if shutil.which(n)), None)


def screenshot(html: Path, png: Path) -> np.ndarray:
    """Headless Chromium render of ``html`` -> the screenshot as an RGB(A) array."""
    if CHROMIUM is None:
        pytest.skip("no Chromium installed (.ci/run installs the Debian 'chromium' package "
                    "when apt-get is available); the HTML itself was checked above")
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                        "--hide-scrollbars", f"--screenshot={png}", "--window-size=1100,2600",
                        html.resolve().as_uri()], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and png.is_file(), r.stderr[-2000:]
    import matplotlib.image as mpimg
    return mpimg.imread(png)


def colourful_pixels(img: np.ndarray) -> int:
    """Pixels with colour (max - min channel > 0.1): plot lines and bands, not text/tables."""
    rgb = img[..., :3]
    return int(((rgb.max(axis=-1) - rgb.min(axis=-1)) > 0.1).sum())


def _trim(src: Path, dst: Path, seconds: float) -> None:
    """The first ``seconds`` of ``src`` into ``dst`` (raw bytes, same topics and types)."""
    with BagReader(src) as r, BagWriter(dst) as w:
        for t, info in r.info.topics.items():
            w.add_topic(t, info.msgtype)
        end = r.info.start_ns + seconds * NS_PER_S
        for m in r.messages():
            if m.log_time_ns > end:
                break
            w.write(m.topic, m.log_time_ns, m.data)


def test_report_of_an_inputs_only_bag_runs_the_pipeline_and_renders(tmp_path):
    bag = tmp_path / "docile_3min"
    _trim(ROOT / "bags" / "docile", bag, 180.0)
    out = tmp_path / "report"
    assert report_main([str(bag), "--out", str(out)]) == 0
    s = json.loads((out / "report.json").read_text())   # strict JSON: no NaN
    with BagReader(out / "estimated") as r:
        last = None
        for m in r.messages(["/uav_prop/endurance"]):
            last = m
        last = deserialize(last.data, last.msgtype)
    assert s["final_soc"] == pytest.approx(last.soc, abs=1e-12)
    assert s["final_endurance_s"] == pytest.approx(last.endurance_s, rel=1e-12)
    made = {Path(p).name for p in s["figures"]}
    assert made == {"soc.png", "endurance.png", "range.png", "voltage.png", "power.png",
                    "efficiency.png"}
    assert set(s["not_available"]) == {"Flight track", "Plan forecast"}
    assert s["soc_error"]["rms"] < 0.05            # against /sim/battery_truth
    html = (out / "report.html").read_text()
    assert html.count("src='data:image/png;base64,") == 6
    assert not re.search(r"(src|href)=['\"]?(https?:|file:|/)", html)   # self-contained
    img = screenshot(out / "report.html", tmp_path / "shot.png")
    assert img.shape[0] >= 2000 and img.shape[1] >= 1000
    assert colourful_pixels(img) > 30_000   # the plots drew (the page without them: ~5 000)


def _real_flight_bag(path: Path) -> dict:
    """CMU flight 1 as a battery-only bag with a track, estimates with NaN/inf, diagnostics."""
    rows = list(csv.DictReader(CMU.open()))
    t0 = 1_700_000_000.0
    written = {"endurance": 0}
    with BagWriter(path) as w:
        for k, row in enumerate(rows):
            t = t0 + float(row["time"])
            ns = int(t * NS_PER_S)
            b = BatteryState()
            b.header.stamp.sec, b.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
            b.voltage, b.current = float(row["battery_voltage"]), -float(row["battery_current"])
            w.write("/battery", ns, b)
            n = NavigationState()
            n.header.stamp = b.header.stamp
            n.latitude_deg, n.longitude_deg = float(row["position_y"]), float(row["position_x"])
            n.altitude_m = float(row["position_z"])
            n.home_latitude_deg = float(rows[0]["position_y"])
            n.home_longitude_deg = float(rows[0]["position_x"])
            w.write("/uav_prop/navigation", ns, n)
            if k % 3:
                continue
            e = EnduranceEstimate()
            e.header.stamp = b.header.stamp
            amps = float(row["battery_current"])
            e.soc = math.nan if k < 10 else 0.9 - 0.3 * k / len(rows)
            e.soc_std, e.bound_sigma, e.reserve_soc = 0.02, 2.0, 0.2
            e.valid = k >= 10
            e.status = 1 if k < 10 else 0
            e.status_text = "waiting for a first voltage" if k < 10 else "ok"
            # at rest (motors off) no load: endurance unbounded, as the estimator publishes it
            e.endurance_s = math.inf if amps < 1.0 else 3000.0 * e.soc
            e.endurance_lower_s, e.endurance_upper_s = 0.8 * e.endurance_s, math.inf
            e.range_m = e.range_lower_m = e.range_upper_m = math.nan
            e.power_draw_w = b.voltage * amps
            w.write("/uav_prop/endurance", ns, e)
            written["endurance"] += 1
            if k == 300:
                d = DiagnosticArray()
                d.header.stamp = b.header.stamp
                d.status = [DiagnosticStatus(name="estimator_node: faults", level=b"\x01",
                                             message="current sensor stuck")]
                w.write("/diagnostics", ns, d)
    written["rows"] = len(rows)
    return written


@pytest.mark.skipif(not CMU.is_file(), reason=f"real flight data not present ({CMU})")
def test_report_of_a_battery_only_real_flight_with_nan_and_inf(tmp_path):
    bag = tmp_path / "cmu_flight_001"
    n = _real_flight_bag(bag)
    s = write_report(bag, tmp_path / "rep", log=lambda *_: None)
    made = {Path(p).name for p in s["figures"]}
    assert made == {"soc.png", "endurance.png", "voltage.png", "power.png", "track.png"}
    assert "battery-only" in s["not_available"]["Efficiencies"]
    assert s["unbounded_endurance_estimates"] > 0 and s["estimates"] == n["endurance"]
    kinds = [(e["source"], e["level"]) for e in s["events"]]
    assert ("estimate", "INITIALIZING") in kinds and ("estimate", "OK") in kinds
    assert ("estimator_node: faults", "WARN") in kinds
    json.loads((tmp_path / "rep" / "report.json").read_text())
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "current sensor stuck" in html and html.count("data:image/png;base64,") == 5
    assert re.search(r"time left in the recording", html) is None   # that is in the PNG
    img = screenshot(tmp_path / "rep" / "report.html", tmp_path / "shot.png")
    assert colourful_pixels(img) > 30_000


def test_invalid_spans_cover_only_the_invalid_runs():
    from uav_prop_model.report.plots import invalid_spans
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    assert invalid_spans(t, np.array([1, 0, 0, 1, 1, 0], bool)) == [(0.0, 1.0), (3.0, 5.0)]
    assert invalid_spans(t[:3], np.array([0, 0, 1], bool)) == [(2.0, 2.0)]
    assert invalid_spans(t, np.zeros(6, bool)) == []


ULOG = ROOT.parent / "shared" / "data" / "ulog" / "px4_sitl_sample_events.ulg"


@pytest.mark.skipif(not ULOG.is_file(), reason=f"real PX4 log not present ({ULOG})")
def test_import_then_report_a_real_px4_log(tmp_path, capsys):
    """`uav_prop import` (PX4 SITL ULog: current not measured, no airspeed) then `uav_prop
    report`: the estimator runs over the imported bag; what it cannot show is said why."""
    from uav_prop_model.cli import main as cli
    bag = tmp_path / "px4"
    assert cli.main(["import", str(ULOG), "--out", str(bag)]) == 0
    assert cli.main(["report", str(bag)]) == 0
    s = json.loads((tmp_path / "px4_report" / "report.json").read_text())
    made = {Path(p).name for p in s["figures"]}
    assert {"soc.png", "endurance.png", "voltage.png", "track.png"} <= made
    assert "current not measured" in s["not_available"]["Power"]
    assert "battery-only" in s["not_available"]["Efficiencies"]
    assert s["events"] and s["events"][0]["source"] == "estimate"
    assert "report: " in capsys.readouterr().out
