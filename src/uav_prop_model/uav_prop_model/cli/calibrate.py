"""``uav_prop calibrate LOG... --aircraft NAME|PATH --out FILE [--from-s T] [--until-s T]``: an
aircraft's power-model terms identified from its own flights.

LOG: an imported bag (``/uav_prop/flight_condition`` and ``/battery``, as ``uav_prop import``
writes them) or anything ``uav_prop import`` accepts (imported to a temporary bag first).
NAME|PATH: the base aircraft file (:func:`uav_prop_model.aircraft_file.load_aircraft`); its
vehicle type says what is fitted: a fixed-wing with ``propulsion: {efficiency}`` its cd0,
k_induced and propulsive efficiency (:mod:`uav_prop_model.identification.fixed_wing`, the
chain of :mod:`uav_prop_model.propulsion.efficiency_chain`); a multirotor its figure of merit
and drag area (:mod:`uav_prop_model.identification.multirotor`, the rotorcraft chain; its
segments at any airspeed, airborne = the current above half the described hover current).
From every log its steady airborne segments
(:mod:`~uav_prop_model.identification.segments`; ``--window``, ``--min-airspeed``,
``--min-current`` override the vehicle's criteria; only those inside
``--from-s``/``--until-s``, log time = the bag's stamps)
are fitted together (:func:`~uav_prop_model.identification.fit.fit_segments`, the described
values as the prior; ``--terms``). FILE = the base file's content (its ``file:`` references
made absolute, so they stay valid beside FILE) plus the ``identified:`` block (terms with value
and sigma, covariance, term order, residual RMS, relative error, segments, logs, fitted_on),
which applies when FILE is loaded. A summary is printed.
"""
from __future__ import annotations

import argparse
import dataclasses
import datetime
import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from ..bags.command_line import cli_main
from ..bags.io import BagError, BagReader, deserialize, NS_PER_S
from ..aircraft_file import AircraftFile, load_aircraft
from ..config import ConfigError
from ..identification import fit, fixed_wing, identification_of, multirotor, segments
from ..ros import topics as T

FLIGHT = T.absolute(T.FLIGHT_CONDITION)
BATTERY = T.absolute(T.BATTERY)


def read_bag(bag: str | Path) -> segments.FlightLog:
    """The flight condition and battery series of a bag (header stamps [s]; battery current
    positive discharging, the bag's BatteryState being negative while discharging)."""
    cols = {FLIGHT: ([], [], [], [], []), BATTERY: ([], [], [])}
    with BagReader(bag) as r:
        have = {t for t, i in r.info.topics.items() if i.count}
        missing = [t for t in (FLIGHT, BATTERY) if t not in have]
        if missing:
            raise BagError(f"no steady airborne segments: bag '{bag}' has no "
                           f"{' and no '.join(missing)} (needs both; has "
                           f"{', '.join(sorted(have)) or 'no topics'})")
        for m in r.messages([FLIGHT, BATTERY]):
            msg = deserialize(m.data, m.msgtype)
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            t = t if t > 0 else m.log_time_ns / NS_PER_S
            if m.topic == FLIGHT:
                vals = (t, msg.airspeed_mps, msg.climb_rate_mps, msg.altitude_m,
                        msg.air_density_kgpm3)
            else:
                vals = (t, msg.voltage, -msg.current)
            for c, v in zip(cols[m.topic], vals):
                c.append(float(v))
    f = [np.asarray(c) for c in cols[FLIGHT]]
    b = [np.asarray(c) for c in cols[BATTERY]]
    fo, bo = np.argsort(f[0], kind="stable"), np.argsort(b[0], kind="stable")
    return segments.FlightLog(*(c[fo] for c in f), *(c[bo] for c in b), name=str(bag))


def _is_bag(p: Path) -> bool:
    return p.is_dir() and (p / "metadata.yaml").is_file()


def import_to(log: str, tmp: Path) -> Path:
    """``log`` imported to a bag under ``tmp`` with the importer ``uav_prop import`` picks."""
    from importlib import import_module
    from ..bags.importers import importer_for
    module = importer_for(log)
    if module is None:
        raise BagError(f"log '{log}': not a bag and not a log `uav_prop import` reads "
                       "(.ulg, .bin, .tlog, a flight CSV or a PX4 CSV export folder)")
    out = tmp / (Path(log).stem or "log")
    import_module(module).convert(log, out)
    return out


def load_logs(logs: list[str]) -> list[segments.FlightLog]:
    out = []
    with tempfile.TemporaryDirectory(prefix="uav_prop_calibrate_") as tmp:
        for log in logs:
            p = Path(log)
            bag = p if _is_bag(p) else import_to(log, Path(tmp))
            fl = read_bag(bag)
            fl.name = str(p.resolve())
            out.append(fl)
    return out


def with_absolute_files(af: AircraftFile) -> dict:
    """The file's content with every section's ``file:`` made absolute (so that it stays
    valid wherever the calibrated file is written)."""
    out = {}
    for k, v in af.data.items():
        if isinstance(v, dict) and "file" in v:
            v = {**v, "file": str(af.section_file(k))}
        out[k] = v
    return out


