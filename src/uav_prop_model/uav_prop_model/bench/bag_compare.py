"""Live DDS replay vs offline run over the same bag: do the estimates agree?

``python -m uav_prop_model.bench.bag_compare [BAG] [--rate 20] [--duration S] [--out DIR]``

1. Live: real DDS topics on a private domain: the propulsion and estimator nodes
   (``use_sim_time``, parameters from config/ as the graph loads them) and a
   :class:`BagPlayer` that replays BAG at ``--rate`` x real time (after a 2 s real-time
   warm-up) with ``/clock`` and ``/mavros/battery:=/battery``, sensor-data QoS, in this
   process; ``bag_record --use-sim-time`` as a separate process records everything.
2. Offline: :func:`~..bags.offline.run_offline` over the same bag (same span).
3. Compare ``/uav_prop/endurance`` SOC: live interpolated at the offline estimate stamps
   (both are header-stamped with the battery sample time), max |difference| in SOC points,
   plus message counts of both runs.

Default BAG: bags/docile. Prints a one-line verdict (limit 0.5 points) and writes
``compare.json`` into ``--out`` (default out/bag_compare).
"""
from __future__ import annotations

import argparse
import gc
import json
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ..bags.command_line import cli_main
from ..bags.io import BagError
from ..bags.record import DEFAULT_TOPICS
from ..report.data import ENDURANCE, load

DEFAULT_REMAPS = {"/mavros/battery": "/battery"}
SOC_LIMIT_PT = 0.5


def private_domain_id() -> int:
    """A DDS domain id (120..219) from the process id: isolates a run from other graphs."""
    import os
    return 120 + os.getpid() % 100


def live_run(bag: str | Path, out: str | Path, *, rate: float = 20.0,
             remaps: dict[str, str] | None = None, duration_s: float | None = None,
             executor: str = "events", discovery_timeout_s: float = 15.0,
             domain_id: int | None = None, warmup_s: float = 2.0) -> dict:
    """Replay ``bag`` through the live nodes and record their outputs into ``out``.

    Process layout: this process holds the propulsion and estimator nodes (one executor
    thread) and the player (main thread); the recorder is a separate ``bag_record`` process
    (as a user would run it), so its ~50 callbacks per bag second do not compete with the
    nodes for this process's interpreter lock. ``domain_id``: DDS domain of the run
    (default: a private one from the process id, so another graph on this machine cannot add
    or take messages).
    """
    import os
    import signal
    import subprocess

    import rclpy

    from ..bags.io import bag_info
    from ..bags.replay import BagPlayer
    from ..ros.graph import Graph

    remaps = DEFAULT_REMAPS if remaps is None else remaps
    dom = private_domain_id() if domain_id is None else domain_id
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=dom)
    graph = proc = None
    stop = threading.Event()
    spinner = None
    try:
        graph = Graph(ctx, nodes=("propulsion_node", "estimator_node"), executor=executor)
        play_node = rclpy.create_node("bag_replay", context=ctx)
        graph.add_node(play_node)
        player = BagPlayer(play_node, bag, rate=rate, clock=True, remaps=remaps,
                           duration_s=duration_s, warmup_s=warmup_s)
        proc = subprocess.Popen(
            [sys.executable, "-m", "uav_prop_model.bags.record", str(out),
             "--use-sim-time", "--topics", *DEFAULT_TOPICS],
            env=dict(os.environ, ROS_DOMAIN_ID=str(dom)), stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT, text=True)

        def spin():
            while not stop.is_set():
                graph.executor.spin_once(timeout_sec=0.05)
        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        prop, est = graph.propulsion_node, graph.estimator_node
        pubs = [(p, 2 if t in ("/uav_prop/flight_condition", "/battery") else 1)
                for t, p in ((player.remaps.get(k, k), v) for k, v in player.publishers.items())]
        pubs += [(prop.pub, 2), (est.pub_state, 1), (est.pub_end, 1), (est.pub_batt, 1)]
        _wait_matched(pubs, proc, discovery_timeout_s)
        time.sleep(1.5)    # publisher-side matched != reader-side matched: let both finish
        gc.collect()
        gc.freeze()        # set-up objects out of later GC scans
        try:
            stats = player.play()
        finally:
            gc.unfreeze()
        time.sleep(2.0)    # the last outputs are in flight
        stop.set()
        spinner.join(timeout=5.0)
        proc.send_signal(signal.SIGTERM)      # clean stop: the recorder finishes the bag
        log, _ = proc.communicate(timeout=60)
        if proc.returncode != 0:
            raise BagError(f"bag_record failed (exit {proc.returncode}): {log.strip()}")
        counts = {t: i.count for t, i in bag_info(out).topics.items()}
        return {"published": stats.published, "recorded": counts, "wall_s": stats.wall_s,
                "bag_s": stats.bag_s, "speed_x": stats.speed_x,
                "max_late_s": stats.max_late_s, "domain_id": dom}
    finally:
        stop.set()
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        if spinner is not None:
            spinner.join(timeout=5.0)
        if graph is not None:
            graph.shutdown()
        rclpy.shutdown(context=ctx)


