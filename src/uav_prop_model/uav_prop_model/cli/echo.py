"""``uav_prop echo TOPIC``: print a topic's messages as ``ros2 topic echo`` does (YAML, ``---``).

Works where ros2cli is absent (the venv install). The type comes from the graph (the first
publisher) or, for the suite's own topics, is known up front; ``--type pkg/msg/Name`` for
anything else. QoS adapts to the publishers as ``ros2 topic echo`` does: best effort if any
publisher is best effort, else reliable; transient local when every publisher is (latched
topics such as ``/uav_prop/mission_plan``), so it subscribes once a publisher is seen. It
says on stderr what it waits for and on which DDS domain, and again every 10 s while
nothing arrives (an empty domain, a graph on another ROS_DOMAIN_ID); a topic that is not one
of the suite's and has no publisher is refused with the nearest known name.

    uav_prop echo /uav_prop/endurance --once
    uav_prop echo /uav_prop/propulsion_state --field motor.efficiency
    uav_prop echo /diagnostics --count 3
    uav_prop echo /battery --domain-id 42 --timeout 10
"""
from __future__ import annotations

import argparse
import difflib
import signal
import sys
import time

from ..ros import topics as T
from ..ros.msg_yaml import to_dict, to_yaml, yaml_number

KNOWN_TYPES = T.typed(*T.TYPES)     # the suite's topics: type known before any publisher
DISCOVERY_S = 1.0    # an unknown name with a near known one: refused after this much discovery
REMIND_S = 10.0      # "still waiting" every this many seconds while nothing arrived


def field_value(msg, path: str):
    """``a.b.c`` of a message (attribute walk; list items by index: ``status.0.level``)."""
    obj = msg
    for part in path.split("."):
        if isinstance(obj, (list, tuple)) or type(obj).__name__ in ("ndarray", "array"):
            try:
                obj = obj[int(part)]
            except (ValueError, IndexError):
                raise KeyError(f"field {path!r}: no item {part!r}") from None
        elif hasattr(obj, "get_fields_and_field_types") and \
                part in obj.get_fields_and_field_types():
            obj = getattr(obj, part)
        else:
            fields = list(obj.get_fields_and_field_types()) if \
                hasattr(obj, "get_fields_and_field_types") else []
            raise KeyError(f"field {path!r}: {type(obj).__name__} has no {part!r}"
                           + (f" (fields: {', '.join(fields)})" if fields else ""))
    return obj


def format_message(msg, field: str | None = None) -> str:
    """One message as ``ros2 topic echo`` prints it, ``---`` included."""
    if field:
        val = field_value(msg, field)
        if hasattr(val, "get_fields_and_field_types"):
            text = to_yaml(val)
        else:
            plain = to_dict(val)
            if isinstance(plain, list):
                text = "".join(f"- {yaml_number(v) or v}\n" for v in plain) or "[]\n"
            else:
                num = yaml_number(plain)
                text = (num if num is not None else str(plain)) + "\n"
    else:
        text = to_yaml(msg)
    return text + "---\n"


def nearest_topic(topic: str, names) -> str | None:
    """The name in ``names`` closest to ``topic`` (a typo's likely meaning), if any is close."""
    near = difflib.get_close_matches(topic, sorted(set(names) - {topic}), n=1, cutoff=0.6)
    return near[0] if near else None


def resolve_type(node, topic: str, given: str | None, wait_s: float) -> str:
    """The topic's message type: ``given``, the graph's, the suite's table (KNOWN_TYPES); a
    topic in none of them is waited for up to ``wait_s`` (discovery), or DISCOVERY_S if its
    name is near a known one, then refused (LookupError) with that nearest name."""
    t0 = time.monotonic()
    while True:
        graph = dict(node.get_topic_names_and_types())
        msgtype = given or (graph[topic][0] if topic in graph else KNOWN_TYPES.get(topic))
        if msgtype:
            return msgtype
        near = nearest_topic(topic, list(KNOWN_TYPES) + list(graph))
        waited = time.monotonic() - t0
        if waited >= wait_s or (near is not None and waited >= DISCOVERY_S):
            raise LookupError(
                f"topic {topic!r} is not one of uav_prop's and has no publisher (waited "
                f"{waited:.1f} s)" + (f". Did you mean {near}?" if near else "")
                + " (for another topic give --type pkg/msg/Name)")
        time.sleep(0.1)


