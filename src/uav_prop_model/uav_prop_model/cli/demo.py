"""make demo: the paper's UAV flies a mission through the real DDS graph, faster than real time.

    python -m uav_prop_model.cli.demo --mission docile --speed 0 --out out/demo [-p NAME:=VALUE]

``-p NAME:=VALUE`` (repeatable) sets one parameter of every node that declares NAME, after the
params files and the demo's own flags, validated like the params files
(:mod:`~..ros.param_overrides`; e.g. ``-p gate_sigma:=4.0``, ``-p voltage_noise_std_v:=0.04``;
``aircraft:=NAME`` or ``--aircraft NAME`` is ``-p aircraft:=NAME``).

All four nodes (mission_player, propulsion_node, battery_sim, estimator_node) run in this
process on one executor and talk over DDS topics only; a recorder node subscribes to the
topics like any other node (``ros2 bag record`` would). Sim time comes from the player's
/clock (``--speed 0``: as fast as the graph keeps up, bounded-lead lockstep; ``--speed 1``:
real time). The estimator starts from its own guess (initial SOC from the first voltage,
under load) while the truth pack starts at ``--true-initial-soc`` (0.95) and (battery_sim)
differs from the estimator's model (usable charge -3 %, resistances +10 %), so convergence and
errors are honest.

Outputs in ``--out``: soc.png, endurance.png, voltage.png, efficiency.png and forecast.png
(:mod:`.demo_plots`), summary.json, summary.txt, and the recorded bag (``--bag``, default
OUT/bag, for ``uav_prop report``). Metrics:

* ``soc_rmse_after_120s``: RMSE of the estimated vs the true SOC over estimates at t >= 120 s.
* ``endurance_err_median_frac``: median of |predicted - actual remaining| / actual remaining
  over estimates at t >= 300 s while the actual remaining time is > 0. *Actual remaining* =
  t_reserve - t, t_reserve = first time the TRUE SOC reaches the reserve SOC (estimator's
  ``reserve_soc``). If the truth never reaches it during the mission, the truth pack is
  continued from its final state at the mean battery power of the mission's last segment
  (:func:`~uav_prop_model.battery.endurance.forward_endurance` on the truth circuit) -- the same
  "present power" assumption the prediction makes, applied to the truth.

Pacing: at ``--speed 0`` (lockstep) every message arrives; at a speed > 0 nobody is waited for
(as on an aircraft), so a machine that cannot keep up drops messages. Every message is counted
where it is published and where it is received (:mod:`.demo_pacing`): the share each receiver
(the nodes, the bag) missed is in the summary (``pacing``, and a row per topic in the table)
and, live, on /diagnostics as ``demo: pacing`` (WARN when anything was dropped). The metrics
are computed on what was published (:mod:`.demo_record`), never on a lagging subscriber's copy.

Ctrl-C (or SIGTERM) at any moment, start-up included: the run stops where it is, the bag is
closed with what was recorded (an empty bag if the recorder had not started yet), summary.json
and summary.txt are marked ``interrupted`` and hold the figures so far (no plots); exit status
130 (143), no traceback (:mod:`~uav_prop_model.interrupt`).
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: a Ctrl-C while the imports below load is noted too
    from uav_prop_model.interrupt import catch
    catch()

import argparse
import math
import os
import sys
from pathlib import Path

import numpy as np

from ..battery.endurance import forward_endurance
from ..config import ConfigError
from ..interrupt import Interrupt, caught
from ..report.metrics import endurance_error, reserve_crossing_s, soc_error_after
from ..ros import param_overrides
from ..params import ParameterError
from . import demo_forecast
from .demo_record import Recorder, RunData, Series  # noqa: F401  (Recorder, Series: its API)


def actual_reserve_time_s(truth: np.ndarray, reserve: float, graph, prop: np.ndarray,
                          extend: bool = True) -> tuple[float | None, str]:
    """Time the truth reaches ``reserve`` (see module docstring for the extension rule;
    ``extend`` False -- an interrupted run, whose rest was not flown --: None if not reached)."""
    t_res = reserve_crossing_s(truth[:, 0], truth[:, 1], reserve)
    if t_res is not None:
        return t_res, "reached"
    if not extend or not len(prop):
        return None, "not reached before the run was interrupted"
    sim = graph.battery_sim.proc          # post-processing only: the final truth state
    mission = graph.mission_player.proc.mission
    seg = mission.segment_at(mission.duration_s)
    sel = (prop[:, 0] >= seg.start_time_s) & (prop[:, 7] > 0.5)
    p_last = float(np.mean(prop[sel, 6])) if sel.any() else float(prop[-1, 6])
    res = forward_endurance(sim.circuit, sim.x, p_last, reserve)
    return float(sim.t + res.endurance_s), f"extended at {p_last:.1f} W ({res.limit})"


def metrics(rec: RunData, graph, sim_s: float, wall_s: float, complete: bool = True) -> dict:
    """The run's figures on ``rec`` (what was published); ``complete`` False: an
    interrupted run (the reserve time only if reached, see :func:`actual_reserve_time_s`)."""
    truth, end, prop = rec.truth.numpy(), rec.end.numpy(), rec.prop.numpy()
    out: dict = {"sim_s": round(sim_s, 3), "wall_s": round(wall_s, 3),
                 "speed_x_real_time": round(sim_s / wall_s, 2) if wall_s > 0 else None}
    out["final_soc_true"] = float(truth[-1, 1]) if len(truth) else None
    out["final_soc_est"] = float(end[-1, 1]) if len(end) else None
    if len(end) and len(truth):
        out["initial_soc_est"] = float(end[0, 1])
        out["initial_soc_err"] = float(end[0, 1] - np.interp(end[0, 0], truth[:, 0],
                                                             truth[:, 1]))
    if len(truth) and len(end):
        out.update(soc_error_after(end[:, 0], end[:, 1], truth[:, 0], truth[:, 1]))
        soc_true_at = np.interp(end[:, 0], truth[:, 0], truth[:, 1])
        k = np.nonzero(np.abs(end[:, 1] - soc_true_at) <= 0.02)[0]
        out["soc_converged_within_2pt_at_s"] = float(end[k[0], 0]) if k.size else None
        reserve = float(end[-1, 9])
        t_res, how = actual_reserve_time_s(truth, reserve, graph, prop, extend=complete)
        out["reserve_soc"] = reserve
        out["t_reserve_true_s"] = None if t_res is None else round(t_res, 2)
        out["t_reserve_rule"] = how
        out.update((t_res is not None and endurance_error(end[:, 0], end[:, 3], end[:, 4],
                                                          end[:, 5], t_res))
                   or {"endurance_err_median_frac": None})
        out.update(demo_forecast.metrics(rec.fc.numpy(), truth, graph, reserve))
    return out


def parse_args(argv):
    ap = argparse.ArgumentParser(prog="demo", description="uav_prop demo through the DDS graph")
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
                         "this rosbag2/MCAP bag, for `uav_prop report` (default OUT/bag; "
                         "'none': do not record)")
    param_overrides.add_argument(ap)
    return ap.parse_args(param_overrides.aircraft_args(argv))


def demo_overrides(args) -> dict:
    """{node: {param: value}}: the demo's flags, then every ``-p NAME:=VALUE`` applied to each
    node that declares NAME (validated; unknown names refused)."""
    from ..ros.graph import NODES
    base = {"mission_player": {"mission": args.mission, "speed": args.speed,
                               "end_time_s": args.end_time},
            "estimator_node": {"initial_soc": args.initial_soc},
            "battery_sim": {"initial_soc": args.true_initial_soc}}
    return param_overrides.apply_overrides(args.param, {n: s for n, (_, s) in NODES.items()},
                                           base)


def run(args, stop: Interrupt | None = None) -> dict:
    """The demo; ``stop`` (:mod:`~uav_prop_model.interrupt`), once set, ends it early with
    the bag and the summary so far."""
    from .demo_run import DemoRun

    stop = Interrupt() if stop is None else stop
    overrides = demo_overrides(args)      # a bad -p fails before anything starts
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dom = args.domain_id
    if dom is None:
        env = os.environ.get("ROS_DOMAIN_ID", "")
        dom = int(env) if env.isdigit() else 120 + os.getpid() % 100
    print(f"demo: DDS domain {dom} (watch live: uav_prop dash --domain-id {dom}, or "
          f"ROS_DOMAIN_ID={dom})", flush=True)
    demo = DemoRun(args, out, dom, stop, metrics)
    if stop:                               # Ctrl-C while the modules were imported
        return demo.finish()
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=dom, signal_handler_options=SignalHandlerOptions.NO)
    try:
        demo.start(ctx, overrides)
        if not stop:
            demo.fly()
        return demo.finish()
    finally:
        demo.close()
        rclpy.shutdown(context=ctx)


def main(argv=None) -> int:
    """Exit 0; 2 on a bad parameter; 130 after Ctrl-C (143 after SIGTERM), the bag and the
    summary so far written, no traceback."""
    with caught() as stop:
        args = parse_args(sys.argv[1:] if argv is None else argv)
        try:
            run(args, stop)
        except (ParameterError, ConfigError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        except KeyboardInterrupt:          # a third Ctrl-C: given up on finishing
            print("\ninterrupted", file=sys.stderr)
            return 130
        if stop:
            print(f"\ninterrupted ({stop.name}): bag and summary so far in {args.out}",
                  file=sys.stderr)
        return stop.exit_code


if __name__ == "__main__":
    raise SystemExit(main())
