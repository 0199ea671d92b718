"""Live DDS: replay -> record round trip (in-process, isolated context and domain), the record
CLI's atomic stop, and live-vs-offline agreement of the estimates on a slice of bags/docile."""
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "docile"


def _domain(k: int) -> int:
    return 120 + (os.getpid() * 3 + k) % 100


def test_replay_record_round_trip_preserves_counts_and_stamps(tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from uav_prop_model.bags.io import BagReader
    from uav_prop_model.bags.record import BagRecorder
    from uav_prop_model.bags.replay import BagPlayer

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=_domain(1))
    stop = threading.Event()
    try:
        pn = rclpy.create_node("bag_replay", context=ctx)
        rn = rclpy.create_node("bag_record", context=ctx,
                               parameter_overrides=[Parameter("use_sim_time", value=True)])
        remap = {"/mavros/battery": "/battery"}
        player = BagPlayer(pn, BAG, rate=20.0, clock=True, reliable=True, remaps=remap,
                           duration_s=30.0, warmup_s=1.0)
        rec = BagRecorder(rn, tmp_path / "rt", ["/uav_prop/flight_condition", "/battery",
                                                "/sim/battery_truth"])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(rn)
        th = threading.Thread(target=lambda: [ex.spin_once(timeout_sec=0.05)
                                              for _ in iter(stop.is_set, True)], daemon=True)
        th.start()
        t_end = time.monotonic() + 10
        while (rec.pending or not player.wait_for_subscribers(0.05)) and \
                time.monotonic() < t_end:
            time.sleep(0.05)
        time.sleep(0.5)
        stats = player.play()
        time.sleep(0.5)
        stop.set()
        th.join(5)
        out = rec.close()
        rn.destroy_node()
        pn.destroy_node()
    finally:
        stop.set()
        rclpy.shutdown(context=ctx)
    src, got = {}, {}
    with BagReader(BAG) as r:
        for m in r.messages():
            if m.log_time_ns > r.info.start_ns + 30 * 10**9:
                break
            src.setdefault(remap.get(m.topic, m.topic), []).append(m)
    with BagReader(out) as r:
        for m in r.messages():
            got.setdefault(m.topic, []).append(m)
    assert {t: len(v) for t, v in got.items()} == {t: len(v) for t, v in src.items()} \
        == stats.published
    for topic in src:
        a, b = src[topic], got[topic]
        # payload (hence header stamps) byte-identical, same order
        assert [m.data for m in a] == [m.data for m in b], topic
        # log stamps = receive time on the /clock: the bag time plus the delivery delay
        # (x20: 1 ms of wall time is 20 ms of bag time). How small the delay is depends on
        # the machine's load, which is a benchmark's business (bag_compare prints it), not a
        # test's: here, stamps are never earlier than sent and never seconds late.
        d = np.array([(y.log_time_ns - x.log_time_ns) / 1e9 for x, y in zip(a, b)])
        assert np.all(d > -0.2) and np.all(d < 3.0), (topic, d.min(), d.max())
        assert np.all(np.diff([m.log_time_ns for m in b]) >= 0), topic


def test_record_cli_sigterm_finishes_sigkill_leaves_no_bag(tmp_path):
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain(2)))
    cmd = [sys.executable, "-m", "uav_prop_model.bags.record"]
    for name, sig in (("term", signal.SIGTERM), ("kill", signal.SIGKILL)):
        p = subprocess.Popen(cmd + [str(tmp_path / name), "--topics", "/battery"], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        t_end = time.monotonic() + 30
        while not list(tmp_path.glob(f".{name}.partial-*")) and time.monotonic() < t_end:
            time.sleep(0.1)
        time.sleep(0.5)
        p.send_signal(sig)
        log, _ = p.communicate(timeout=30)
        if sig == signal.SIGTERM:
            assert p.returncode == 0, log
            assert (tmp_path / name / "metadata.yaml").is_file() and "wrote" in log
        else:
            assert not (tmp_path / name).exists()
            partial = list(tmp_path.glob(f".{name}.partial-*"))
            assert partial and not list(partial[0].rglob("metadata.yaml"))


def test_live_replay_at_20x_agrees_with_offline(tmp_path):
    """First 300 s of bags/docile at 20x through the DDS graph vs the offline run."""
    from uav_prop_model.bench.bag_compare import run_compare

    r = run_compare(BAG, tmp_path, rate=20.0, duration_s=300.0)
    assert r["live"]["published"]["/battery"] == 3000
    assert r["n_compared"] >= 450
    assert r["max_abs_soc_diff_pt"] < 0.5, r