def qos_for(publishers):
    """QoS adapted to the publishers (ros2 topic echo's rule)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                      for p in publishers)
    latched = bool(publishers) and all(
        p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE),
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else DurabilityPolicy.VOLATILE))


def build_parser(prog: str = "uav_prop echo") -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="examples:\n" + __doc__.split("\n\n")[-1])
    ap.add_argument("topic", help="absolute topic name, e.g. /uav_prop/endurance")
    ap.add_argument("--once", action="store_true", help="print one message and exit")
    ap.add_argument("--field", metavar="A.B", help="print only this (nested) field")
    ap.add_argument("--type", metavar="pkg/msg/Name", help="message type if not discoverable")
    ap.add_argument("--count", type=int, default=None, metavar="N",
                    help="exit after N messages")
    ap.add_argument("--timeout", type=float, default=None, metavar="S",
                    help="exit with status 1 if no message arrived within S seconds")
    ap.add_argument("--wait-type", type=float, default=5.0, metavar="S",
                    help="how long to wait for a publisher of a topic that is not one of "
                         "uav_prop's, type unknown (5 s)")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="DDS domain (default $ROS_DOMAIN_ID, else 0)")
    return ap


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    topic = a.topic if a.topic.startswith("/") else "/" + a.topic
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from ..bags.io import BagError, msg_class
    rclpy.init(args=[], domain_id=a.domain_id,
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    node = rclpy.create_node("uav_prop_echo")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    where = f"on DDS domain {rclpy.get_default_context().get_domain_id()} (ROS_DOMAIN_ID)"
    limit = 1 if a.once else a.count
    state = {"n": 0, "error": None}
    try:
        known = a.type or KNOWN_TYPES.get(topic)
        print(f"waiting for {topic} ({known or 'type from its publisher'}) {where} ... "
              "Ctrl-C to stop", file=sys.stderr, flush=True)
        try:
            cls = msg_class(resolve_type(node, topic, a.type, a.wait_type))
        except (LookupError, BagError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2

        def on_msg(msg):
            if limit is not None and state["n"] >= limit:
                return
            try:
                sys.stdout.write(format_message(msg, a.field))
                sys.stdout.flush()
            except KeyError as exc:
                state["error"] = str(exc)
                stop["flag"] = True
                return
            state["n"] += 1
            if limit is not None and state["n"] >= limit:
                stop["flag"] = True

        return _spin(node, ex, topic, cls, on_msg, state, stop, a.timeout, where)
    except BrokenPipeError:    # `uav_prop echo ... | head`
        return 0
    finally:
        ex.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def _spin(node, ex, topic, cls, on_msg, state, stop, timeout_s, where) -> int:
    """Subscribe once a publisher is seen (QoS adapted to it), spin until stopped; "still
    waiting" every REMIND_S while no message arrived; exit 1 after ``timeout_s`` without one."""
    t0 = time.monotonic()
    t_end = t0 + timeout_s if timeout_s is not None else float("inf")
    remind, sub, pubs = t0 + REMIND_S, None, []
    while not stop["flag"]:
        if sub is None:
            pubs = node.get_publishers_info_by_topic(topic)
            if pubs:
                sub = node.create_subscription(cls, topic, on_msg, qos_for(pubs))
        ex.spin_once(timeout_sec=0.1)
        now = time.monotonic()
        if state["n"] == 0 and now > t_end:
            print(f"error: no message on {topic} within {timeout_s:g} s {where}"
                  + ("" if sub else ": no publisher"), file=sys.stderr)
            return 1
        if state["n"] == 0 and now >= remind:
            remind += REMIND_S
            print(f"still waiting for {topic} {where} after {now - t0:.0f} s: "
                  + (f"{len(pubs)} publisher(s), no message yet" if sub else "no publisher"),
                  file=sys.stderr, flush=True)
    if state["error"]:
        print(f"error: {state['error']}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
