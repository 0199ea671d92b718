"""bringup: the whole graph (mission_player, propulsion_node, battery_sim, estimator_node) in
one process with one executor -- the in-process counterpart of launch/uav_prop.launch.py.

    python -m uav_prop_model.cli.bringup [--mission docile] [--speed 0] [--executor events]
        [--only propulsion_node,estimator_node] [--ros-args -r battery:=/mavros/battery ...]

Parameters come from config/<node_name>.yaml (``--params-dir`` to use another directory);
``--set node.key=value`` overrides one of one node; ``-p NAME:=VALUE`` (repeatable) one of
every started node that declares NAME, validated like the params files, unknown names refused
(:mod:`~..ros.param_overrides`; ``aircraft:=NAME`` or ``--aircraft NAME`` is ``-p
aircraft:=NAME``). Standard ``--ros-args`` remappings apply to every node.
On a real aircraft run only the estimator side: ``--only propulsion_node,estimator_node``
with the autopilot's topics remapped. Exits 2 with a one-line message on a bad parameter.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: Ctrl-C while the imports below load is a clean exit
    from uav_prop_model.interrupt import catch
    catch()

import argparse
import sys

import yaml

from ..config import ConfigError
from ..interrupt import caught
from ..ros import param_overrides
from ..params import ParameterError


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="bringup", description=__doc__.split("\n\n")[0])
    ap.add_argument("--mission", help="mission name or YAML path (mission_player.mission)")
    ap.add_argument("--speed", type=float, help="x real time, 0 = as fast as possible")
    ap.add_argument("--executor", default="events", choices=("events", "single", "multi"))
    ap.add_argument("--only", help="comma-separated subset of nodes to start")
    ap.add_argument("--params-dir", help="directory holding <node_name>.yaml params files")
    ap.add_argument("--set", action="append", default=[], metavar="NODE.KEY=VALUE",
                    help="override one parameter (value parsed as YAML)")
    ap.add_argument("--exit-at-end", action="store_true", help="exit when the mission ends")
    param_overrides.add_argument(ap)
    return ap.parse_args(param_overrides.aircraft_args(argv))


def overrides_from(args, nodes=None) -> dict:
    """{node: {param: value}} from --set, --mission/--speed, then -p (over ``nodes``, the
    started node names; default all)."""
    from ..ros.graph import NODES, ORDER
    out: dict = {}
    for item in args.set:
        key, _, val = item.partition("=")
        node, _, param = key.partition(".")
        if not param:
            raise ParameterError(f"--set {item!r}: expected NODE.KEY=VALUE")
        out.setdefault(node, {})[param] = yaml.safe_load(val)
    player = out.setdefault("mission_player", {})
    if args.mission is not None:
        player["mission"] = args.mission
    if args.speed is not None:
        player["speed"] = args.speed
    specs = {n: NODES[n][1] for n in (nodes or ORDER) if n in NODES}
    return param_overrides.apply_overrides(args.param, specs, out)


def without_ros_args(argv: list[str]) -> list[str]:
    """``argv`` without its ROS arguments (each ``--ros-args ...`` up to a ``--`` or the end),
    as rcl splits them; in Python, so that ``--help`` answers before rclpy is imported."""
    out, in_ros = [], False
    for a in argv:
        if a == "--ros-args":
            in_ros = True
        elif in_ros and a == "--":
            in_ros = False
        elif not in_ros:
            out.append(a)
    return out


def main(argv=None) -> int:
    """Ctrl-C / SIGTERM at any moment (start-up included) is a clean exit 0: a flag checked
    between callbacks (:mod:`~uav_prop_model.interrupt`), not an exception inside one."""
    with caught() as stop:
        return _main(argv, stop)


def _main(argv, stop) -> int:
    argv = param_overrides.aircraft_args(sys.argv[1:] if argv is None else argv)
    args = parse_args(without_ros_args(list(argv)))      # --help answers before rclpy loads
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions
    if stop:
        return 0
    rclpy.init(args=["bringup"] + list(argv), signal_handler_options=SignalHandlerOptions.NO)
    graph = None
    try:
        from ..ros.graph import ORDER, Graph
        nodes = tuple(args.only.split(",")) if args.only else ORDER
        unknown = sorted(set(nodes) - set(ORDER))
        if unknown:
            raise ParameterError(f"--only: unknown node(s) {unknown}; known: {list(ORDER)}")
        # sim time only with the mission player, the /clock source; on a real aircraft
        # (--only propulsion_node,estimator_node) the system clock (no /clock to wait for)
        graph = Graph(nodes=nodes, overrides=overrides_from(args, nodes), executor=args.executor,
                      params_dir=args.params_dir, use_sim_time="mission_player" in nodes)
        graph.wait_for_discovery(10.0, stop=lambda: bool(stop))
        if not stop:
            graph.start()
        player = graph.nodes.get("mission_player")
        graph.spin_until(lambda: bool(stop) or bool(
            args.exit_at_end and player is not None and player.done))
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass        # a third Ctrl-C, or the context shut down from outside: still exit 0
    finally:
        if graph is not None:
            graph.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
