"""``uav_prop offline BAG --out OUT``: the estimation pipeline over a bag, then its report.

    python -m uav_prop_model.cli.offline BAG --out OUT [-r /mavros/battery:=/battery ...]
        [--report DIR | --no-report] [--params-dir DIR] [-p NAME:=VALUE ...] [--overwrite]
        [--table DIR [--no-bag]] [--output-rate-hz HZ]

Runs :func:`~..bags.offline.run_offline` (no DDS; the module docstring says what it feeds
where) into the output bag OUT, then writes the flight report of OUT -- the same one
``uav_prop report OUT`` writes (:func:`~..report.html.write_report`) -- into ``--report``
(default ``OUT_report/``). ``-p NAME:=VALUE`` (repeatable) overrides one parameter of every
node that declares it, after the params files, validated like them
(:mod:`~..ros.param_overrides`); ``aircraft:=NAME`` or ``--aircraft NAME`` is ``-p
aircraft:=NAME``. The summary names the aircraft and the pack the run assumed (each value's
source) and warns once when a real log runs on the built-in aircraft or pack, or on an
aircraft whose vehicle type the autopilot contradicts (:mod:`~..assumptions`). It says the
estimates' valid share and the main reasons of the others
(:class:`~..bags.validity.ValidityTally`, the report's count too) and, against a truth, the
report's accuracy figures (:func:`~..report.metrics.truth_rows`: SOC in %, its errors in
percentage points). Fewer than half of the estimates after the estimator's start-up (120 s)
valid: the main reason on stderr and exit status 3 (the bag and the report are written all
the same). ``--table DIR`` also writes every output field as Parquet, one file per topic
(:mod:`~..bags.table`; ``--no-bag``: the tables only, no bag and no report);
``--output-rate-hz HZ``: at most HZ outputs per second per topic, in the bag and the tables.
"""
from __future__ import annotations

import argparse
import sys

from ..bags.command_line import add_remap_argument, cli_main, parse_remaps
from ..ros import param_overrides


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.cli.offline",
                                 description="Run propulsion + estimator over a bag, no DDS; "
                                             "then the flight report.")
    ap.add_argument("bag", help="input bag directory")
    ap.add_argument("--out", required=True, help="output bag directory")
    add_remap_argument(ap, help="rename a bag topic to the pipeline's, e.g. "
                       "/mavros/battery:=/battery; one per -r, repeat -r for more")
    ap.add_argument("--params-dir", default=None,
                    help="directory of propulsion_node.yaml / estimator_node.yaml (default "
                         "config/)")
    ap.add_argument("--report", default=None, help="report directory (default OUT_report)")
    ap.add_argument("--no-report", action="store_true")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="only the first S seconds of the bag")
    ap.add_argument("--table", default=None, metavar="DIR",
                    help="also write every output field as Parquet tables (one per topic) "
                         "into DIR")
    ap.add_argument("--no-bag", action="store_true",
                    help="with --table: the tables only (no output bag, no report)")
    ap.add_argument("--output-rate-hz", type=float, default=0.0, metavar="HZ",
                    help="at most HZ outputs per second per topic (default: all)")
    param_overrides.add_argument(ap)
    a = ap.parse_args(param_overrides.aircraft_args(argv))
    if a.no_bag and a.table is None:
        ap.error("--no-bag needs --table DIR (else nothing would be written)")
    return a


def print_assumptions(a, log=print) -> None:
    """The aircraft/pack lines and the warnings of a run's assumptions (offline, report)."""
    if a is None:
        return
    for label, text in a.lines():
        log(f"{label}: {text}")
    for w in a.warnings():
        log(f"warning: {w}")


def _run(argv: list[str] | None) -> int:
    a = parse_args(argv)
    from ..bags.offline import cli_nodes, run_offline      # numpy: after the parse (--help)
    from ..progress import Progress
    from ..report.html import write_report
    from ..report.metrics import truth_rows
    over = param_overrides.apply_overrides(a.param, cli_nodes())
    if over:
        print("parameters: " + param_overrides.describe(over))
    with Progress(float("nan"), label="offline") as bar:    # quiet: UAV_PROP_QUIET=1
        res = run_offline(a.bag, a.out, remaps=parse_remaps(a.remap), params_dir=a.params_dir,
                          overwrite=a.overwrite, duration_s=a.duration,
                          propulsion_params=over.get("propulsion_node"),
                          estimator_params=over.get("estimator_node"), progress=bar,
                          tables=a.table, write_bag=not a.no_bag,
                          output_rate_hz=a.output_rate_hz)
        bar.close(done=res.bag_duration_s)
    for note in res.notes:
        print(f"note: {note}")
    print(f"{res.out}: {res.input_messages} input messages -> {res.output_messages} outputs ("
          + ", ".join(f"{t} {n}" for t, n in res.counts.items()) + ")"
          + (f"; {res.corrupt_messages} corrupt skipped" if res.corrupt_messages else ""))
    print(f"offline: {res.wall_s:.2f} s wall (+{res.setup_s:.2f} s set-up) for "
          f"{res.bag_duration_s:.0f} s of flight: {res.messages_per_s:,.0f} input msgs/s, "
          f"x{res.x_real_time:,.0f} real time")
    print_assumptions(res.assumptions)
    for topic, path in res.tables.items():
        print(f"table: {path}")
    v = res.validity
    for line in v.lines():
        print(line)
    if not a.no_report and not a.no_bag:
        s = write_report(res.out, a.report)
        print(f"report: {s['html']} ({len(s['figures'])} figures, {len(s['events'])} events "
              f"of {len(s['event_kinds'])} kinds)")
        if "t_reserve_rule" in s:
            for label, text in truth_rows(s):
                print(f"  {label}: {text}")
    return report_failure(v)


def report_failure(v, log=lambda text: print(text, file=sys.stderr)) -> int:
    """Exit status 3 with the main reason when fewer than half of the estimates after the
    start-up are valid (:meth:`~..bags.validity.ValidityTally.failed`)."""
    if not v.failed():
        return 0
    reasons = v.main_reasons(1)
    log(f"error: only {v.judged_valid_fraction:.1%} of the {v.judged} estimates after the "
        f"start-up are valid (below 50 %)" + (f"; main reason ({reasons[0][0]} estimates): {reasons[0][1]}"
                            if reasons else ""))
    return 3


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
