"""How long does ``uav_prop SUB --help`` take? Each subcommand's help, wall time, in a fresh
interpreter as a user starts it (issue 28: every help under a second).

    python -m uav_prop_model.bench.cli_speed [--repeat 3] [--only demo,soak]

Runs ``python -m uav_prop_model.cli.main SUB --help`` (and the top level's ``--help``)
``--repeat`` times each and prints the best and the median wall time per subcommand, and the
heavy modules (rclpy, numpy, scipy, matplotlib, filterpy) the help imported. Exit 1 if a best
time is 1 s or more. Timings depend on the machine's load: the best of several runs is the
figure to compare.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import time

HEAVY = ("rclpy", "numpy", "scipy", "matplotlib", "filterpy")
LIMIT_S = 1.0
# run in the child: the subcommand's help, then (at exit) the heavy modules it imported
_CHILD = ("import atexit, sys\n"
          "atexit.register(lambda: sys.__stderr__.write('HEAVY:' + ','.join(m for m in {heavy!r}"
          " if m in sys.modules) + '\\n'))\n"
          "from uav_prop_model.cli.main import main\n"
          "sys.exit(main({argv!r}))\n")


def help_run(argv: list[str]) -> tuple[float, list[str], int]:
    """(wall seconds, heavy modules imported, exit status) of ``uav_prop ARGV`` in a fresh
    interpreter."""
    code = _CHILD.format(heavy=HEAVY, argv=list(argv))
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=dict(os.environ), timeout=120)
    wall = time.perf_counter() - t0
    line = next((x for x in p.stderr.splitlines() if x.startswith("HEAVY:")), "HEAVY:")
    return wall, [m for m in line[len("HEAVY:"):].split(",") if m], p.returncode


def subcommands() -> list[str]:
    """The subcommands ``uav_prop --help`` lists (the bench sees the command as a user does)."""
    p = subprocess.run([sys.executable, "-m", "uav_prop_model.cli.main", "--help"],
                       capture_output=True, text=True, check=True, timeout=60)
    listing = p.stdout.split("SUBCOMMAND\n", 1)[-1].split("\noptions:", 1)[0]
    return re.findall(r"^    ([a-z_]+)\b", listing, re.M)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.cli_speed",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per subcommand (3)")
    ap.add_argument("--only", default=None, help="comma-separated subcommands")
    a = ap.parse_args(argv)
    names = a.only.split(",") if a.only else [""] + subcommands()
    print(f"{'uav_prop SUB --help':<22} {'best s':>7} {'median s':>9}  heavy imports")
    slow = []
    for name in names:
        runs = [help_run(([name] if name else []) + ["--help"]) for _ in range(a.repeat)]
        walls = [w for w, _, _ in runs]
        heavy = runs[-1][1]
        bad = [rc for _, _, rc in runs if rc != 0]
        print(f"{name or '(top level)':<22} {min(walls):7.2f} {statistics.median(walls):9.2f}"
              f"  {', '.join(heavy) or '-'}" + (f"  exit {bad[0]}" if bad else ""), flush=True)
        if min(walls) >= LIMIT_S or bad:
            slow.append(name or "(top level)")
    print(f"load average {os.getloadavg()[0]:.2f}; over {LIMIT_S:g} s or failing: "
          f"{', '.join(slow) or 'none'}")
    return 1 if slow else 0


if __name__ == "__main__":
    sys.exit(main())
