"""The command lines of the bench's long runs, apart from :mod:`.soak` and :mod:`.reproduce`
(which import numpy, matplotlib and the nodes at their top) so that ``uav_prop soak --help``
and ``uav_prop reproduce --help`` answer at once (``cli.main.LIGHT_PARSERS``)."""
from __future__ import annotations

import argparse


def parse_soak_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.soak",
                                 description="Soak test: random-message fuzz plus a long "
                                 "simulated flight through the processors; exit 1 if a target "
                                 "is missed (crashes, NaN published valid, RSS growth, "
                                 "covariance not positive definite, SOC beyond 2 sigma overall "
                                 "or in a segment, sigma below the calibration floor, an "
                                 "injected swap or offset not named).")
    ap.add_argument("--fuzz-messages", type=int, default=100_000)
    ap.add_argument("--hours", type=float, default=10.0)
    ap.add_argument("--rate-hz", type=float, default=10.0, help="flight-condition rate")
    ap.add_argument("--json", default="", help="also write the figures to this file")
    return ap.parse_args(argv)


def parse_reproduce_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.reproduce",
                                 description="Reproduce Gong & Verstraete (2015) Figs. 8-21 and "
                                 "23, summary.json and comparison.md.")
    ap.add_argument("--out", default="out/reproduce", help="output directory")
    ap.add_argument("--dt", type=float, default=1.0, help="simulation step [s]")
    return ap.parse_args(argv)
