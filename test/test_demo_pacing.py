"""A paced demo that falls behind says so (issue 28): ``make demo SPEED=10`` on a busy machine
dropped 62 % of the PropulsionStates while the summary read as a normal run. Every message is
counted where it is published and where it is received (ros.traffic); the dropped share per
topic is in the summary, matches the bag's counts, is a ``demo: pacing`` WARN on /diagnostics,
and the metrics are computed on every published sample."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

pytest.importorskip("rclpy")
from uav_prop_model.bags.io import BagReader, deserialize  # noqa: E402
from uav_prop_model.ros.traffic import DATA_TOPICS, STATUS_NAME, Traffic, pacing_status  # noqa

ROOT = Path(__file__).resolve().parents[1]


class FakeNode:
    """What Traffic.watch reads of a node: its name, publishers and subscriptions."""

    def __init__(self, name, pubs=(), subs=()):
        self.name, self.got = name, []
        self.publishers = [SimpleNamespace(topic_name=t, publish=lambda m: None) for t in pubs]
        self.subscriptions = [SimpleNamespace(topic_name=t, callback=self.got.append)
                              for t in subs]

    def get_name(self):
        return self.name


def test_traffic_counts_published_and_received_and_taps_every_published_message():
    src = FakeNode("battery_sim", pubs=["/battery", "/rosout"])
    est = FakeNode("estimator_node", subs=["/battery"])
    t = Traffic(lag_s=1.0)
    tapped = []
    t.tap("/battery", tapped.append)
    t.watch(src)
    t.watch(est)
    bag = {"/battery": 0, "/diagnostics": 7}
    t.add_receiver("bag", lambda: bag)
    for k in range(10):
        src.publishers[0].publish(k)
        if k % 4:                               # the estimator misses k = 0, 4, 8
            est.subscriptions[0].callback(k)
        bag["/battery"] += 1
        src.publishers[1].publish("log")       # not a data topic: not counted
    assert tapped == list(range(10)) and est.got == [1, 2, 3, 5, 6, 7, 9]
    assert t.published == {"/battery": 10}
    s = t.summary()
    assert s["dropped_share_by_receiver"] == {"bag": {"/battery": 0.0},
                                              "estimator_node": {"/battery": 0.3}}
    assert s["dropped_share_by_topic"] == {"/battery": 0.3} and s["any_dropped"]
    assert not t.settled()
    est.subscriptions[0].callback(99), est.subscriptions[0].callback(99)
    est.subscriptions[0].callback(99)
    assert t.settled() and not t.summary()["any_dropped"]
    # live: a message is only missed once lag_s late
    assert t.lagging(now_s=100.0) == {}
    src.publishers[0].publish(10)
    assert t.lagging(now_s=100.5) == {}
    assert t.lagging(now_s=101.2)["estimator_node"]["/battery"] == 0.0   # 10 of 10 then
    src.publishers[0].publish(11), src.publishers[0].publish(12)
    late = t.lagging(now_s=102.6)
    assert late["estimator_node"]["/battery"] == pytest.approx(1 - 10 / 11)
    assert late["bag"]["/battery"] == pytest.approx(1 - 10 / 11)


def test_pacing_status_is_ok_only_when_nothing_was_dropped():
    ok = pacing_status({"bag": {"/battery": 0.0}}, {"/battery": 5}, final=True, hint="h")
    assert (ok.name, ok.level, ok.message) == (STATUS_NAME, b"\x00",
                                               "every message received (5 published)")
    warn = pacing_status({"estimator_node": {"/battery": 0.3}, "bag": {"/battery": 0.0},
                          "battery_sim": {"/uav_prop/propulsion_state": 0.62}},
                         {"/battery": 10, "/uav_prop/propulsion_state": 50}, final=True,
                         hint="--speed 0")
    assert warn.level == b"\x01"
    assert warn.message.startswith("fell behind: dropped 62% of /uav_prop/propulsion_state "
                                   "at battery_sim, 30% of /battery at estimator_node")
    kv = {v.key: v.value for v in warn.values}
    assert kv["/battery -> estimator_node dropped"] == "30.0%" and kv["hint"] == "--speed 0"
    assert "/clock" not in DATA_TOPICS and "/diagnostics" not in DATA_TOPICS


def _busy(n: int) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]


def test_paced_demo_on_a_busy_machine_says_what_it_dropped(tmp_path):
    """docile to 150 s at 20x (7.5 s of flight) with three busy-looping processes on the two
    cores: either every message is kept, or the summary's dropped share is > 0 and is, for
    the bag, exactly 1 - (messages in the bag) / (messages published)."""
    out = tmp_path / "demo"
    env = dict(os.environ, UAV_PROP_QUIET="1", PYTHONPATH=str(ROOT / "src" / "uav_prop_model")
               + os.pathsep + os.environ.get("PYTHONPATH", ""))
    demo = subprocess.Popen([sys.executable, "-m", "uav_prop_model.cli.demo", "--speed", "20",
                             "--end-time", "150", "--out", str(out), "--domain-id",
                             str(180 + os.getpid() % 20)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT)
    hogs = []
    try:       # busy from the graph's start-up to the bag's close (not the imports, the plots)
        for line in demo.stdout:
            if line.startswith("demo: DDS domain"):
                hogs = _busy(3)
            if line.startswith("bag: "):
                break
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    rest, err = demo.communicate(timeout=240)
    r = SimpleNamespace(returncode=demo.returncode, stderr=err)
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads((out / "summary.json").read_text())
    p = s["pacing"]
    pub = p["published_by_topic"]
    with BagReader(out / "bag") as bag:
        in_bag = {t: i.count for t, i in bag.info.topics.items()}
        status = [st for m in bag.messages(["/diagnostics"])
                  for st in deserialize(m.data, m.msgtype).status if st.name == STATUS_NAME]
    for topic, n in p["received_by_receiver"]["bag"].items():
        assert in_bag[topic] == n, topic
        share = p["dropped_share_by_receiver"]["bag"][topic]
        assert share == pytest.approx(1 - n / pub[topic] if pub.get(topic) else 0.0, abs=1e-6)
    for rcv, counts in p["received_by_receiver"].items():
        for topic, n in counts.items():
            assert n <= pub.get(topic, 0) or topic == "/uav_prop/mission_plan", (rcv, topic)
    worst = max(p["dropped_share_by_topic"].values())
    text = (out / "summary.txt").read_text()
    assert status, "no demo: pacing status in the bag"
    if p["any_dropped"]:
        assert worst > 0.0
        assert "YES: the graph fell behind" in text
        assert status[-1].level == b"\x01", status[-1]
    else:
        assert worst == 0.0 and "none (every published message was received)" in text
        assert status[-1].level == b"\x00", status[-1]
    # the metrics are computed on every sample published, whatever a subscriber missed
    for topic, n in s["metric_samples_by_topic"].items():
        assert n == pub[topic], topic
    print("dropped share by topic:", p["dropped_share_by_topic"])
