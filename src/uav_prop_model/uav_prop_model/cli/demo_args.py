"""The demo's command line, apart from :mod:`.demo` (which imports rclpy and numpy at its top)
so that ``uav_prop demo --help`` and a usage error answer at once (:data:`.main.LIGHT_PARSERS`).
"""
from __future__ import annotations

import argparse
import math

from ..ros import param_overrides


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="demo", description="The paper's UAV flies a mission "
                                 "through the full ROS 2 graph (DDS), faster than real time; "
                                 "plots, summary and the recorded bag in --out.")
    ap.add_argument("--mission", default="docile", help="docile | dynamic | path to YAML")
    ap.add_argument("--speed", type=float, default=0.0,
                    help="x real time; 0 = as fast as possible (lockstep)")
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--executor", default="events", choices=("events", "single", "multi"))
    ap.add_argument("--initial-soc", type=float, default=math.nan,
                    help="estimator initial SOC (default NaN: from the first voltage)")
    ap.add_argument("--true-initial-soc", type=float, default=0.95,
                    help="initial SOC of the TRUE pack (battery_sim); default 0.95: a pack "
                         "not quite full, which the estimator has to find from the voltage")
    ap.add_argument("--end-time", type=float, default=math.nan, help="stop at this sim time")
    ap.add_argument("--domain-id", type=int, default=None,
                    help="DDS domain of the run (default: $ROS_DOMAIN_ID if set, else a private "
                         "one from the process id, 120..219, so other graphs on this machine "
                         "cannot cross-talk)")
    ap.add_argument("--bag", default=None, metavar="DIR",
                    help="record the run's topics (inputs, outputs, truth, /diagnostics, plan "
                         "forecast) into "
                         "this rosbag2/MCAP bag, for 'uav_prop report' (default OUT/bag; "
                         "'none': do not record)")
    param_overrides.add_argument(ap)
    return ap.parse_args(param_overrides.aircraft_args(argv))
