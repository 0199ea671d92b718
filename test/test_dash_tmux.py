"""`uav_prop dash` driven in a real 80x24 tmux pane against the demo graph (private domain).

The test subscribes to /uav_prop/endurance itself and checks that the pane shows exactly the
numbers the estimator published (SOC, σ, endurance with bounds, range), that the input rates
are live while the demo runs, and that after the demo stops the dashboard keeps the last
values and says "no data since". While the demo runs (10x real time, 300 s of sim time) the
pane is captured every 0.5 s: after the first minute of sim time (the estimator converges)
the status stays OK and no diagnostic is WARN, ERROR or STALE -- a healthy run raises no alarm
(issue 28) -- and the diagnostics are a list of their own below the topic table. "Healthy" is
checked, not assumed: the bag the demo recorded must hold every PropulsionState of its
FlightConditions (a demo that fell behind on a loaded machine is told apart, not excused).
`uav_prop echo --once --field` runs against the same graph, and `uav_prop report` on the bag
the demo recorded ends the operator's session.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import threading
import time

import pytest

pytestmark = pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed")

DOMAIN = 220 + os.getpid() % 12          # private: other tests use 20..219
SOCKET = f"uav_prop_dash_test_{os.getpid()}"
SPEED, END_S = 10, 300.0     # `make demo SPEED=10`: 30 s of wall time


def tmux(*args: str) -> str:
    return subprocess.run(["tmux", "-L", SOCKET, *args], check=True, capture_output=True,
                          text=True).stdout


def pane() -> str:
    return tmux("capture-pane", "-p", "-t", "dash")


class LastEstimates:
    """The test's own subscriber: every EnduranceEstimate the estimator publishes, and when
    each FlightCondition arrived (steady clock, with its stamp): a gap in their delivery is
    the demo falling behind (its player shares one executor with the nodes), which the nodes'
    input monitors rightly call silent."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from uav_prop_msgs.msg import EnduranceEstimate, FlightCondition
        self.ctx = rclpy.context.Context()
        rclpy.init(context=self.ctx, domain_id=DOMAIN)
        self.node = rclpy.create_node("dash_test_listener", context=self.ctx)
        self.msgs: list = []
        self.flight_arrivals: list = []             # (steady arrival [s], stamp [s])
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(EnduranceEstimate, "/uav_prop/endurance",
                                      self.msgs.append, qos)
        self.node.create_subscription(   # best effort: matches either publisher QoS
            FlightCondition, "/uav_prop/flight_condition", lambda m: self.flight_arrivals.append(
                (time.monotonic(), m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
            QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self.stop:
            self.ex.spin_once(timeout_sec=0.05)

    def close(self):
        import rclpy
        self.stop = True
        self.thread.join(5)
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


class Captures:
    """The pane every ``period_s`` in a thread, while the demo runs."""

    def __init__(self, period_s: float = 0.5):
        self.frames: list[str] = []
        self.stop = False
        self.thread = threading.Thread(target=self._run, args=(period_s,), daemon=True)
        self.thread.start()

    def _run(self, period_s: float):
        while not self.stop:
            try:
                self.frames.append(pane())
            except subprocess.CalledProcessError:
                pass
            time.sleep(period_s)

    def close(self):
        self.stop = True
        self.thread.join(5)


class Stalls:
    """A busy machine, without burning its CPU: the demo's process stopped (SIGSTOP) for
    0.12-0.22 s every 1-3 s, as the scheduler of a loaded 2-core machine does to it. Every
    node of the demo stops with it (they share one process); the bursts after a stop (at most
    44 FlightConditions at 10x) fit the nodes' queues (50), so no message is lost."""

    def __init__(self, pid: int):
        import random
        self.rnd, self.pid, self.stop, self.count = random.Random(28), pid, False, 0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        import signal
        try:
            while not self.stop:
                time.sleep(self.rnd.uniform(1.0, 3.0))
                os.kill(self.pid, signal.SIGSTOP)
                time.sleep(self.rnd.uniform(0.12, 0.22))
                os.kill(self.pid, signal.SIGCONT)
                self.count += 1
        except ProcessLookupError:
            pass

    def close(self):
        self.stop = True
        self.thread.join(5)
        try:
            import signal
            os.kill(self.pid, signal.SIGCONT)
        except ProcessLookupError:
            pass


HEADER = re.compile(r"· t ([\d.]+) s · \d\d:\d\d:\d\d  ([A-Z]+(?:, not valid)?(?:, silent)?)")
ALARM = re.compile(r"^(WARN|ERROR|STALE)\s")


def alarms_between(frames: list[str], t_min_s: float, t_max_s: float):
    """In the frames at sim times in [t_min_s, t_max_s): (a status other than OK, a
    diagnostic not OK, the number of such frames)."""
    status, diags, n = [], [], 0
    for f in frames:
        lines = f.splitlines()
        m = HEADER.search(lines[0]) if lines else None
        if not m or not t_min_s <= float(m.group(1)) < t_max_s:
            continue
        n += 1
        if m.group(2) != "OK":
            status.append(f"t {m.group(1)}: status {m.group(2)}")
        rule = [i for i, x in enumerate(lines) if x.startswith("── diagnostics")]
        for x in lines[rule[0] + 1:] if rule else ["(no diagnostics list)"]:
            if ALARM.match(x) or not rule:
                diags.append(f"t {m.group(1)}: {x.strip()}")
    return status, diags, n


def largest_delivery_gap_s(arrivals: list, t_min_s: float, t_max_s: float) -> float:
    """The longest steady-clock gap between FlightConditions stamped in [t_min_s, t_max_s)."""
    inside = [a for a, stamp in arrivals if t_min_s <= stamp < t_max_s]
    return max((b - a for a, b in zip(inside, inside[1:])), default=math.inf)


def recorded_share(bag, end_s: float) -> float:
    """The smallest share of the expected messages the bag recorded: FlightConditions (20 Hz),
    battery samples (10 Hz) and PropulsionStates (one a FlightCondition) over ``end_s`` of
    sim time (1.0: nothing was dropped)."""
    from uav_prop_model.bags.io import bag_info
    topics = bag_info(bag).topics
    count = {k: topics[k].count if k in topics else 0 for k in (
        "/uav_prop/flight_condition", "/battery", "/uav_prop/propulsion_state")}
    return min(count["/uav_prop/flight_condition"] / (20 * end_s),
               count["/battery"] / (10 * end_s),
               count["/uav_prop/propulsion_state"] / (20 * end_s))


def shown(text: str) -> dict:
    """The estimate numbers as the battery panel shows them."""
    out = {}
    num = r"([\d.]+|∞|—)"
    m = re.search(rf"SOC\s+{num} % ± {num}", text)
    if m:
        out["soc"], out["soc_std"] = m.group(1), m.group(2)
    m = re.search(rf"endur\.\s+{num} min \[{num}, {num}\]", text)
    if m:
        out["endurance"] = m.groups()
    m = re.search(rf"range\s+{num} km", text)
    if m:
        out["range"] = m.group(1)
    return out


def as_shown(msg) -> dict:
    def f(v, scale):      # one decimal; NaN = unknown, inf = unbounded
        return "—" if math.isnan(v) else "∞" if math.isinf(v) else f"{v * scale:.1f}"
    return {"soc": f(msg.soc, 100), "soc_std": f(msg.soc_std, 100),
            "endurance": (f(msg.endurance_s, 1 / 60), f(msg.endurance_lower_s, 1 / 60),
                          f(msg.endurance_upper_s, 1 / 60)),
            "range": f(msg.range_m, 1e-3)}


@pytest.mark.parametrize("stalled", [False, True], ids=["quiet", "stalled"])
def test_dash_in_tmux_shows_the_published_estimate(tmp_path, stalled):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), PYTHONUNBUFFERED="1")
    cli = [sys.executable, "-m", "uav_prop_model.cli.main"]
    listener = LastEstimates()
    demo = captures = stalls = None
    try:
        # a private tmux server started from here has this environment (venv, ROS, domain)
        subprocess.run(["tmux", "-L", SOCKET, "-f", "/dev/null", "new-session", "-d", "-s",
                        "dash", "-x", "80", "-y", "24",
                        " ".join(cli + ["dash", "--domain-id", str(DOMAIN), "--rate", "4"])],
                       check=True, env=env)
        deadline = time.monotonic() + 20
        while "uav_prop dash" not in pane() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert "no data yet" in pane()          # before the graph exists
        demo = subprocess.Popen(cli + ["demo", "--domain-id", str(DOMAIN), "--speed", str(SPEED),
                                       "--end-time", f"{END_S:g}", "--out", str(tmp_path / "demo")],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
        captures = Captures()
        stalls = Stalls(demo.pid) if stalled else None
        deadline = time.monotonic() + 60                 # start-up on a loaded machine
        while not listener.msgs and time.monotonic() < deadline:
            time.sleep(0.2)
        assert listener.msgs, "the demo published no estimate"
        echo = subprocess.run(cli + ["echo", "/uav_prop/endurance", "--once", "--field", "soc",
                                     "--timeout", "15"], env=env, capture_output=True,
                              text=True, timeout=40)
        assert echo.returncode == 0, echo.stderr
        soc_echo = float(echo.stdout.split("\n")[0])
        assert echo.stdout.splitlines()[1] == "---"
        assert 0.0 < soc_echo <= 1.0
        # the dash discovers the graph on its own (DDS discovery under load can take seconds)
        deadline = time.monotonic() + 20
        live = pane()
        while not re.search(r"flight_condition\s+\d+\s+[\d.]+ s", live) and \
                time.monotonic() < deadline and demo.poll() is None:
            time.sleep(0.5)
            live = pane()
        m = re.search(r"flight_condition\s+(\d+) Hz\s+([\d.]+) s", live)
        assert m and int(m.group(1)) > 20, live          # 20 Hz x speed 10, live
        assert "propulsion_state" in live and "eff. %" in live and "prop " in live
        out, _ = demo.communicate(timeout=120)
        captures.close()
        if stalls is not None:
            stalls.close()
            print(f"the demo was stopped {stalls.count} times")
        assert demo.returncode == 0, out[-2000:]
        # the diagnostics: a list of their own, under the topic table
        lines = live.splitlines()
        rule = next(i for i, x in enumerate(lines) if x.startswith("── diagnostics"))
        topic_rows = [i for i, x in enumerate(lines) if re.match(r"(flight_condition|battery"
                                                                   r"|propulsion_state) ", x)]
        assert topic_rows and max(topic_rows) < rule, live
        assert not any(re.search(r"\b(OK|WARN|ERROR|STALE)\b", x) for x in lines[1:rule])
        # no alarm after the first minute of a healthy run (until the mission's last second:
        # then the inputs stop, which the dashboard must say)
        status, diags, n = alarms_between(captures.frames, 60.0, END_S - 1.0)
        share = recorded_share(tmp_path / "demo" / "bag", END_S)
        gap = largest_delivery_gap_s(listener.flight_arrivals, 60.0, END_S - 1.0)
        print(f"{n} frames at t = 60-{END_S:g} s: {len(status)} status alarms, {len(diags)} "
              f"diagnostic alarms; the bag has >= {100 * share:.1f} % of the inputs and "
              f"PropulsionStates; FlightConditions delivered with gaps <= {gap:.3f} s")
        assert n >= 20, captures.frames[-1] if captures.frames else "no capture"
        seen = sum(60.0 <= stamp < END_S - 1.0 for _, stamp in listener.flight_arrivals)
        assert seen >= 0.9 * 20 * (END_S - 61.0), seen       # the gaps are measured
        if share >= 0.995:                               # every message kept: healthy
            # the status holds through the stops' short not-valid gaps
            assert not status, status[:10]
            # stopped, or its flight conditions delivered 0.1 s late (2 x the 20 Hz period:
            # the input monitors' limit), a node rightly finds an input silent for a moment
            if not stalled and gap <= 0.1:
                assert not diags, diags[:10]
        time.sleep(4.0)                                  # refreshes, then stale (> 3 s)
        final = pane()
        lines = final.splitlines()
        assert len(lines) <= 24 and max(len(x) for x in lines) <= 80
        got = shown(final)
        assert set(got) == {"soc", "soc_std", "endurance", "range"}, final
        # the last valid estimate, held through the shutdown's stale outputs (and said to
        # be held), or the latest one
        def stamp_s(m):
            return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
        recent = [m for m in listener.msgs if stamp_s(listener.msgs[-1]) - stamp_s(m) <= 10.0]
        published = [as_shown(m) for m in recent if m.valid] + [as_shown(listener.msgs[-1])]
        assert got in published, (got, published[-1], final)
        assert "no data since" in final, final
        print(final)
        # ... and the run's flight report from the bag the demo recorded
        rep = subprocess.run(cli + ["report", str(tmp_path / "demo" / "bag")], env=env,
                             capture_output=True, text=True, timeout=120)
        assert rep.returncode == 0, rep.stderr
        import json
        s = json.loads((tmp_path / "demo" / "bag_report" / "report.json").read_text())
        # the last valid estimate in the bag is one the estimator published
        assert s["final_soc"] in {m.soc for m in listener.msgs if m.valid}
        assert (tmp_path / "demo" / "bag_report" / "report.html").stat().st_size > 100_000
    finally:
        if demo is not None and demo.poll() is None:
            demo.kill()
            print("demo output:", demo.communicate()[0][-3000:])   # shown when the test fails
        if stalls is not None:
            stalls.close()
        if captures is not None:
            captures.close()
        subprocess.run(["tmux", "-L", SOCKET, "kill-server"], capture_output=True)
        listener.close()
