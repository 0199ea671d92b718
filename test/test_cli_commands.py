"""The `uav_prop` command behaves like the ros2 commands (issue 28, item 4): -r/--remap takes
one value and repeats, --version, every --help before the heavy imports and without markup,
echo says what it waits for and suggests the nearest topic, record's defaults cover every
reader, import names its formats."""
from __future__ import annotations

import json
import os
import random
import re
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from uav_prop_model.bags.io import bag_info
from uav_prop_model.bench.cli_speed import HEAVY, help_run
from uav_prop_model.cli import main as cli

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"
# calibrate's help prints the fit's term lists and segment criteria, defined in the
# identification modules, which are numpy code (scipy is imported only to fit)
HELP_MAY_IMPORT = {"calibrate": {"numpy"}}


def _env(**extra) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT / "src" / "uav_prop_model"), os.environ.get("PYTHONPATH", "")]))
    env.update(extra)
    return env


def _help(argv: list[str], capsys) -> str:
    try:
        rc = cli.main(argv)
    except SystemExit as exc:        # argparse's --help
        rc = exc.code
    out = capsys.readouterr().out
    assert rc == 0, out[-500:]
    return out


# -- 1. -r/--remap: one value, repeatable ------------------------------------------------------

def test_remap_does_not_swallow_the_bag(tmp_path, capsys):
    """The issue's command: the bag after --remap is the bag, not a second remap."""
    from uav_prop_model.bags.replay import build_parser as replay_parser
    from uav_prop_model.cli.dash import build_parser as dash_parser
    from uav_prop_model.cli.offline import parse_args as offline_args

    a = offline_args(["--remap", "a:=b", "bags/docile", "--out", "/tmp/x"])
    assert (a.bag, a.remap, a.out) == ("bags/docile", ["a:=b"], "/tmp/x")
    b = replay_parser().parse_args(["-r", "/x:=/y", "bags/docile", "--remap", "/u:=/v"])
    assert (b.bag, b.remap) == ("bags/docile", ["/x:=/y", "/u:=/v"])
    assert dash_parser().parse_args(["-r", "/a:=/b", "-r", "/c:=/d"]).remap == ["/a:=/b",
                                                                             "/c:=/d"]
    # through `uav_prop`: no "required: bag"; the remap itself is what is refused
    rc = cli.main(["offline", "--remap", "a:=b", str(BAG), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert rc == 2 and "required" not in err and "'a:=b'" in err and "absolute" in err, err


def test_two_remaps_both_apply(tmp_path, capsys):
    out = tmp_path / "o"
    rc = cli.main(["offline", str(BAG), "--out", str(out), "-r", "/mavros/battery:=/battery",
                   "-r", "/sim/battery_truth:=/truth", "--duration", "5", "--no-report"])
    assert rc == 0, capsys.readouterr().err
    topics = set(bag_info(out).topics)
    assert {"/battery", "/truth", "/uav_prop/endurance"} <= topics, topics
    assert not {"/mavros/battery", "/sim/battery_truth"} & topics


# -- 2. --version -------------------------------------------------------------------------------

@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version_is_package_xml_s(flag):
    xml = (ROOT / "src" / "uav_prop_model" / "package.xml").read_text()
    version = re.search(r"<version>\s*([^<\s]+)\s*</version>", xml).group(1)
    p = subprocess.run([sys.executable, "-m", "uav_prop_model.cli.main", flag],
                       capture_output=True, text=True, env=_env(), timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == f"uav_prop {version}", p.stdout + p.stderr


# -- 3. help before the heavy imports -----------------------------------------------------------

@pytest.mark.parametrize("name", [""] + list(cli.COMMANDS))
def test_help_imports_no_heavy_module(name):
    """A fresh `uav_prop SUB --help` imports none of rclpy, numpy, scipy, matplotlib,
    filterpy (the speed figures: python -m uav_prop_model.bench.cli_speed)."""
    wall_s, heavy, rc = help_run(([name] if name else []) + ["--help"])
    assert rc == 0
    allowed = HELP_MAY_IMPORT.get(name, set())
    assert set(heavy) - allowed == set(), f"uav_prop {name} --help imported {heavy}"
    assert set(HEAVY) >= allowed


def test_the_help_speed_bench_times_every_subcommand():
    from uav_prop_model.bench.cli_speed import subcommands
    assert subcommands() == list(cli.COMMANDS)


# -- 4. help texts without markup ---------------------------------------------------------------

MARKUP = re.compile(r"``|`|:[a-z]+:`|\*\*|(?<![\w*])\*\w[^*\n]*\w\*(?![\w*])")


@pytest.mark.parametrize("name", [""] + list(cli.COMMANDS))
def test_help_has_no_markup(name, capsys):
    out = _help(([name] if name else []) + ["--help"], capsys)
    bad = [line for line in out.splitlines() if MARKUP.search(line)]
    assert not bad, f"uav_prop {name} --help shows markup:\n" + "\n".join(bad)


def test_plain_removes_rst():
    assert cli.plain("runs :func:`~uav_prop_model.bags.offline.run_offline` (``--remap``, "
                     ":mod:`.demo_plots`, `make demo`, *actual*)") == \
        "runs run_offline (--remap, demo_plots, make demo, actual)"
    assert cli.plain("x * y and 2*3") == "x * y and 2*3"


# -- 7. import names its formats -----------------------------------------------------------------

def test_import_help_names_the_formats(capsys):
    out = _help(["import", "--help"], capsys)
    from uav_prop_model.bags.importers import IMPORTERS
    for suffix in IMPORTERS:
        assert suffix in out, suffix
    assert "ULog" in out and "DataFlash" in out and "ulog2csv" in out


# -- 6. record's default topics: every topic a reader reads -------------------------------------

def _layout_topics() -> dict[str, set[str]]:
    fox = json.loads((ROOT / "docs" / "foxglove_layout.json").read_text())
    strings: list[str] = []

    def walk(x):
        if isinstance(x, dict):
            for k, v in x.items():
                walk(k)
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, str):
            strings.append(x)
    walk(fox)
    foxglove = {re.split(r"[.{\[]", s, maxsplit=1)[0] for s in strings
                if re.match(r"^/[a-z_]+(/[a-z_]+)*([.{\[]|$)", s)}
    pj = ET.parse(ROOT / "docs" / "plotjuggler_layout.xml").getroot()
    selected = {t for e in pj.iter("selected_topics") for t in e.get("value").split(";") if t}
    curves = [e.get("name") for e in pj.iter("curve")]
    # every curve is a field of a subscribed topic
    assert all(any(c.startswith(t + "/") for t in selected) for c in curves), curves
    return {"foxglove": foxglove, "plotjuggler": selected}


def _report_topics() -> set[str]:
    from uav_prop_model.report import data
    consts = {v for k, v in vars(data).items() if k.isupper() and isinstance(v, str)
              and v.startswith("/")}
    return consts | set(data.COLUMNS)


def test_record_defaults_cover_every_reader():
    from uav_prop_model.bags.record import DEFAULT_TOPICS
    from uav_prop_model.cli.dash_state import TOPICS as DASH

    readers = dict(_layout_topics(), report=_report_topics(),
                   dashboard={topic for topic, _ in DASH.values()})
    assert len(readers["foxglove"]) >= 5 and "/diagnostics" in readers["report"]
    missing = {who: sorted(t - set(DEFAULT_TOPICS)) for who, t in readers.items()
               if t - set(DEFAULT_TOPICS)}
    assert not missing, f"read but not recorded by default: {missing}"
    from uav_prop_model.bags.record import build_parser as record_parser
    text = record_parser().format_help()
    assert "/diagnostics" in text and "/uav_prop/plan_forecast" in text


# -- 5. echo: what it waits for, where; the nearest topic ---------------------------------------

def _echo(args: list[str], domain: int, remind_s: float | None = None, timeout=30):
    code = ("import sys\nimport uav_prop_model.cli.echo as e\n"
            + (f"e.REMIND_S = {remind_s}\n" if remind_s else "")
            + f"sys.exit(e.main({args!r}))\n")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env=_env(ROS_DOMAIN_ID=str(domain)))


def test_echo_nearest_topic_table():
    from uav_prop_model.cli.echo import KNOWN_TYPES, nearest_topic
    assert nearest_topic("/uav_prop/endurence", KNOWN_TYPES) == "/uav_prop/endurance"
    assert nearest_topic("/diagnostic", KNOWN_TYPES) == "/diagnostics"
    assert nearest_topic("/completely/else", KNOWN_TYPES) is None
    assert "/diagnostics" in KNOWN_TYPES and "/uav_prop/plan_forecast" in KNOWN_TYPES


def test_echo_mistyped_topic_suggests_the_nearest():
    dom = random.randint(100, 200)
    t0 = time.monotonic()
    p = _echo(["/uav_prop/endurence"], dom)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 2, err
    assert time.monotonic() - t0 < 4.5          # not the 5 s --wait-type of an unknown name
    assert f"on DDS domain {dom}" in err and "Did you mean /uav_prop/endurance?" in err, err


def test_echo_on_an_empty_domain_says_it_waits():
    dom = random.randint(100, 200)
    p = _echo(["/uav_prop/battery_estimate", "--timeout", "4"], dom, remind_s=0.7)
    out, err = p.communicate(timeout=30)
    lines = err.splitlines()
    assert p.returncode == 1 and out == ""
    assert lines[0].startswith(f"waiting for /uav_prop/battery_estimate "
                               f"(sensor_msgs/msg/BatteryState) on DDS domain {dom}"), err
    assert "Ctrl-C to stop" in lines[0]
    assert sum("still waiting" in x and "no publisher" in x for x in lines) >= 2, err
    assert "no message on /uav_prop/battery_estimate within 4 s" in lines[-1], err


def test_echo_gets_a_best_effort_publisher_that_starts_late():
    """The subscription waits for the publisher and adapts to it: a sensor-QoS (best effort)
    /battery that appears 1.5 s after echo started is printed (--wait-type is for the type of
    a foreign topic; before, it also ended the wait for a publisher of a known one, and a
    reliable subscription made then never matched the best-effort publisher)."""
    rclpy = pytest.importorskip("rclpy")
    from sensor_msgs.msg import BatteryState
    from uav_prop_model.ros.topics import sensor_qos

    dom = random.randint(100, 200)
    p = _echo(["/battery", "--once", "--field", "voltage", "--timeout", "20",
                 "--wait-type", "0.5"], dom)
    time.sleep(1.5)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=dom)
    node = rclpy.create_node("late_battery", context=ctx)
    try:
        pub = node.create_publisher(BatteryState, "/battery", sensor_qos())
        msg = BatteryState(voltage=11.5)
        t_end = time.monotonic() + 20
        while p.poll() is None and time.monotonic() < t_end:
            pub.publish(msg)
            time.sleep(0.1)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    out, err = p.communicate(timeout=10)
    assert p.returncode == 0, err
    assert out.startswith("11.5\n---"), out
