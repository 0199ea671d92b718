"""The multirotor identification on real flights: ``python -m uav_prop_model.bench.m100_check``.

The CMU DJI Matrice 100 package-delivery flights (``../shared/data/flights/cmu_m100``,
SOURCE.md: every tenth flight of the dataset, 1-7 min each, 0-750 g payload per flight, the
payload of each flight not in these CSVs; airspeed = the anemometer's air speed relative to
the vehicle):

1. described: ``config/aircraft/dji_m100.yaml`` (the owner's description: 2.4 kg take-off
   mass without payload, and its ``uncertainty`` sigmas; no flight data in it);
2. calibrated: the figure of merit and drag area fitted
   (:func:`~uav_prop_model.identification.fit.fit_segments`) on the steady segments
   (:func:`~uav_prop_model.identification.multirotor.segment_criteria`) of the **fit**
   flights (default 001-101) only;
3. checked: the model's power against the measured mean V x I of every 30 s airborne window
   (:func:`~uav_prop_model.identification.segments.window_means`, the same airborne floor)
   of the **held-out** flights (default 111-201), for the described and the calibrated terms:
   per window (model - measured) / measured, its mean absolute value, the mean (bias), and
   the energy error sum(model - measured) / sum(measured).

Nothing is tuned to these flights: the criteria and the prior are the description's. The
mass is not fitted (the payload is unknown per flight; it shows as scatter and as a bias of
the fitted FM towards the mean payload's power).
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

from ..config import shared_data
from ..aircraft_file import load_aircraft
from ..bags.flight_csv import read_m100
from ..identification import fit, multirotor, segments

FIT_FLIGHTS = tuple(range(1, 102, 10))        # 001 .. 101
CHECK_FLIGHTS = tuple(range(111, 202, 10))    # 111 .. 201
CHECK_WINDOW_S = 30.0


def default_data_dir() -> Path:
    return shared_data("flights", "cmu_m100")


def _logs(data_dir: Path, flights) -> list[segments.FlightLog]:
    out = []
    for n in flights:
        p = data_dir / f"flight_{n:03d}.csv"
        if p.is_file():
            out.append(segments.FlightLog.from_series(read_m100(p), p.stem))
    return out


def run(data_dir: str | Path | None = None, description: str | Path | None = None,
        fit_flights=FIT_FLIGHTS, check_flights=CHECK_FLIGHTS,
        terms=multirotor.DEFAULT_FIT) -> dict:
    """Fit on ``fit_flights``, check on ``check_flights`` (see module docstring)."""
    d = Path(data_dir) if data_dir else default_data_dir()
    af = load_aircraft(str(description) if description else "dji_m100")
    crit = multirotor.segment_criteria(af)
    train = [s for fl in _logs(d, fit_flights) for s in segments.steady_segments(fl, crit)]
    wcrit = dataclasses.replace(crit, window_s=CHECK_WINDOW_S)
    check = [w for fl in _logs(d, check_flights) for w in segments.window_means(fl, wcrit)]
    if not train or not check:
        raise ValueError(f"no segments to fit ({len(train)}) or check ({len(check)}) in {d}")
    model = multirotor.MultirotorPower.from_aircraft(af)
    prior = multirotor.prior_from_aircraft(af, terms)
    res = fit.fit_segments(model, train, prior)
    return {"description": str(af.path), "criteria": crit, "prior": prior, "fit": res,
            "train": train, "check": check, "fit_flights": fit_flights,
            "check_flights": check_flights,
            "calibrated": fit.window_errors(model, res.terms, check),
            "described": fit.window_errors(model, {k: t.mean for k, t in prior.items()}, check)}


def render(out: dict) -> str:
    res, prior = out["fit"], out["prior"]
    ff, cf = out["fit_flights"], out["check_flights"]
    lines = [f"DJI M100 (CMU): fit on {res.n_segments} steady segments of flights "
             f"{ff[0]:03d}-{ff[-1]:03d}, check on {len(out['check'])} {CHECK_WINDOW_S:.0f} s "
             f"airborne windows of held-out flights {cf[0]:03d}-{cf[-1]:03d}",
             f"criteria: {out['criteria']}",
             f"description: {out['description']}", *fit.term_lines(res, prior)]
    meas = np.array([w.power_w for w in out["check"]])
    lines.append(f"held-out windows: measured mean {meas.mean():.1f} W "
                 f"(range {meas.min():.0f}-{meas.max():.0f} W)")
    for name in ("described", "calibrated"):
        e = out[name]
        lines.append(f"{name}: mean |error| {e['mean_abs_relative']:.1%}, mean error "
                     f"{e['mean_relative']:+.1%}, energy error {e['energy_relative']:+.1%}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.m100_check",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="the cmu_m100 CSV folder")
    ap.add_argument("--description", default=None, help="aircraft description YAML")
    ap.add_argument("--terms", default=",".join(multirotor.DEFAULT_FIT),
                    help=f"terms to fit, of {', '.join(multirotor.TERMS)}")
    a = ap.parse_args(argv)
    if not (Path(a.data) if a.data else default_data_dir()).is_dir():
        print("error: no cmu_m100 data folder (--data)", file=sys.stderr)
        return 2
    terms = tuple(t.strip() for t in a.terms.split(",") if t.strip())
    print(render(run(a.data, a.description, terms=terms)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