def model_prior_criteria(af: AircraftFile, terms=None, criteria_overrides=None):
    """(power model, prior of ``terms`` (None: the vehicle's default), segment criteria (the
    vehicle's, ``criteria_overrides`` applied)) for ``af``."""
    ident = identification_of(af)
    terms = tuple(terms or ident.DEFAULT_FIT)
    if ident is multirotor:
        model, crit = multirotor.MultirotorPower.from_aircraft(af), \
            multirotor.segment_criteria(af)
    else:
        model, crit = fixed_wing.FixedWingPower.from_aircraft(af), segments.SegmentCriteria()
    crit = dataclasses.replace(crit, **(criteria_overrides or {}))
    return model, ident.prior_from_aircraft(af, terms), crit


def calibrate(logs: list[str], aircraft: str | Path, out: str | Path, terms=None,
              criteria_overrides: dict | None = None,
              t_from_s: float = -math.inf, t_until_s: float = math.inf) -> dict:
    """Fit, write FILE, return the written content (see module docstring)."""
    af = load_aircraft(str(aircraft))
    model, prior, criteria = model_prior_criteria(af, terms, criteria_overrides)
    segs, empty = [], []
    for fl in load_logs(logs):
        got = segments.steady_segments(fl, criteria, t_from_s, t_until_s)
        segs += got
        if not got:
            empty.append(fl.name)
    if not segs:
        raise BagError(f"no steady airborne segments: none in {', '.join(empty)} "
                       f"({criteria}; log time {t_from_s:g} s to {t_until_s:g} s)")
    res = fit.fit_segments(model, segs, prior)
    block = res.as_dict()
    block["logs"] = sorted({s.log for s in segs})
    block["fitted_on"] = datetime.date.today().isoformat()
    block["criteria"] = {k: getattr(criteria, k) for k in criteria.__dataclass_fields__}
    block["log_time_s"] = [t_from_s if math.isfinite(t_from_s) else None,
                           t_until_s if math.isfinite(t_until_s) else None]
    written = {k: v for k, v in with_absolute_files(af).items() if k != "identified"}
    written["identified"] = block
    Path(out).write_text(yaml.safe_dump(written, sort_keys=False, default_flow_style=None,
                                        width=100))
    return written


def summary(written: dict) -> str:
    b = written["identified"]
    lines = [f"identified on {b['segments']} steady segments of {len(b['logs'])} log(s):"]
    lines += [f"  {k}: {t['value']:.5g} +/- {t['sigma']:.2g}" for k, t in b["terms"].items()]
    lines.append(f"residual RMS {b['residual_rms_w']:.1f} W "
                 f"({b['relative_error']:.1%} of the mean power), noise scale "
                 f"{b['noise_scale']:.2f}")
    lines += [f"log: {x}" for x in b["logs"]]
    return "\n".join(lines)


def _run(argv) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.cli.calibrate",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("logs", nargs="+", metavar="LOG", help="bag, or a log uav_prop import reads")
    ap.add_argument("--aircraft", required=True, metavar="NAME|PATH",
                    help="the base aircraft file (a name in config/aircraft/ or a path)")
    ap.add_argument("--out", required=True, help="the calibrated aircraft file to write")
    ap.add_argument("--from-s", type=float, default=-math.inf, metavar="T",
                    help="fit only segments from log time T [s] (the bag's stamps)")
    ap.add_argument("--until-s", type=float, default=math.inf, metavar="T",
                    help="fit only segments ending by log time T [s] (the bag's stamps)")
    ap.add_argument("--terms", default="",
                    help=f"terms to fit (default: fixed-wing {','.join(fixed_wing.DEFAULT_FIT)}"
                    f" of {', '.join(fixed_wing.TERMS)}; multirotor "
                    f"{','.join(multirotor.DEFAULT_FIT)} of {', '.join(multirotor.TERMS)})")
    d = segments.SegmentCriteria()
    ap.add_argument("--window", type=float, default=None, metavar="S",
                    help=f"segment length [s] (default {d.window_s})")
    ap.add_argument("--min-airspeed", type=float, default=None, metavar="M_S",
                    help=f"airborne above this airspeed [m/s] (default: fixed-wing "
                    f"{d.min_airspeed_mps}, multirotor 0)")
    ap.add_argument("--min-current", type=float, default=None, metavar="A",
                    help=f"powered above this current [A] (default: fixed-wing "
                    f"{d.min_current_a}, multirotor half the described hover current)")
    a = ap.parse_args(argv)
    over = {k: v for k, v in (("window_s", a.window), ("min_airspeed_mps", a.min_airspeed),
                              ("min_current_a", a.min_current)) if v is not None}
    try:
        written = calibrate(a.logs, a.aircraft, a.out,
                            tuple(t.strip() for t in a.terms.split(",") if t.strip()) or None,
                            over, a.from_s, a.until_s)
    except (fixed_wing.DescriptionError, ConfigError, ValueError) as exc:
        raise BagError(str(exc)) from None
    print(summary(written))
    print(f"written: {a.out}")
    return 0 if all(math.isfinite(t["sigma"]) for t in written["identified"]["terms"].values()
                    ) else 1


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
