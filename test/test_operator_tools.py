"""The operator tools without a graph: dashboard state + renderer, echo formatting, progress
bar, and the `uav_prop` command's subcommands and --help."""
from __future__ import annotations

import io
import math
import os
import re
import shutil
import time
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import BatteryState
from uav_prop_msgs.msg import EnduranceEstimate, EstimatorState, PlanForecast, PropulsionState

from uav_prop_model.cli import main as cli
from uav_prop_model.cli.dash_render import render_text, sparkline
from uav_prop_model.cli.dash_state import DashState, History, TopicStat
from uav_prop_model.cli.echo import field_value, format_message
from uav_prop_model.progress import Progress, status_text

NOW = 1_800_000_000.0


def estimate(t, soc, endurance_s=1500.0, valid=True, status=0, text="ok"):
    e = EnduranceEstimate()
    e.header.stamp.sec = int(t)
    e.soc, e.soc_std, e.bound_sigma = soc, 0.004, 2.0
    e.endurance_s, e.endurance_lower_s, e.endurance_upper_s = endurance_s, 0.9 * endurance_s, \
        1.1 * endurance_s
    e.range_m, e.range_lower_m, e.range_upper_m = 21000.0, 19000.0, math.inf
    e.valid, e.status, e.status_text, e.limit, e.reserve_soc = valid, status, text, \
        "reserve_soc", 0.2
    e.power_draw_w = 95.0
    return e


def fed_state() -> DashState:
    s = DashState()
    for i in range(60):
        rx = NOW - 6.0 + 0.1 * i
        s.seen("endurance", rx)
        s.on_message("endurance", estimate(100 + 5 * i, 0.9 - 0.005 * i, 2400 - 20 * i), rx)
    b = BatteryState()
    b.voltage, b.current = 11.61, -8.0
    s.seen("battery", NOW)
    s.on_message("battery", b, NOW)
    p = PropulsionState()
    p.propeller.efficiency, p.motor.efficiency, p.esc.efficiency = 0.702, 0.811, 0.843
    p.overall_efficiency, p.propeller.rpm, p.flight.airspeed_mps = 0.46, 5103.0, 14.0
    p.valid, p.predicted_battery_power_w = True, 92.0
    s.seen("propulsion", NOW)
    s.on_message("propulsion", p, NOW)
    st = EstimatorState()
    st.measured_voltage_v, st.predicted_voltage_v, st.nis, st.rejected = 11.61, 11.6, 0.7, 3
    st.current_source = "measured"
    s.on_message("estimator_state", st, NOW)
    d = DiagnosticArray()
    d.status = [DiagnosticStatus(name="estimator_node: ekf", level=b"\x01",
                                 message="model mismatch: NIS=9.3"),
                DiagnosticStatus(name="propulsion_node: inputs", level=b"\x00", message="ok")]
    s.seen("diagnostics", NOW - 1)
    s.on_message("diagnostics", d, NOW - 1)
    return s


def test_dashboard_shows_the_numbers_and_fits_80x24():
    text = render_text(fed_state(), NOW)
    lines = text.rstrip("\n").splitlines()
    assert len(lines) <= 24 and max(len(x) for x in lines) <= 80, text
    last = estimate(0, 0.9 - 0.005 * 59, 2400 - 20 * 59)
    assert f"SOC    {100 * last.soc:.1f} % ± 0.4 (2σ" in text
    assert f"endur. {last.endurance_s / 60:.1f} min [{0.9 * last.endurance_s / 60:.1f}, " \
           f"{1.1 * last.endurance_s / 60:.1f}]" in text
    assert "range  21.0 km [19.0, ∞]" in text              # inf upper bound, no crash
    assert "93 W meas, 92 model" in text                   # 11.61 V x 8 A vs the model
    assert "prop 70.2  motor 81.1  ESC 84.3  overall 46.0" in text
    assert "NIS 0.70, 3 rejected" in text
    assert re.search(r"WARN\s+esti/ekf: model mismatch", text)
    assert "no data yet" in text                            # plan forecast not published
    assert f"90→{100 * last.soc:.0f} % last 5 min" in text  # SOC history, first -> last


def test_dashboard_survives_silence_nan_and_no_data():
    empty = render_text(DashState(), NOW)
    assert empty.count("no data") >= 7 and "no history" in empty
    s = fed_state()
    s.on_message("endurance", estimate(500, math.nan, math.inf, valid=False, status=4,
                                       text="no voltage"), NOW)
    later = render_text(s, NOW + 30.0)                     # everything silent for 30 s
    assert "INVALID, not valid, silent" in later
    assert "no data since" in later
    assert "SOC    — % ±" in later and "endur. ∞ min" in later


def test_dashboard_plan_forecast_panel():
    s = fed_state()
    f = PlanForecast()
    f.valid, f.plan_name, f.active_leg, f.plan_remaining_s = True, "survey", 2, 900.0
    f.landing_soc, f.landing_soc_lower, f.landing_soc_upper = 0.31, 0.27, 0.35
    f.point_of_no_return_s, f.point_of_no_return_lower_s = 420.0, 360.0
    f.point_of_no_return_upper_s = math.inf
    f.time_to_reserve_s = f.time_to_reserve_lower_s = f.time_to_reserve_upper_s = math.inf
    f.best_endurance_airspeed_mps, f.best_endurance_s = 12.5, 2900.0
    f.best_range_airspeed_mps, f.best_range_m = 16.0, 41000.0
    f.home_distance_m, f.return_time_s, f.return_airspeed_mps = 2500.0, 170.0, 16.0
    s.seen("forecast", NOW)
    s.on_message("forecast", f, NOW)
    text = render_text(s, NOW)
    assert "survey · leg 2 · 15.0 min" in text
    assert "31 % [27, 35]" in text and "7.0 min [6.0, ∞]" in text
    assert "12.5 m/s → 48.3 min" in text and "16.0 m/s → 41.0 km" in text
    assert "RESERVE" not in text and "CUT-OFF" not in text


