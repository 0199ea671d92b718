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
OUT/bag, for ``uav_prop report``). Metrics: the report's, one definition
(:func:`~..report.metrics.truth_metrics` over the valid estimates: SOC RMSE from 120 s,
endurance error median / p90 / bounds coverage from 300 s against the time the TRUE SOC
reaches the estimator's ``reserve_soc`` -- or, not reached within the mission, the truth
continued at its own rate of the last 120 s; not continued when the run was interrupted before
the mission's end, whose rest was not flown), worded by
:func:`~..report.metrics.truth_rows` (SOC in %, its errors in percentage points).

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

This module imports no rclpy, numpy or matplotlib at its top (the run's modules are imported
when it starts), so that ``--help`` and a usage error answer at once; its parser is
:mod:`.demo_args`.
"""
from __future__ import annotations

if __name__ == "__main__":   # python -m: a Ctrl-C while the imports below load is noted too
    from uav_prop_model.interrupt import catch
    catch()

import os
import sys
from pathlib import Path

from ..config import ConfigError
from ..interrupt import Interrupt, caught
from ..ros import param_overrides
from ..params import ParameterError
from .demo_args import parse_args  # noqa: F401  (the demo's parser, light: also demo.parse_args)

# the run's API, imported on first use (rclpy, numpy): demo.Recorder, demo.summary_table, ...
_LAZY = {"Recorder": ".demo_record", "RunData": ".demo_record", "Series": ".demo_record",
         "summary_table": ".demo_run", "status_note": ".demo_run", "DemoRun": ".demo_run"}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name], __package__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def metrics(rec, graph, sim_s: float, wall_s: float, flown: bool = True) -> dict:
    """The run's figures on ``rec`` (:class:`.demo_record.RunData`: what was published), by
    :func:`~..report.metrics.truth_metrics`; ``flown`` False (interrupted before the
    mission's end): a truth above the reserve is not continued (the reserve time only if
    reached)."""
    import numpy as np

    from ..report.metrics import truth_metrics
    from . import demo_forecast
    truth, end = rec.truth.numpy(), rec.end.numpy()
    out: dict = {"sim_s": round(sim_s, 3), "wall_s": round(wall_s, 3),
                 "speed_x_real_time": round(sim_s / wall_s, 2) if wall_s > 0 else None}
    out["final_soc_true"] = float(truth[-1, 1]) if len(truth) else None
    out["final_soc_est"] = float(end[-1, 1]) if len(end) else None
    if len(end) and len(truth):
        out["initial_soc_est"] = float(end[0, 1])
        out["initial_soc_err"] = float(end[0, 1] - np.interp(end[0, 0], truth[:, 0],
                                                             truth[:, 1]))
    if len(truth) and len(end):
        reserve = float(end[-1, 9])
        out.update(truth_metrics(end[:, 0], end[:, 1], end[:, 8], end[:, 3], end[:, 4],
                                 end[:, 5], reserve, truth[:, 0], truth[:, 1], extend=flown))
        out.update(demo_forecast.metrics(rec.fc.numpy(), truth, graph, reserve))
    return out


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
