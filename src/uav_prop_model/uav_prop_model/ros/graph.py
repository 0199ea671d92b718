"""The whole uav_prop graph in one process: four nodes, one executor, real DDS topics.

``Graph`` creates mission_player, propulsion_node, battery_sim and estimator_node (any subset)
with their parameters from ``config/<node_name>.yaml`` (standard ROS 2 params files) plus
per-node overrides, ``use_sim_time: true`` for all but the player (which publishes /clock),
and adds them to one executor. The nodes talk only over DDS topics exactly as in separate
processes; the graph object is only a container.

Executors (``executor=``): ``events`` (rclpy.experimental.EventsExecutor, the default: the
fastest measured here, see docs/ros.md), ``single`` (SingleThreadedExecutor), ``multi``
(MultiThreadedExecutor).
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Callable

from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                              SingleThreadedExecutor)
from rclpy.parameter import Parameter

from ..config import config_dir
from . import topics
from .battery_sim_node import BatterySimNode
from .battery_sim_node import PARAMS as SIM_PARAMS
from .estimator_node import PARAMS as EST_PARAMS
from .estimator_node import EstimatorNode
from .mission_player_node import PARAMS as PLAYER_PARAMS
from .mission_player_node import MissionPlayerNode
from ..params import validate_all
from .params import read_params_file
from .propulsion_node import PARAMS as PROP_PARAMS
from .propulsion_node import PropulsionNode

NODES: dict[str, tuple[type, dict]] = {
    "mission_player": (MissionPlayerNode, PLAYER_PARAMS),
    "propulsion_node": (PropulsionNode, PROP_PARAMS),
    "battery_sim": (BatterySimNode, SIM_PARAMS),
    "estimator_node": (EstimatorNode, EST_PARAMS),
}
ORDER = ("propulsion_node", "battery_sim", "estimator_node", "mission_player")


def params_file(node_name: str, directory: str | Path | None = None) -> Path:
    return Path(directory or config_dir()) / f"{node_name}.yaml"


def node_parameters(node_name: str, overrides: dict | None = None,
                    directory: str | Path | None = None, use_sim_time: bool = True
                    ) -> list[Parameter]:
    """Parameters for one node: its params file, then ``overrides``; validated and typed."""
    path = params_file(node_name, directory)
    values = read_params_file(path, node_name) if path.exists() else {}
    values.update(overrides or {})
    values.pop("use_sim_time", None)
    specs = NODES[node_name][1]
    checked = validate_all(node_name, specs, values)   # clear error, int -> float coercion
    out = [Parameter(k, value=checked[k]) for k in values if k in specs]
    out.append(Parameter("use_sim_time", value=bool(use_sim_time)))
    return out


def make_executor(kind: str, context):
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    if kind == "multi":
        return MultiThreadedExecutor(num_threads=4, context=context)
    raise ValueError(f"executor must be events|single|multi, got {kind!r}")


class Graph:
    """Nodes + executor. ``overrides``: {node_name: {param: value}}. ``use_sim_time``
    False: every node on the system clock (no /clock source in the graph: a real aircraft)."""

    def __init__(self, context=None, *, nodes=ORDER, overrides: dict | None = None,
                 namespace: str | None = None, remaps: list[str] | None = None,
                 executor: str = "events", params_dir: str | Path | None = None,
                 extra_nodes: list | None = None, use_sim_time: bool = True):
        self.context = context
        overrides = {k: dict(v) for k, v in (overrides or {}).items()}
        # the graph starts the player itself once everything is matched (see start())
        overrides.setdefault("mission_player", {}).setdefault("autostart", False)
        cli = (["--ros-args"] + [a for r in remaps for a in ("-r", r)]) if remaps else None
        self.nodes: dict[str, Any] = {}
        for name in ORDER:
            if name not in nodes:
                continue
            cls = NODES[name][0]
            params = node_parameters(name, overrides.get(name), params_dir,
                                     use_sim_time=use_sim_time and name != "mission_player")
            self.nodes[name] = cls(context=context, namespace=namespace, cli_args=cli,
                                   parameter_overrides=params)
        self.executor = make_executor(executor, context)
        for node in list(self.nodes.values()) + list(extra_nodes or []):
            self.executor.add_node(node)

    def __getattr__(self, item):
        nodes = self.__dict__.get("nodes", {})
        for key in (item, item + "_node"):
            if key in nodes:
                return nodes[key]
        raise AttributeError(item)

    def add_node(self, node) -> None:
        self.executor.add_node(node)

    def spin_until(self, done: Callable[[], bool], timeout_s: float = math.inf,
                   every: Callable[[], None] | None = None, every_s: float = 0.2) -> bool:
        """Spin until ``done()`` (True) or the wall timeout (False); ``every`` called
        periodically (progress display). ExternalShutdownException once the context is shut
        down (Ctrl-C: rclpy's SIGINT handler) -- before ``done()`` touches a publisher of the
        dead context (during discovery that raised RCLError "publisher's context is
        invalid", a traceback instead of bringup's clean exit 0)."""
        t_end = time.monotonic() + timeout_s
        t_next = time.monotonic() + every_s
        ctx = self.executor.context
        while True:
            if not ctx.ok():
                raise ExternalShutdownException()
            if done():
                return True
            if time.monotonic() > t_end:
                return False
            self.executor.spin_once(timeout_sec=0.05)
            if every is not None and time.monotonic() >= t_next:
                every()
                t_next = time.monotonic() + every_s

    def wait_for_discovery(self, timeout_s: float = 10.0,
                           stop: Callable[[], bool] | None = None) -> bool:
        """Spin until every internal publisher/subscriber pair of the graph has matched (or
        ``stop()``: a Ctrl-C noted by :mod:`~uav_prop_model.interrupt`; then False)."""
        def matched() -> bool:
            n = self.nodes
            checks = []
            if "mission_player" in n and "propulsion_node" in n:
                checks.append(n["mission_player"].pub.get_subscription_count() >= 1)
            if "propulsion_node" in n:
                want = sum(k in n for k in ("battery_sim", "estimator_node", "mission_player"))
                checks.append(n["propulsion_node"].pub.get_subscription_count() >= want)
            if "battery_sim" in n:
                want = sum(k in n for k in ("estimator_node", "propulsion_node"))
                checks.append(n["battery_sim"].pub.get_subscription_count() >= want)
            if "estimator_node" in n and "mission_player" in n:
                checks.append(n["estimator_node"].pub_state.get_subscription_count() >= 1)
            return all(checks)
        stopped = stop or (lambda: False)
        return self.spin_until(lambda: stopped() or matched(), timeout_s) and not stopped()

    def start(self) -> None:
        if "mission_player" in self.nodes:
            self.nodes["mission_player"].start()

    def stop_timers(self) -> None:
        """Cancel every node's timers (staleness checks, diagnostics, the player's ticks):
        from then on only the messages in flight, and what their callbacks publish, move --
        the end of a run, drained to a count that no longer changes."""
        for node in self.nodes.values():
            for timer in node.timers:
                timer.cancel()

    def shutdown(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=1.0)
        except Exception:
            pass
        for node in self.nodes.values():
            node.destroy_node()


__all__ = ["Graph", "NODES", "ORDER", "node_parameters", "params_file", "topics"]
