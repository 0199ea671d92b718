"""Ctrl-C at any moment of the demo (issue 28): during the imports, during start-up and in the
middle of the flight it exits 130 without a traceback (before: a ``[FATAL] ... Exception in
'subscriptions' callback`` traceback, or a KeyboardInterrupt one from an import, and an empty
output folder), leaving a bag the bag reader opens and a summary marked interrupted with what
was flown so far. The node processes exit on SIGINT at any moment too, with no traceback."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
from uav_prop_model.bags.io import BagReader  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DEMO = [sys.executable, "-m", "uav_prop_model.cli.demo"]
UAV_PROP = [sys.executable, "-m", "uav_prop_model.cli.main", "demo"]


def _env() -> dict:
    return dict(os.environ, UAV_PROP_QUIET="1", PYTHONPATH=str(ROOT / "src" / "uav_prop_model")
                + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _interrupt(cmd: list[str], after_s: float, timeout_s: float = 60.0):
    """Start ``cmd``, SIGINT it ``after_s`` later; (rc, stdout, stderr, seconds to exit)."""
    p = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, cwd=ROOT)
    time.sleep(after_s)
    assert p.poll() is None, ("exited before the signal", p.communicate())
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    try:
        out, err = p.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        p.kill()
        out, err = p.communicate()
        pytest.fail(f"still running {timeout_s} s after SIGINT:\n{err[-3000:]}")
    return p.returncode, out, err, time.monotonic() - t0


def _check_interrupted_demo(out_dir: Path, rc, out, err) -> dict:
    assert rc == 130, (rc, out[-2000:], err[-3000:])
    assert "Traceback" not in err and "FATAL" not in err, err[-3000:]
    with BagReader(out_dir / "bag") as bag:           # readable, even if empty
        counts = {t: i.count for t, i in bag.info.topics.items()}
        last_fc = [m.log_time_ns * 1e-9 for m in bag.messages(["/uav_prop/flight_condition"])]
    s = json.loads((out_dir / "summary.json").read_text())
    assert s["interrupted"]["signal"] == "SIGINT", s["interrupted"]
    assert "INTERRUPTED (SIGINT)" in (out_dir / "summary.txt").read_text()
    assert s["figures"] == []
    # what the summary says the bag got is what the bag holds
    for topic, n in s["pacing"]["received_by_receiver"].get("bag", {}).items():
        assert counts.get(topic, 0) == n, (topic, counts, n)
    s["_bag_counts"], s["_bag_fc_times"] = counts, last_fc
    return s


@pytest.mark.parametrize("cmd,after_s", [(UAV_PROP, 0.5), (DEMO, 0.5), (UAV_PROP, 1.5)],
                         ids=["uav_prop-0.5s", "python-m-0.5s", "uav_prop-1.5s"])
def test_ctrl_c_during_start_up(tmp_path, cmd, after_s):
    out_dir = tmp_path / "demo"
    rc, out, err, _ = _interrupt(cmd + ["--speed", "0", "--out", str(out_dir), "--domain-id",
                                        str(140 + os.getpid() % 20)], after_s)
    s = _check_interrupted_demo(out_dir, rc, out, err)
    assert s["interrupted"]["during"] in ("start-up", "the flight")
    assert s["sim_s"] == pytest.approx(s["interrupted"]["sim_s_reached"], abs=1e-3)


def test_ctrl_c_in_the_middle_of_the_flight(tmp_path):
    """30 s into a paced run (docile at 20x: 150 s of wall time if it ran to the end)."""
    out_dir = tmp_path / "demo"
    rc, out, err, _ = _interrupt(DEMO + ["--speed", "20", "--out", str(out_dir), "--domain-id",
                                         str(160 + os.getpid() % 20)], 30.0)
    s = _check_interrupted_demo(out_dir, rc, out, err)
    stop = s["interrupted"]
    assert stop["during"] == "the flight"
    assert 0.0 < stop["sim_s_reached"] < stop["sim_s_planned"] == 3000.0
    # the summary so far: the figures of what was flown, on every sample published
    assert s["_bag_counts"]["/uav_prop/flight_condition"] > 100
    assert s["_bag_fc_times"][-1] == pytest.approx(stop["sim_s_reached"], abs=1.0)
    assert 0.0 < s["final_soc_true"] < 1.0 and 0.0 < s["final_soc_est"] < 1.0
    assert s["soc_rmse_after_120s"] is not None
    assert s["metric_samples_by_topic"]["/sim/battery_truth"] == \
        s["pacing"]["published_by_topic"]["/sim/battery_truth"]


NODE_MODULES = {"estimator_node": "uav_prop_model.ros.estimator_node",
                "propulsion_node": "uav_prop_model.ros.propulsion_node"}


@pytest.mark.parametrize("after_s", [0.3, 4.0], ids=["while-importing", "spinning"])
@pytest.mark.parametrize("node", sorted(NODE_MODULES))
@pytest.mark.parametrize("how", ["console-script", "python-m"])
def test_node_exits_on_sigint(node, after_s, how):
    """The console script's entry (setup.py: ros.entry_points) and ``python -m``: exit 0
    within a few seconds, no traceback, whether the signal comes while the module (rclpy,
    scipy, the model tables) is still importing or while the node spins."""
    cmd = ([sys.executable, "-c", "import sys; from uav_prop_model.ros import entry_points; "
            f"sys.exit(entry_points.{node}())"] if how == "console-script"
           else [sys.executable, "-m", NODE_MODULES[node]])
    cmd += ["--ros-args", "-p", "use_sim_time:=false"]
    rc, out, err, took = _interrupt(cmd, after_s, timeout_s=15.0)
    assert rc in (0, 130), (rc, err[-3000:])
    assert "Traceback" not in err and "FATAL" not in err, err[-3000:]
    assert took < 5.0, took


def test_the_console_scripts_go_through_the_light_entry_points():
    """setup.py points the node scripts at ros.entry_points, which catches the signal before
    the node's heavy module is imported (the structural cause of a clean early Ctrl-C)."""
    text = (ROOT / "src" / "uav_prop_model" / "setup.py").read_text()
    for script in ("propulsion_node", "estimator_node", "mission_player", "battery_sim",
                   "mavlink_bridge"):
        assert f'"{script} = uav_prop_model.ros.entry_points:{script}"' in text, script
    from uav_prop_model.ros import entry_points
    cmd = [sys.executable, "-c", "import sys, uav_prop_model.ros.entry_points; "
           "print('rclpy' in sys.modules, 'scipy' in sys.modules)"]
    r = subprocess.run(cmd, env=_env(), capture_output=True, text=True, timeout=30)
    assert r.stdout.split() == ["False", "False"], r
    assert set(entry_points.MODULES) == {"propulsion_node", "estimator_node", "mission_player",
                                         "battery_sim", "mavlink_bridge"}


