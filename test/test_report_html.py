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


def _flapping_bag(path: Path, n: int = 1200) -> None:
    """Estimates flipping STALE <-> INVALID with one message whose figures change every sample
    and a suffix now and then (a 6S configuration on a 3S pack), with a truth."""
    t0 = 1_700_000_000.0
    with BagWriter(path) as w:
        for k in range(n):
            t = t0 + 0.5 * k
            e = EnduranceEstimate()
            e.header.stamp.sec, e.header.stamp.nanosec = int(t), int((t % 1) * 1e9)
            e.soc, e.soc_std, e.reserve_soc, e.bound_sigma = 0.8, 0.05, 0.2, 2.0
            e.endurance_s = e.endurance_lower_s = e.endurance_upper_s = 1000.0
            e.valid, e.status = False, 3 + k % 2
            fits = "3S, 4S" if k % 3 else "3S, 4S, 5S"
            e.status_text = (f"rejected battery sample: pack misconfigured: {11.9 + k * 1e-3:.2f}"
                             f" V is 2.00 V/cell for the configured 6S; it fits {fits}"
                             + ("; power from measurement" if k % 7 == 0 else ""))
            w.write("/uav_prop/endurance", int(t * NS_PER_S), e)


def test_report_events_collapse_repeats_into_counted_rows(tmp_path):
    bag = tmp_path / "flapping"
    _flapping_bag(bag)
    s = write_report(bag, tmp_path / "rep", log=lambda *_: None)
    assert len(s["events"]) == 1200                 # all of them kept in report.json
    kinds = s["event_kinds"]
    assert len(kinds) == 4        # (STALE, INVALID) x (with, without the suffix)
    assert sum(k["count"] for k in kinds) == 1200
    big = max(kinds, key=lambda k: k["count"])
    assert big["first_s"] < 2.0 and big["last_s"] > 590.0
    html = (tmp_path / "rep" / "report.html").read_text()
    events = html[html.index("<h2>Events"):]
    assert events.count("<tr>") == 1 + 4            # header + one row per kind
    assert "Events (1200, 4 kinds)" in html
    assert s["valid_fraction"] == 0.0
    assert "pack misconfigured" in s["invalid_reasons"][0]["text"]
    assert "not valid (100.0%)" in html or "not valid (" in html


def test_report_of_metadata_yaml_is_the_bags(tmp_path):
    bag = tmp_path / "flapping"
    _flapping_bag(bag, n=20)
    s = write_report(bag / "metadata.yaml", log=lambda *_: None)
    assert Path(s["html"]).parent == tmp_path / "flapping_report"
    assert not (tmp_path / "metadata.yaml_report").exists()
    assert not (bag / "metadata.yaml_report").exists()


def test_report_metrics_are_the_demos_and_not_reached_is_extrapolated(tmp_path, capsys):
    """The first 7 min of docile: the truth does not reach the reserve. The report gives the
    endurance error against the truth continued at its own rate (it said "n/a"), with the
    demo's definition and words; SOC in %, its errors in points, nowhere a bare fraction."""
    from uav_prop_model.cli.demo import summary_table
    from uav_prop_model.cli.offline import main as offline_main
    from uav_prop_model.report.metrics import truth_rows
    rep = tmp_path / "rep"
    rc = offline_main([str(ROOT / "bags" / "docile"), "--out", str(tmp_path / "o"),
                       "--remap", "/mavros/battery:=/battery", "--duration", "420",
                       "--report", str(rep)])
    out = capsys.readouterr().out
    assert rc == 0
    s = json.loads((rep / "report.json").read_text())
    assert s["t_reserve_rule"].startswith("extrapolated")
    assert s["t_reserve_true_s"] > 420.0
    assert 0.0 <= s["endurance_err_median_frac"] < 0.5
    assert s["endurance_bounds_cover_frac"] is not None
    html = (rep / "report.html").read_text()
    rows = truth_rows(s)
    table = summary_table(s)
    for label, text in rows:                     # the same words in demo, offline, report
        assert f"{label}: {text}" in out
        assert text in table and label in table
        assert html.count(text) >= 1
    assert re.search(r"\d\.\d\d pt / \d\.\d\d pt", rows[0][1])
    summary = html[:html.index("<h2>Topics")]
    assert not re.search(r">0\.0\d{3}<|\b0\.0\d{3} /", summary)    # no bare SOC fractions


@pytest.mark.skipif(not CMU.is_file(), reason=f"real flight data not present ({CMU})")
def test_real_m100_flight_report_flight_axis_and_coulomb_count(tmp_path, monkeypatch):
    """`uav_prop import` of CMU flight 1 (M100, measured current, anemometer speed), offline,
    report: the coulomb count is the reference SOC; the endurance axis is the flight's (the
    ground idle before take-off predicts ~1400 min); range is drawn (a speed is measured)."""
    from uav_prop_model.cli import main as cli
    from uav_prop_model.report import plots
    ylim = {}
    save = plots.save_png

    def spy(fig, path, dpi=100):
        ylim[Path(path).name] = fig.axes[0].get_ylim()
        return save(fig, path, dpi)
    monkeypatch.setattr(plots, "save_png", spy)
    bag = tmp_path / "m100"
    assert cli.main(["import", str(CMU), "--out", str(bag), "aircraft:=dji_m100"]) == 0
    assert cli.main(["offline", str(bag), "--out", str(tmp_path / "o")]) == 0
    s = json.loads((tmp_path / "o_report" / "report.json").read_text())
    cc = s["coulomb_count"]
    assert "coulomb count" in cc["label"] and "4.5 Ah" in cc["label"]
    assert abs(cc["final_soc"] - s["final_soc"]) < 0.05
    html = (tmp_path / "o_report" / "report.html").read_text()
    assert "SOC reference: coulomb count" in html
    assert s["final_range_m"] is not None and "range.png" in {Path(p).name for p in s["figures"]}
    assert ylim["endurance.png"][1] < 60.0          # minutes: the flight, not the ground idle
    assert ylim["soc.png"][1] > 90.0                 # SOC drawn in %


PX4_QUAD = ROOT.parent / "shared" / "data" / "autopilot" / "px4_quadrotor_local.ulg"


@pytest.mark.skipif(not PX4_QUAD.is_file(), reason=f"real PX4 log not present ({PX4_QUAD})")
def test_real_px4_quad_without_speed_has_no_range(tmp_path):
    """A real PX4 quadrotor log has no airspeed (battery-only): range is n/a, not the
    published range_m at a speed nobody measured."""
    from uav_prop_model.cli import main as cli
    bag = tmp_path / "px4q"
    assert cli.main(["import", str(PX4_QUAD), "--out", str(bag)]) == 0
    assert cli.main(["offline", str(bag), "--out", str(tmp_path / "o"),
                     "aircraft:=generic_quad"]) == 0
    s = json.loads((tmp_path / "o_report" / "report.json").read_text())
    assert s["final_range_m"] is None and "no" in s["range_rule"]
    assert "no estimate has a speed" in s["not_available"]["Range"]
    html = (tmp_path / "o_report" / "report.html").read_text()
    assert "/ n/a (no estimate has a speed" in html
