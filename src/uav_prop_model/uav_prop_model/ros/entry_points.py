"""The nodes' console scripts (setup.py ``console_scripts``): light functions that catch
Ctrl-C / SIGTERM (:func:`~uav_prop_model.interrupt.catch`) *before* the node's module is
imported, then run its ``main``. The node modules import rclpy, scipy and the model tables
(about a second): pointed at them directly, a Ctrl-C in that second printed a
KeyboardInterrupt traceback from the script wrapper; this way it is a clean exit 0 at any
moment, as after start-up (:func:`~.params.run_node`)."""
from __future__ import annotations

import importlib

from ..interrupt import catch

MODULES = {
    "propulsion_node": "uav_prop_model.ros.propulsion_node",
    "estimator_node": "uav_prop_model.ros.estimator_node",
    "mission_player": "uav_prop_model.ros.mission_player_node",
    "battery_sim": "uav_prop_model.ros.battery_sim_node",
    "mavlink_bridge": "uav_prop_model.ros.mavlink_bridge_node",
}


def run(name: str, args: list[str] | None = None) -> int:
    """Import the node ``name`` (a key of :data:`MODULES`) with the signals caught and run
    its ``main``; 0 without starting it if a signal came during the import."""
    stop = catch()
    module = importlib.import_module(MODULES[name])
    if stop:
        return 0
    return int(module.main(args) or 0)


def propulsion_node() -> int:
    return run("propulsion_node")


def estimator_node() -> int:
    return run("estimator_node")


def mission_player() -> int:
    return run("mission_player")


def battery_sim() -> int:
    return run("battery_sim")


def mavlink_bridge() -> int:
    return run("mavlink_bridge")
