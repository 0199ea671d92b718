"""``python -m uav_prop_model.bench [--out out/bench] [--quick]`` (see bench/run.py)."""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench",
                                 description="Estimator benchmark: uav_prop EKF (fixed and "
                                             "adaptive) vs open loop, coulomb counting, "
                                             "PX4-style, ProgPy UKF; accuracy and speed.")
    ap.add_argument("--out", default="out/bench", help="output directory (results.json, "
                                                       "table.txt)")
    ap.add_argument("--quick", action="store_true",
                    help="tiny run (2 docile scenarios, first 420 s) for the schema test")
    ap.add_argument("--only", default=None,
                    help="comma-separated scenario names (e.g. dynamic_nominal,"
                         "sprints_nominal): run just these, to iterate")
    ap.add_argument("--docs", default=None,
                    help="also write the markdown report to this path (e.g. docs/bench.md)")
    a = ap.parse_args(argv)
    from .report import write_markdown
    from .run import format_table, run_bench

    t0 = time.perf_counter()
    print(f"uav_prop bench{' (quick)' if a.quick else ''}: scenarios ...", flush=True)
    from ..progress import Progress
    with Progress(math.nan, label="bench", unit="steps") as bar:   # UAV_PROP_QUIET=1: silent
        only = [n.strip() for n in a.only.split(",") if n.strip()] if a.only else None
        doc = run_bench(Path(a.out), quick=a.quick, progress=bar, only=only,
                        log=lambda text: bar.write(text, sys.stdout))
    print()
    print(format_table(doc["results"], doc["speed"]))
    md = write_markdown(doc, Path(a.out) / "bench.md")
    if a.docs:
        Path(a.docs).write_text(md)
    print(f"wrote {Path(a.out) / 'results.json'}; wall time {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
