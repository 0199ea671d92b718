"""Ctrl-C on bringup is a clean exit 0, no traceback (issue 12), at any moment, start-up
included (issue 28); on a real aircraft (``--only propulsion_node,estimator_node``) the nodes
run on the system clock."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("only,speed,after_s", [
    (None, "1", 4.0), ("propulsion_node,estimator_node", "1", 4.0),
    (None, "1", 0.5), (None, "1", 1.5),     # start-up: imports, nodes being built, discovery
    (None, "0", 6.0)])                       # lockstep: the signal lands inside a callback
def test_ctrl_c_exits_0_without_traceback(only, speed, after_s):
    """Exit 0 with nothing alarming on stderr: no traceback and no ``[FATAL] ... Exception
    in 'subscriptions' callback`` (a KeyboardInterrupt raised inside a callback, which the
    executor logs and goes on; seen with ``--speed 0`` before the signal was a flag)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(160 + os.getpid() % 40),
               PYTHONPATH=str(ROOT / "src" / "uav_prop_model") + os.pathsep +
               os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "uav_prop_model.cli.bringup", "--speed", speed]
    if only:
        cmd += ["--only", only]
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    time.sleep(after_s)
    assert p.poll() is None, p.communicate()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert p.returncode == 0, err[-2000:]
    assert "Traceback" not in err and "FATAL" not in err, err[-2000:]


def test_graph_without_player_runs_on_the_system_clock():
    rclpy = pytest.importorskip("rclpy")
    from uav_prop_model.ros.graph import Graph
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=200 + os.getpid() % 30)
    try:
        g = Graph(ctx, nodes=("propulsion_node", "estimator_node"), use_sim_time=False)
        for n in g.nodes.values():
            assert n.get_parameter("use_sim_time").value is False
        g.shutdown()
    finally:
        rclpy.shutdown(context=ctx)


def test_spin_after_the_context_is_shut_down_is_an_external_shutdown():
    """Ctrl-C during discovery: rclpy's SIGINT handler shuts the context down while
    wait_for_discovery polls publishers; that is ExternalShutdownException (bringup's clean
    exit 0), not RCLError "publisher's context is invalid" from the poll (seen once in a
    full-suite run as a traceback from test_ctrl_c_exits_0_without_traceback)."""
    rclpy = pytest.importorskip("rclpy")
    from rclpy.executors import ExternalShutdownException
    from uav_prop_model.ros.graph import Graph
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=200 + os.getpid() % 30)
    g = Graph(ctx, nodes=("propulsion_node", "battery_sim", "estimator_node",
                          "mission_player"), use_sim_time=True)
    try:
        rclpy.shutdown(context=ctx)
        with pytest.raises(ExternalShutdownException):
            g.wait_for_discovery(1.0)
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)
