"""``uav_prop echo TOPIC``: print a topic's messages as ``ros2 topic echo`` does (YAML, ``---``).

Works where ros2cli is absent (the venv install). The type comes from the graph (the first
publisher) or, for the suite's own topics, is known up front; ``--type pkg/msg/Name`` for
anything else. QoS adapts to the publishers as ``ros2 topic echo`` does: best effort if any
publisher is best effort, else reliable; transient local when every publisher is (latched
topics such as ``/uav_prop/mission_plan``).

    uav_prop echo /uav_prop/endurance --once
    uav_prop echo /uav_prop/propulsion_state --field motor.efficiency
    uav_prop echo /diagnostics --count 3
"""
from __future__ import annotations

import argparse
import signal
import sys
import time

from ..ros import topics as T
from ..bags.record import DEFAULT_TOPICS
from ..ros.msg_yaml import to_dict, to_yaml, yaml_number

# the suite's topics beyond the recorder's defaults (known type before any publisher)
KNOWN_TYPES = {**DEFAULT_TOPICS,
               **T.typed(T.DIAGNOSTICS, T.CLOCK, T.PLAN_FORECAST, T.MISSION_PLAN, T.NAVIGATION,
                         T.AIRSPEED, T.CLIMB_RATE, T.ALTITUDE)}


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


def resolve_type(node, topic: str, given: str | None, wait_s: float) -> tuple[str, list]:
    """(type, publishers) once the topic's type is known; waits up to ``wait_s`` for one."""
    t_end = time.monotonic() + wait_s
    while True:
        pubs = node.get_publishers_info_by_topic(topic)
        graph = dict(node.get_topic_names_and_types())
        msgtype = given or (graph[topic][0] if topic in graph else KNOWN_TYPES.get(topic))
        if msgtype and (pubs or time.monotonic() >= t_end):
            return msgtype, pubs
        if time.monotonic() >= t_end:
            raise LookupError(f"topic {topic!r}: no publisher and type unknown after "
                              f"{wait_s:g} s; give --type pkg/msg/Name")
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
                    help="how long to wait for a publisher when the type is unknown (5 s)")
    return ap


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    topic = a.topic if a.topic.startswith("/") else "/" + a.topic
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from ..bags.io import BagError, msg_class
    rclpy.init(args=[], signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    node = rclpy.create_node("uav_prop_echo")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    limit = 1 if a.once else a.count
    state = {"n": 0, "error": None}
    try:
        try:
            msgtype, pubs = resolve_type(node, topic, a.type, a.wait_type)
            cls = msg_class(msgtype)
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

        node.create_subscription(cls, topic, on_msg, qos_for(pubs))
        t_end = time.monotonic() + a.timeout if a.timeout is not None else float("inf")
        while not stop["flag"]:
            ex.spin_once(timeout_sec=0.1)
            if state["n"] == 0 and time.monotonic() > t_end:
                print(f"error: no message on {topic} within {a.timeout:g} s", file=sys.stderr)
                return 1
        if state["error"]:
            print(f"error: {state['error']}", file=sys.stderr)
            return 2
        return 0
    except BrokenPipeError:    # `uav_prop echo ... | head`
        return 0
    finally:
        ex.shutdown()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
