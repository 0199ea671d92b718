"""Write config/<node_name>.yaml (standard ROS 2 params files) from the nodes' PARAMS tables.

    python -m uav_prop_model.cli.params_files [--check]

Each key gets a comment line (meaning [unit]; allowed range) from its ``Param``; the values are
the declared defaults. Run after changing a node's PARAMS (test_ros_processors checks that the
files and the declarations agree); ``--check`` only reports differences (exit 1).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..config import config_dir
from ..ros.msg_yaml import yaml_number

HEADERS = {
    "propulsion_node": "propulsion_node (uav_prop_model.ros.propulsion_node): flight condition -> "
                       "PropulsionState\n# (every component's operating point, predicted "
                       "battery current and power).",
    "estimator_node": "estimator_node (uav_prop_model.ros.estimator_node): battery EKF -> "
                      "EnduranceEstimate,\n# EstimatorState and a sensor_msgs/BatteryState "
                      "estimate. The EKF tuning keys have the ranges of\n# "
                      "uav_prop_model.filters.fixed.ESTIMATOR_SPECS and the defaults of "
                      "config/estimator.yaml (longer explanations there).",
    "mission_player": "mission_player (uav_prop_model.ros.mission_player_node): mission YAML -> "
                      "FlightCondition\n# stream and /clock (the player runs on wall time; the "
                      "other nodes use use_sim_time: true).",
    "battery_sim": "battery_sim (uav_prop_model.ros.battery_sim_node): the simulated TRUE battery, "
                   "driven by the\n# predicted current of PropulsionState, publishing a noisy, "
                   "quantised measured BatteryState on\n# 'battery' and the noiseless truth on "
                   "'sim/battery_truth'. By default deliberately NOT the\n# estimator's pack: "
                   "usable charge -3 %, resistances +10 %.",
    "mavlink_bridge": "mavlink_bridge (uav_prop_model.ros.mavlink_bridge_node): a PX4/ArduPilot "
                      "MAVLink link ->\n# FlightCondition, BatteryState, NavigationState, "
                      "MissionPlan; optionally the estimate back\n# to the ground station "
                      "(docs/autopilot.md). Not part of the simulated graph.",
}


def _float_text(v: float) -> str:
    """repr of a finite float, in a form PyYAML reads back as a float."""
    r = repr(v)
    if "e" in r:   # PyYAML needs a dot and a signed exponent to read a float
        m, e = r.split("e")
        r = f"{float(m)}e{'' if e.startswith('-') else '+'}{e.lstrip('+')}"
    return r


def _fmt(v) -> str:
    num = yaml_number(v, _float_text)
    if num is not None:
        return num
    return '"' + str(v).replace('"', '\\"') + '"'


def render(name: str, specs) -> str:
    lines = [f"# {HEADERS.get(name, name)}", "#",
             "# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args "
             "--params-file <this>",
             "# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values "
             "outside the",
             "# range stop the node at start-up with the node name, key and range.",
             "# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files.",
             f"{name}:", "  ros__parameters:"]
    for key, p in specs.items():
        unit = f" [{p.unit}]" if p.unit else ""
        rng = p.range_text()
        dyn = " (changeable at runtime)" if getattr(p, "dynamic", False) else ""
        lines.append(f"    # {p.description}{unit}" +
                     ("" if rng == "any value" else f"; allowed {rng}") + dyn)
        lines.append(f"    {key}: {_fmt(p.default)}")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--dir", default=None)
    args = ap.parse_args(argv)
    from ..ros.graph import NODES
    d = Path(args.dir) if args.dir else config_dir()
    stale = []
    for name, (_, specs) in NODES.items():
        path = d / f"{name}.yaml"
        text = render(name, specs)
        if args.check:
            if not path.exists() or path.read_text() != text:
                stale.append(str(path))
        else:
            path.write_text(text)
            print(f"wrote {path}")
    if stale:
        print("out of date: " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
