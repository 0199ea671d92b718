"""``uav_prop dash``: live terminal dashboard of the running graph (rich; fits 80x24).

    uav_prop dash                        # the graph on $ROS_DOMAIN_ID
    uav_prop dash --domain-id 42         # e.g. the one `make demo` prints
    uav_prop dash --remap /battery:=/mavros/battery
    uav_prop dash --once --wait 10       # one frame as text (scripts, logs over SSH)

Subscriptions (:mod:`.dash_state` has the topic list) are best effort, volatile, keep last
10: that matches every publisher of the suite (the reliable outputs of ``topics.py``'s
nodes and the best-effort sensor inputs), never back-pressures a reliable publisher and never
makes the dashboard a reason for a node to block. Messages arrive raw (CDR bytes): every
arrival is counted (rates, staleness); the high-rate topics are decoded only once per
refresh (their latest message, and when that one is not valid the last valid one before it,
among the last ``KEEP_RAW`` arrivals), so watching a 60x-real-time demo costs little CPU.
The screen refreshes at ``--rate`` (2-5 Hz, default 4). Ctrl-C quits.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time

from ..bags.command_line import add_remap_argument
from .dash_render import render, render_text
from .dash_state import DECODE_ALL, RATE_ONLY, TOPICS, DashState


KEEP_RAW = 16          # raw arrivals kept per high-rate topic between refreshes


class DashSubscriber:
    """The ROS side: raw subscriptions feeding a :class:`DashState`."""

    def __init__(self, node, state: DashState, names: dict[str, str]):
        from collections import deque

        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from ..bags.io import deserialize, msg_class
        self.state, self._deserialize = state, deserialize
        self._new_raws = lambda: deque(maxlen=KEEP_RAW)
        self.latest: dict = {}           # key -> the last KEEP_RAW raw arrivals
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        self.types = {k: t for k, (_, t) in TOPICS.items()}
        self.subs = [node.create_subscription(msg_class(self.types[k]), names[k],
                                              lambda data, k=k: self._on_raw(k, data), qos,
                                              raw=True)
                     for k in TOPICS]

    def _on_raw(self, key: str, data: bytes) -> None:
        now = time.time()
        self.state.seen(key, now)
        if key in DECODE_ALL:
            self.state.on_message(key, self._deserialize(data, self.types[key]), now)
        elif key not in RATE_ONLY:
            raws = self.latest.get(key)
            if raws is None:
                raws = self.latest[key] = self._new_raws()
            raws.append(data)

    def flush(self) -> None:
        """Decode the latest message of each high-rate topic into the state; when it is not
        valid, the last valid one before it first (the screen holds that one)."""
        now = time.time()
        for key, raws in self.latest.items():
            if not raws:
                continue
            newest = self._deserialize(raws[-1], self.types[key])
            if not getattr(newest, "valid", True):
                for data in reversed(list(raws)[:-1]):
                    m = self._deserialize(data, self.types[key])
                    if m.valid:
                        self.state.on_message(key, m, now)
                        break
            self.state.on_message(key, newest, now)
            raws.clear()


def build_parser(prog: str = "uav_prop dash") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="examples:\n" + __doc__.split("\n\n")[1])
    ap.add_argument("--domain-id", type=int, default=None,
                    help="DDS domain (default $ROS_DOMAIN_ID, else 0)")
    ap.add_argument("--rate", type=float, default=4.0, help="refresh rate, 2-5 Hz (4)")
    add_remap_argument(ap, help="watch another topic name, e.g. /battery:=/mavros/battery; "
                       "one per -r, repeat -r for more")
    ap.add_argument("--once", action="store_true",
                    help="print one frame as plain text and exit (after --wait)")
    ap.add_argument("--wait", type=float, default=5.0, metavar="S",
                    help="with --once: wait up to S s for a first endurance estimate (5)")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="exit after S seconds")
    ap.add_argument("--no-screen", action="store_true",
                    help="draw in the normal screen instead of the alternate screen")
    return ap


def _names(remaps: dict[str, str]) -> dict[str, str]:
    out = {}
    for key, (topic, _) in TOPICS.items():
        out[key] = remaps.get(topic, topic)
    return out


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    if not 2.0 <= a.rate <= 5.0:
        print(f"error: --rate {a.rate:g}: allowed 2-5 Hz", file=sys.stderr)
        return 2
    from ..bags.command_line import parse_remaps
    from ..bags.io import BagError
    try:
        names = _names(parse_remaps(a.remap))
    except BagError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env_dom = os.environ.get("ROS_DOMAIN_ID", "")
    domain = a.domain_id if a.domain_id is not None else int(env_dom) if env_dom.isdigit() \
        else 0

    import rclpy
    from rclpy.experimental import EventsExecutor   # ~3x the callbacks/s of the default one
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=domain,
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    node = rclpy.create_node("uav_prop_dash", context=ctx)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    state = DashState(names)
    sub = DashSubscriber(node, state, names)
    t_end = time.monotonic() + (a.duration if a.duration is not None else float("inf"))

    def spin_for(seconds: float) -> None:
        until = time.monotonic() + seconds
        while not stop["flag"] and time.monotonic() < until:
            ex.spin_once(timeout_sec=max(0.0, min(0.05, until - time.monotonic())))

    try:
        if a.once:
            until = time.monotonic() + a.wait
            while not stop["flag"] and not state.endurance and time.monotonic() < until:
                spin_for(0.1)
            spin_for(0.5)      # the other topics' latest values and a rate estimate
            sub.flush()
            sys.stdout.write(render_text(state, domain=str(domain)))
            return 0 if state.endurance else 1
        from rich.console import Console
        from rich.live import Live
        console = Console()
        with Live(render(state, width=console.width, domain=str(domain),
                         height=console.height), console=console,
                  auto_refresh=False, screen=not a.no_screen, transient=False) as live:
            while not stop["flag"] and time.monotonic() < t_end:
                spin_for(1.0 / a.rate)
                sub.flush()
                live.update(render(state, width=console.width, domain=str(domain),
                         height=console.height),
                            refresh=True)
        return 0
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


if __name__ == "__main__":
    sys.exit(main())