def test_caught_notes_the_signal_and_restores_the_handlers():
    """In process: inside ``caught()`` a SIGINT raises nothing and is noted (exit code 130);
    a third one is a KeyboardInterrupt after all; after the block the handlers are back."""
    from uav_prop_model import interrupt
    before = signal.getsignal(signal.SIGINT)
    with interrupt.caught() as stop:
        assert not stop and stop.exit_code == 0
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        assert stop and stop.name == "SIGINT" and stop.exit_code == 130
        with interrupt.caught() as inner:             # nested: the same flag
            assert inner is stop
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)
    assert signal.getsignal(signal.SIGINT) is before


def test_an_unflown_rest_is_not_extrapolated():
    """The shared metrics (report.metrics.truth_metrics, the demo's and the report's) continue a
    truth that ends above the reserve at its own rate; the demo interrupted before the
    mission's end asks them not to (``extend=False``): the rest was not flown."""
    import numpy as np
    from uav_prop_model.report.metrics import truth_metrics
    t = np.arange(0.0, 600.0, 1.0)
    truth = 0.95 - t * 2e-4                       # 0.83 at the end: above the 0.2 reserve
    est = dict(est_t_s=t, est_soc=truth + 0.001, est_valid=np.ones_like(t),
               endurance_s=(truth - 0.2) / 2e-4, lower_s=(truth - 0.25) / 2e-4,
               upper_s=(truth - 0.15) / 2e-4, reserve=0.2, truth_t_s=t, truth_soc=truth)
    flown = truth_metrics(**est)
    assert flown["t_reserve_rule"].startswith("extrapolated")
    assert flown["t_reserve_true_s"] == pytest.approx(3750.0, rel=1e-6)
    assert flown["endurance_err_median_frac"] == pytest.approx(0.0, abs=1e-6)
    stopped = truth_metrics(**est, extend=False)
    assert stopped["t_reserve_true_s"] is None and "not reached" in stopped["t_reserve_rule"]
    assert stopped["endurance_err_median_frac"] is None
    assert stopped["soc_rmse_after_120s"] == pytest.approx(0.001, rel=1e-6)