def test_dashboard_says_the_plan_ends_at_the_cutoff():
    """A pack whose voltage limit comes before its reserve SOC (a high-resistance pack) does
    not finish the plan: the panel says so, as it says RESERVE."""
    s = fed_state()
    f = PlanForecast()
    f.valid, f.plan_name, f.active_leg, f.plan_remaining_s = True, "survey", 2, 900.0
    f.landing_soc, f.landing_soc_lower, f.landing_soc_upper = 0.22, 0.18, 0.26
    f.time_to_reserve_s, f.cutoff_reached = 400.0, True
    s.seen("forecast", NOW)
    s.on_message("forecast", f, NOW)
    text = render_text(s, NOW)
    assert "22 % [18, 26] CUT-OFF" in text and "RESERVE" not in text


def test_topic_stats_and_history():
    st = TopicStat("/x")
    assert math.isnan(st.rate_hz(NOW)) and st.stale(NOW)
    for k in range(50):
        st.seen(NOW - 5.0 + 0.1 * k)
    assert st.rate_hz(NOW) == pytest.approx(10.0, rel=0.05)
    assert not st.stale(NOW) and st.stale(NOW + 3.0)
    assert st.rate_hz(NOW + 20.0) == 0.0
    h = History(max_points=100)
    for k in range(1000):
        h.add(float(k), 1.0 - k / 1000)
    assert len(h.points) <= 101 and h.points[-1][0] >= 990
    v = h.resample(10)
    assert len(v) == 10 and v[0] > v[-1]
    h.add(5.0, 0.5)                              # time jumped back (a new run): restart
    assert h.points == [(5.0, 0.5)]
    assert sparkline([0.0, 0.5, 1.0, math.nan, math.inf], 0, 1) == "▁▅█  "


def test_echo_format_like_ros2_topic_echo():
    e = estimate(12, 0.5)
    text = format_message(e)
    assert text.startswith("header:\n  stamp:\n    sec: 12\n")
    assert "range_upper_m: .inf\n" in text and text.endswith("---\n")
    assert format_message(e, "soc") == "0.5\n---\n"
    assert format_message(e, "header.stamp") == "sec: 12\nnanosec: 0\n---\n"
    st = EstimatorState()
    st.covariance[4] = 2.5
    assert format_message(st, "covariance").splitlines()[4] == "- 2.5"
    assert field_value(DiagnosticArray(status=[DiagnosticStatus(message="m")]),
                       "status.0.message") == "m"
    with pytest.raises(KeyError, match="has no 'soc_pct'.*soc_std"):
        field_value(e, "soc_pct")


def test_progress_line_and_quiet(monkeypatch):
    line = status_text(1500.0, 3000.0, 10.0)
    assert "1,500/3,000 sim s" in line and "150x" in line and "ETA 0:10" in line
    unknown = status_text(5.0, math.nan, 1.0, unit="steps")
    assert "ETA" not in unknown and "5 steps  5.0 steps/s  0:01 elapsed" in unknown
    buf = io.StringIO()
    with Progress(100.0, "run", stream=buf, quiet=False) as bar:
        bar(50.0)
        bar.write("a log line")
        bar(100.0)
    out = buf.getvalue()      # not a terminal: the log lines, and the final bar line once
    assert "a log line\n" in out and "50/100" not in out
    assert out.count("100/100 sim s") == 1 and out.count("100%") == 1

    class Terminal(io.StringIO):
        def isatty(self):
            return True
    tty = Terminal()
    with Progress(100.0, "run", stream=tty, quiet=False) as bar:
        bar(50.0)
        time.sleep(0.3)             # rich redraws a terminal's line about 10 times a second
        bar(100.0)
    assert "50/100 sim s" in tty.getvalue() and "100/100 sim s" in tty.getvalue()
    monkeypatch.setenv("UAV_PROP_QUIET", "1")
    buf = io.StringIO()
    with Progress(100.0, "run", stream=buf) as bar:
        bar(50.0)
    assert buf.getvalue() == ""


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_every_subcommand_has_help(name, capsys):
    try:
        rc = cli.main([name, "--help"])
    except SystemExit as exc:      # argparse's --help
        rc = exc.code
    out = capsys.readouterr().out
    assert rc == 0
    assert f"usage: uav_prop {name}" in out, out[:300]


def test_top_level_help_and_import_without_a_converter(capsys, monkeypatch):
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    for name in cli.COMMANDS:
        assert re.search(rf"^\s+{name}\s", out, re.M), name
    import importlib
    real = importlib.import_module

    def missing(name, *a, **k):
        if name == "uav_prop_model.bags.ulog":
            raise ModuleNotFoundError(name=name)
        return real(name, *a, **k)
    monkeypatch.setattr(importlib, "import_module", missing)
    assert cli.main(["import", "flight.ulg", "--out", "x"]) == 2
    assert "converter for .ulg logs" in capsys.readouterr().err
    assert cli.main(["import", "notes.txt"]) == 2


def test_uav_prop_is_on_path_after_env_sh():
    exe = shutil.which("uav_prop")
    if exe is None and not os.environ.get("COLCON_PREFIX_PATH"):
        pytest.skip("not in a sourced workspace (source scripts/env.sh or install/setup.bash)")
    assert exe is not None, "uav_prop not on PATH: the colcon hook (colcon.pkg) is not installed"
    assert Path(exe).parent.name == "uav_prop_model"     # install/uav_prop_model/lib/...
    assert shutil.which("estimator_node") is not None
