"""The fixed-wing identification on a real flight: ``python -m uav_prop_model.bench.solar_surfer_check``.

The MIT Solar Surfer's flight 3 (``../shared/data/flights/solar_surfer``, SOURCE.md: a 9.4 kg,
4.3 m span PX4 seaplane; t0 = 539330432 us; airborne about 576-838 s after t0):

1. described: ``config/aircraft/solar_surfer.yaml`` (the owner's description and its
   sigmas, no flight data in it);
2. calibrated: cd0, k_induced and the propulsive efficiency fitted
   (:func:`~uav_prop_model.identification.fit.fit_segments`) on the steady segments
   (:class:`~uav_prop_model.identification.segments.SegmentCriteria` defaults) **before**
   ``--split`` (700 s after t0) only;
3. checked: the model's power against the measured mean V x I of every 30 s airborne window
   (:func:`~uav_prop_model.identification.segments.window_means`, the same minimum airspeed)
   **after** the split, for the described and the calibrated terms. Errors: per window
   (model - measured) / measured, their mean absolute value, and the energy error
   sum(model - measured) / sum(measured) over the windows.

Nothing is tuned to this flight: the segment criteria are the module defaults and the prior
is the description file's.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from ..config import shared_data
from ..bags.flight_csv import read_px4_csv
from ..aircraft_file import load_aircraft
from ..identification import fit, fixed_wing, segments

T0_S = 539.330432          # the author's t0 (539330432 us)
SPLIT_S = 700.0            # fit before, check after (s after t0)
CHECK_WINDOW_S = 30.0
FIT_TERMS = fixed_wing.DEFAULT_FIT      # cd0, k_induced, propulsive_efficiency


def default_data_dir() -> Path:
    return shared_data("flights", "solar_surfer")


def run(data_dir: str | Path | None = None, description: str | Path | None = None,
        split_s: float = SPLIT_S) -> dict:
    """Fit before ``split_s``, check after; the figures as a dict (see module docstring)."""
    af = load_aircraft(str(description) if description else "solar_surfer")
    desc_path = af.path
    s = read_px4_csv(data_dir or default_data_dir())
    log = segments.FlightLog.from_series(s, "solar_surfer/flight3")
    crit = segments.SegmentCriteria()
    train = segments.steady_segments(log, crit, t_to_s=T0_S + split_s)
    check = segments.window_means(
        log, segments.SegmentCriteria(window_s=CHECK_WINDOW_S), t_from_s=T0_S + split_s)
    model = fixed_wing.FixedWingPower.from_aircraft(af)
    prior = fixed_wing.prior_from_aircraft(af, FIT_TERMS)
    res = fit.fit_segments(model, train, prior)
    return {"description": str(desc_path), "criteria": crit, "prior": prior, "fit": res,
            "train": train, "check": check,
            "calibrated": fit.window_errors(model, res.terms, check),
            "described": fit.window_errors(model, {k: t.mean for k, t in prior.items()}, check)}


def render(out: dict) -> str:
    res, prior = out["fit"], out["prior"]
    lines = [f"Solar Surfer flight 3: fit on {res.n_segments} steady segments before "
             f"{SPLIT_S:.0f} s after t0 ({out['criteria']}), check on "
             f"{len(out['check'])} {CHECK_WINDOW_S:.0f} s airborne windows after",
             f"description: {out['description']}", *fit.term_lines(res, prior)]
    lines.append("check window [s after t0]: measured W | described W | calibrated W")
    for i, w in enumerate(out["check"]):
        lines.append(f"  {w.t_start_s - T0_S:6.0f}-{w.t_end_s - T0_S:4.0f}: "
                     f"{w.power_w:6.1f} | {out['described']['predicted_w'][i]:6.1f} | "
                     f"{out['calibrated']['predicted_w'][i]:6.1f}")
    for name in ("described", "calibrated"):
        e = out[name]
        lines.append(f"{name}: mean |error| {e['mean_abs_relative']:.1%}, energy error "
                     f"{e['energy_relative']:+.1%}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bench.solar_surfer_check",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=None, help="the solar_surfer CSV folder")
    ap.add_argument("--description", default=None, help="aircraft description YAML")
    a = ap.parse_args(argv)
    if not (Path(a.data) if a.data else default_data_dir()).is_dir():
        print("error: no solar_surfer data folder (--data)", file=sys.stderr)
        return 2
    print(render(run(a.data, a.description)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
