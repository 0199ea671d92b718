"""Play a rosbag2 bag into the live ROS 2 graph (``ros2 bag play`` for where rosbag2 is absent).

``python -m uav_prop_model.bags.replay BAG [--rate R | --fast] [--loop] [--clock]
[-r /mavros/battery:=/battery ...] [--topics T ...] [--qos bag|sensor|reliable]
[--reliable-topics T ...] [--wait-for-subscribers S]``

* Messages go out as their CDR bytes (``Publisher.publish(bytes)``), in log-time order, at
  ``--rate`` x the recorded pace (wall clock), or ``--fast`` (no waiting).
* ``--clock``: ``/clock`` (rosgraph_msgs/Clock) carries the bag's log time, published before
  every message whose time is later than the last clock, and at ``--clock-hz`` (default
  40 Hz of wall time) while waiting, so ``use_sim_time`` nodes follow the bag.
* ``-r/--remap FROM:=TO`` (one per flag, repeatable) renames topics (absolute names), e.g.
  ``/mavros/battery:=/battery`` drives the estimator from a MAVROS log without a code change.
* QoS: each topic's own, from the bag's metadata (``offered_qos_profiles``; a reliable topic
  with a history of ``--depth``), sensor data (best effort, keep last 5) where the bag has
  none; ``--qos sensor|reliable`` for all topics, ``--reliable-topics`` reliable for some.
  The mission plan is always latched (reliable, transient local: a node started after the
  replay still gets the last plan; :mod:`.qos`). ``/clock`` is reliable.
* ``--warmup S`` plays the first S seconds of the bag at real time, then at the rate: the
  nodes' first callbacks are slow (first deserialisation, model tables) and best-effort
  subscriptions drop what arrives meanwhile.
* ``--loop`` restarts at the beginning after the end (like ``ros2 bag play --loop``: the clock
  jumps back).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .command_line import add_remap_argument, cli_main, parse_remaps
from ..assumptions import PREFIX
from .io import NS_PER_S, BagError, BagReader, msg_class, read_metadata
from .qos import qos_profile, replay_qos, to_rclpy


@dataclass
class ReplayStats:
    published: dict[str, int] = field(default_factory=dict)
    clock_msgs: int = 0
    loops: int = 0
    wall_s: float = 0.0
    bag_s: float = 0.0
    max_late_s: float = 0.0      # worst publish time behind schedule (wall)

    @property
    def total(self) -> int:
        return sum(self.published.values())

    @property
    def speed_x(self) -> float:
        return self.bag_s / self.wall_s if self.wall_s > 0 else float("inf")


class BagPlayer:
    """Publishers for a bag's topics on ``node``; :meth:`play` publishes the messages.

    Construct (creates the publishers; checks the bag and the topic selection), let the
    graph discover them (:meth:`wait_for_subscribers`), then :meth:`play` from the calling
    thread. No spinning is needed for publishing.
    """

    def __init__(self, node, bag: str | Path, *, rate: float = 1.0, fast: bool = False,
                 loop: bool = False, clock: bool = False, clock_hz: float = 40.0,
                 remaps: dict[str, str] | None = None, topics: list[str] | None = None,
                 reliable: bool = False, reliable_topics: list[str] | None = None,
                 qos: str = "bag",
                 depth: int = 1000, start_offset_s: float = 0.0,
                 duration_s: float | None = None, warmup_s: float = 0.0):
        if not fast and not rate > 0.0:
            raise BagError(f"--rate must be > 0, got {rate:g}")
        self.node = node
        self.bag = Path(bag)
        self.rate, self.fast, self.loop = float(rate), bool(fast), bool(loop)
        self.clock, self.clock_period_s = bool(clock), 1.0 / max(clock_hz, 1e-3)
        self.remaps = dict(remaps or {})
        self.start_offset_s, self.duration_s = float(start_offset_s), duration_s
        self.warmup_s = max(float(warmup_s), 0.0)
        with BagReader(self.bag) as r:
            self.info = r.info
        if self.info.message_count == 0:
            raise BagError(f"bag '{self.bag}' holds no messages")
        names = list(self.info.topics)
        if topics:
            unknown = [t for t in topics if t not in self.info.topics]
            if unknown:
                raise BagError(f"bag '{self.bag}' has no topic(s) {unknown}; it has {names}")
            names = list(topics)
        unknown = [t for t in self.remaps if t not in self.info.topics]
        if unknown:
            raise BagError(f"remap source(s) {unknown} not in bag '{self.bag}' (topics {names})")
        if qos not in ("bag", "sensor", "reliable"):
            raise BagError(f"qos must be bag|sensor|reliable, got {qos!r}")
        rel = set(reliable_topics or [])
        self.publishers = {}
        # a topic of a type this environment does not have (e.g. mavros_msgs) is skipped and
        # said, as offline does; asked for by name (--topics) it is an error
        self.skipped: dict[str, str] = {}
        for t in names:
            try:
                cls = msg_class(self.info.topics[t].msgtype)
            except BagError:
                if topics:
                    raise
                self.skipped[t] = self.info.topics[t].msgtype
                continue
            out = self.remaps.get(t, t)
            mode = "reliable" if reliable or t in rel or out in rel else qos
            self.publishers[t] = node.create_publisher(
                cls, out, replay_qos(out, list(self.info.topics[t].qos), mode, depth))
        self.topics = [t for t in names if t not in self.skipped]
        if not self.topics:
            raise BagError(f"bag '{self.bag}': no topic of a message type available here "
                           f"(skipped: {self.skipped})")
        self.clock_pub = None
        if self.clock:
            from rosgraph_msgs.msg import Clock
            self.clock_pub = node.create_publisher(Clock, "/clock",
                                                   to_rclpy(qos_profile(True, 10)))
        self.stats = ReplayStats({self.remaps.get(t, t): 0 for t in self.topics})
        self._stop = False

    def stop(self) -> None:
        self._stop = True

    def wait_for_subscribers(self, timeout_s: float, topics: list[str] | None = None) -> bool:
        """Wait (wall time) until each selected output topic has a subscriber."""
        want = [t for t in self.topics if topics is None or self.remaps.get(t, t) in topics
                or t in topics]
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            if all(self.publishers[t].get_subscription_count() > 0 for t in want):
                return True
            time.sleep(0.02)
        return False

    def _publish_clock(self, t_ns: int) -> None:
        from rosgraph_msgs.msg import Clock
        m = Clock()
        m.clock.sec, m.clock.nanosec = divmod(int(t_ns), NS_PER_S)
        self.clock_pub.publish(m)
        self.stats.clock_msgs += 1

    def play(self) -> ReplayStats:
        wall0 = time.perf_counter()
        while True:
            self._play_once()
            if not self.loop or self._stop:
                break
            self.stats.loops += 1
        self.stats.wall_s = time.perf_counter() - wall0
        return self.stats

    def _play_once(self) -> None:
        t_first = self.info.start_ns + int(self.start_offset_s * NS_PER_S)
        t_last = self.info.end_ns if self.duration_s is None else \
            t_first + int(self.duration_s * NS_PER_S)
        wall0 = time.perf_counter()
        last_clock = -1
        next_clock_wall = 0.0
        pubs, remaps, counts = self.publishers, self.remaps, self.stats.published
        with BagReader(self.bag) as r:
            for m in r.messages(self.topics):
                if self._stop:
                    return
                if m.log_time_ns < t_first:
                    continue
                if m.log_time_ns > t_last:
                    break
                tau = (m.log_time_ns - t_first) / NS_PER_S
                if not self.fast or tau < self.warmup_s:
                    w = min(tau, self.warmup_s)   # warm-up at real time, then the rate
                    rest = (tau - w) / self.rate if not self.fast else 0.0
                    target = wall0 + w + rest
                    while True:
                        now = time.perf_counter()
                        if now >= target:
                            if now - target > self.stats.max_late_s:
                                self.stats.max_late_s = now - target
                            break
                        if self.clock and now >= next_clock_wall and last_clock >= 0:
                            # keep /clock moving through gaps between messages
                            el = now - wall0
                            bag_el = el if el < self.warmup_s else \
                                self.warmup_s + (el - self.warmup_s) * self.rate
                            t_now = t_first + int(bag_el * NS_PER_S)
                            if t_now > last_clock:
                                self._publish_clock(t_now)
                                last_clock = t_now
                            next_clock_wall = now + self.clock_period_s
                        time.sleep(min(target - now, self.clock_period_s))
                if self.clock and m.log_time_ns > last_clock:
                    self._publish_clock(m.log_time_ns)
                    last_clock = m.log_time_ns
                pubs[m.topic].publish(m.data)
                counts[remaps.get(m.topic, m.topic)] += 1
                self.stats.bag_s = (m.log_time_ns - t_first) / NS_PER_S


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.replay",
                                 description="Play a rosbag2 bag into the ROS 2 graph.")
    ap.add_argument("bag", help="bag directory (with metadata.yaml)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--rate", type=float, default=1.0, help="x real time (default 1)")
    g.add_argument("--fast", action="store_true", help="as fast as possible")
    ap.add_argument("--loop", action="store_true", help="start again at the end")
    ap.add_argument("--clock", action="store_true", help="publish /clock (bag log time)")
    ap.add_argument("--clock-hz", type=float, default=40.0,
                    help="/clock rate while waiting between messages (wall Hz)")
    add_remap_argument(ap)
    ap.add_argument("--topics", nargs="+", help="only these bag topics")
    ap.add_argument("--qos", choices=("bag", "sensor", "reliable"), default="bag",
                    help="publisher QoS for all topics (default: each topic's from the bag's "
                         "metadata)")
    ap.add_argument("--reliable-topics", nargs="+", default=[],
                    help="topics published reliable (keep last --depth) instead")
    ap.add_argument("--depth", type=int, default=1000, help="reliable history depth")
    ap.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                    help="skip the first S seconds of the bag")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="play only S seconds")
    ap.add_argument("--warmup", type=float, default=0.0, metavar="S",
                    help="play the first S seconds of the bag at real time (nodes warm up: "
                         "first callbacks are slow), then at --rate / --fast")
    ap.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="S",
                    help="wait up to S s (wall) for a subscriber on every topic first")
    return ap


def setup_hint(custom_data: dict) -> str:
    """What an imported log was set up for (``uav_prop import``'s metadata: the aircraft to
    run it on, its autopilot's pack capacity), which a replay cannot tell the nodes -- unlike
    ``uav_prop offline``, which runs on it -- as the parameters to start them with; ''."""
    args = []
    if custom_data.get(PREFIX + "aircraft"):
        args.append(f"aircraft:={custom_data[PREFIX + 'aircraft']}")
    try:
        cap = float(custom_data.get(PREFIX + "log_capacity_ah", "nan"))
    except ValueError:
        cap = math.nan
    if math.isfinite(cap) and cap > 0.0:
        args.append(f"pack_capacity_ah:={cap:g}")
    if not args:
        return ""
    pack = custom_data.get(PREFIX + "log_pack")
    return ("note: this log was imported for " + " ".join(args)
            + (f" (its autopilot: {pack})" if pack else "") + "; a replay does not set the "
            "nodes' parameters: start them with " + " ".join(f"-p {x}" for x in args)
            + " (uav_prop offline applies them itself)")


def _run(argv: list[str] | None) -> int:
    a = build_parser().parse_args(argv)
    remaps = parse_remaps(a.remap)
    import rclpy

    rclpy.init(args=[])      # our --remap is ours: keep rcl from parsing argv as ROS args
    node = rclpy.create_node("bag_replay")
    try:
        player = BagPlayer(node, a.bag, rate=a.rate, fast=a.fast, loop=a.loop, clock=a.clock,
                           clock_hz=a.clock_hz, remaps=remaps, topics=a.topics,
                           qos=a.qos, reliable_topics=a.reliable_topics,
                           depth=a.depth, start_offset_s=a.start_offset,
                           duration_s=a.duration, warmup_s=a.warmup)
        print(f"playing {player.bag}: {player.info.message_count} messages, "
              f"{player.info.duration_s:.1f} s, "
              + ("as fast as possible" if a.fast else f"x{a.rate:g}"), file=sys.stderr)
        hint = setup_hint(read_metadata(a.bag).get("custom_data") or {})
        if hint:
            print(hint, file=sys.stderr)
        if player.skipped:
            print("note: skipped topic(s) of types unknown here (not played): " + ", ".join(
                f"{t} [{typ}]" for t, typ in player.skipped.items()), file=sys.stderr)
        if a.wait_for_subscribers > 0 and not player.wait_for_subscribers(
                a.wait_for_subscribers):
            print("warning: not every topic has a subscriber; playing anyway", file=sys.stderr)
        try:
            st = player.play()
        except KeyboardInterrupt:
            st = player.stats
            print("stopped", file=sys.stderr)
        counts = ", ".join(f"{t} {n}" for t, n in st.published.items())
        print(f"published {st.total} messages ({counts}), {st.clock_msgs} /clock, "
              f"{st.wall_s:.1f} s wall, x{st.speed_x:.1f}", file=sys.stderr)
    finally:
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
