"""Write every file that carries parameter defaults, from the one declaration of each
parameter (:class:`~uav_prop_model.params.Param`): ``config/<node_name>.yaml`` (standard ROS 2
params files, from the nodes' PARAMS tables), ``config/estimator.yaml`` (the fixed filter's
settings, ``filters.settings.EstimatorConfig``) and ``docs/parameters.md`` (a table of every
node's parameters).

    python -m uav_prop_model.cli.params_files [--check]

Each key gets a comment line (meaning [unit]; allowed range) from its ``Param``; the values are
the declared defaults. Run after changing a declaration (test_params_files checks that the
committed files are the generated ones); ``--check`` only reports differences (exit 1).
"""
from __future__ import annotations

import argparse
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
                      "estimate. The EKF tuning keys are the filters' settings\n# "
                      "(uav_prop_model.filters.settings, adaptive_settings; explained in "
                      "filters/settings.py).",
    "mission_player": "mission_player (uav_prop_model.ros.mission_player_node): mission YAML -> "
                      "FlightCondition\n# stream and /clock (the player runs on wall time; the "
                      "other nodes use use_sim_time: true).",
    "battery_sim": "battery_sim (uav_prop_model.ros.battery_sim_node): the simulated TRUE "
                   "battery, driven by the\n# predicted current of PropulsionState, publishing "
                   "a noisy, quantised measured BatteryState on\n# 'battery' and the noiseless "
                   "truth on 'sim/battery_truth'. By default deliberately NOT the\n# "
                   "estimator's pack: usable charge -3 %, resistances +10 %.",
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


HEADER_TAIL = [
    "# Standard ROS 2 parameters file: ros2 run uav_prop_model <exe> --ros-args "
    "--params-file <this>",
    "# (bringup/demo load it too). Each key: meaning [unit], allowed range. Values "
    "outside the",
    "# range stop the node at start-up with the node name, key and range.",
    "# Generated from the node's PARAMS by python -m uav_prop_model.cli.params_files."]
ESTIMATOR_HEADER = [
    "# Battery state estimator (uav_prop_model.filters.fixed.BatteryEKF) settings, for the "
    "tools and",
    "# benchmarks that build a filter without a node (EstimatorConfig.from_yaml). The "
    "estimator node",
    "# takes the same keys as parameters (config/estimator_node.yaml); filters/settings.py "
    "explains them.",
    "# Keys are flat numbers under `estimator:`. All keys are required; a missing or "
    "out-of-range key",
    "# fails at load naming file, key, range.",
    "# Generated from EstimatorConfig by python -m uav_prop_model.cli.params_files."]


def _comment(p) -> str:
    unit = f" [{p.unit}]" if p.unit else ""
    rng = p.range_text()
    dyn = " (changeable at runtime)" if p.runtime_changeable else ""
    return f"# {p.description}{unit}" + ("" if rng == "any value" else f"; allowed {rng}") + dyn


def _keys(specs, indent: str) -> list[str]:
    lines = []
    for key, p in specs.items():
        lines += [indent + _comment(p), f"{indent}{key}: {_fmt(p.default)}"]
    return lines


def render(name: str, specs) -> str:
    """The ROS 2 params file of node ``name`` with the parameters ``specs``."""
    lines = [f"# {HEADERS.get(name, name)}", "#", *HEADER_TAIL, f"{name}:",
             "  ros__parameters:", *_keys(specs, "    ")]
    return "\n".join(lines) + "\n"


def render_estimator_settings() -> str:
    """config/estimator.yaml: the ``estimator:`` section of EstimatorConfig's settings."""
    from ..filters import ESTIMATOR_PARAMS
    return "\n".join([*ESTIMATOR_HEADER, "estimator:", *_keys(ESTIMATOR_PARAMS, "  ")]) + "\n"


def _cell(text) -> str:
    return str(text).replace("|", "\\|")


def render_docs(nodes) -> str:
    """docs/parameters.md: one table per node of ``nodes`` ({name: PARAMS})."""
    lines = ["# Node parameters", "",
             "Generated from the declarations (`uav_prop_model.params.Param`) by "
             "`python -m uav_prop_model.cli.params_files`; do not edit. The defaults are those "
             "of `config/<node>.yaml`. *runtime*: may be changed on a running node "
             "(`ros2 param set`); the others are read-only after start-up."]
    for name, specs in nodes.items():
        lines += ["", f"## {name}", "", "| parameter | default | unit | allowed | runtime | "
                  "meaning |", "|---|---|---|---|---|---|"]
        for key, p in specs.items():
            lines.append(f"| `{key}` | `{_cell(_fmt(p.default))}` | {_cell(p.unit)} | "
                         f"{_cell(p.range_text())} | {'yes' if p.runtime_changeable else ''} "
                         f"| {_cell(p.description)} |")
    return "\n".join(lines) + "\n"


def generated_files(config: Path, docs: Path) -> dict[Path, str]:
    """{path: text} of every generated file."""
    from ..ros.graph import NODES
    from ..ros.mavlink_bridge_node import NODE_NAME as BRIDGE, PARAMS as BRIDGE_PARAMS
    nodes = {**{name: specs for name, (_, specs) in NODES.items()}, BRIDGE: BRIDGE_PARAMS}
    out = {config / f"{name}.yaml": render(name, specs) for name, specs in nodes.items()}
    out[config / "estimator.yaml"] = render_estimator_settings()
    out[docs / "parameters.md"] = render_docs(nodes)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--dir", default=None, help="config directory (default: config_dir())")
    ap.add_argument("--docs", default=None, help="docs directory (default: beside config)")
    args = ap.parse_args(argv)
    config = Path(args.dir) if args.dir else config_dir()
    docs = Path(args.docs) if args.docs else config.parent / "docs"
    stale = []
    for path, text in generated_files(config, docs).items():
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