def _wait_matched(pubs: list, proc, timeout_s: float) -> None:
    """Until every (publisher, n) has n subscribers; BagError after ``timeout_s`` or when the
    recorder process ``proc`` has exited."""
    t_end = time.monotonic() + timeout_s
    while not all(p.get_subscription_count() >= n for p, n in pubs):
        if time.monotonic() > t_end or proc.poll() is not None:
            have = [(p.topic_name, p.get_subscription_count(), n) for p, n in pubs]
            raise BagError("live graph: the recorder/nodes did not all match within "
                           f"{timeout_s:g} s (recorder exit {proc.poll()}; "
                           f"(topic, subscribers, needed): {have})")
        time.sleep(0.05)


def compare_soc(live_bag: str | Path, offline_bag: str | Path) -> dict:
    """Max |SOC_live - SOC_offline| [points] at the offline estimate stamps (both finite)."""
    a = load(live_bag, t0_s=0.0).series[ENDURANCE]        # stamps as published
    b = load(offline_bag, t0_s=0.0).series[ENDURANCE]
    tb, sb = b["t"], b["soc"]
    ta, sa = a["t"], a["soc"]
    # live outputs stamped before the first /clock (time 0) are not estimates of this bag
    oka = np.isfinite(sa) & (ta >= tb[0] - 1.0)
    ta, sa = ta[oka], sa[oka]                             # in stamp order (the loader's)
    if not len(ta):
        raise BagError(f"live run '{live_bag}' has no finite SOC estimate")
    okb = np.isfinite(sb) & (tb >= ta[0]) & (tb <= ta[-1])
    d = 100.0 * (np.interp(tb[okb], ta, sa) - sb[okb])
    if not len(d):
        raise BagError("no overlapping SOC estimates between the live and offline runs")
    return {"max_abs_soc_diff_pt": float(np.max(np.abs(d))),
            "rms_soc_diff_pt": float(np.sqrt(np.mean(d ** 2))),
            "n_compared": int(len(d)), "live_estimates": int(len(ta)),
            "t_worst_s": float(tb[okb][int(np.argmax(np.abs(d)))] - tb[0]),
            "offline_estimates": int(len(tb)),
            "t_first_s": float(tb[okb][0]), "t_last_s": float(tb[okb][-1])}


def run_compare(bag: str | Path, out_dir: str | Path, *, rate: float = 20.0,
                duration_s: float | None = None) -> dict:
    from ..bags.offline import run_offline

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    live_bag, off_bag = out_dir / "live", out_dir / "offline"
    import shutil
    for p in (live_bag, off_bag):
        if p.exists():
            shutil.rmtree(p)
    live = live_run(bag, live_bag, rate=rate, duration_s=duration_s)
    off = run_offline(bag, off_bag, remaps=DEFAULT_REMAPS, duration_s=duration_s)
    res = {"bag": str(bag), "rate": rate, "duration_s": duration_s, "live": live,
           "offline": {"counts": off.counts, "wall_s": off.wall_s,
                       "x_real_time": off.x_real_time, "msgs_per_s": off.messages_per_s},
           **compare_soc(live_bag, off_bag)}
    res["ok"] = res["max_abs_soc_diff_pt"] < SOC_LIMIT_PT
    (out_dir / "compare.json").write_text(json.dumps(res, indent=2))
    return res


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.bag_compare",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("bag", nargs="?", default="bags/docile")
    ap.add_argument("--rate", type=float, default=20.0, help="live replay x real time")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="only the first S seconds of the bag")
    ap.add_argument("--out", default="out/bag_compare")
    a = ap.parse_args(argv)
    r = run_compare(a.bag, a.out, rate=a.rate, duration_s=a.duration)
    lv = r["live"]
    print(f"live: x{lv['speed_x']:.1f} real time ({lv['bag_s']:.0f} s of bag in "
          f"{lv['wall_s']:.1f} s); published {lv['published']}; recorded {lv['recorded']}")
    print(f"offline: {r['offline']['wall_s']:.2f} s, x{r['offline']['x_real_time']:.0f} real "
          f"time; counts {r['offline']['counts']}")
    print(f"SOC live vs offline over {r['n_compared']} estimates: max |diff| "
          f"{r['max_abs_soc_diff_pt']:.4f} pt, rms {r['rms_soc_diff_pt']:.4f} pt -> "
          f"{'OK' if r['ok'] else 'FAIL'} (limit {SOC_LIMIT_PT} pt)")
    return 0 if r["ok"] else 1


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
