"""Real flight CSVs -> uav_prop bag: ``python -m uav_prop_model.bags.flight_csv LOG --out BAG``.

Two public data sets (provenance and columns in their ``SOURCE.md``, ``../shared/data/flights``):

* **PX4 ``ulog2csv`` export** (the MIT Solar Surfer, a folder holding
  ``*_battery_status_1.csv``, ``*_airspeed_validated_0.csv``, ``*_vehicle_air_data_0.csv``,
  ``*_vehicle_local_position_0.csv``): ``/battery`` from ``voltage_v``/``current_a`` (instance
  ``--battery-instance``, default 1 = propulsion; 0 V / -1 A = not measured -> NaN);
  ``/uav_prop/flight_condition`` at the airspeed rate: true airspeed ``true_airspeed_m_s``
  (negatives, the sensor's offset at rest on the water, are unknown: NaN, counted in a note,
  the importers' one rule :func:`~.log_import.unknown_negative_airspeed`),
  climb = -``vz``, ground speed = hypot(``vx``, ``vy``) (latest local position), altitude AMSL =
  ``baro_alt_meter`` and density = ``rho`` (latest air data). Stamps = the PX4 microseconds
  as seconds, as :mod:`.ulog` keeps them.
* **DJI M100 CSV** (CMU package-delivery flights, one file, recognised by its columns):
  ``/battery`` from ``battery_voltage``/``battery_current`` (positive discharging in the CSV);
  ``/uav_prop/flight_condition`` with airspeed = ``wind_speed`` (the anemometer's air speed
  relative to the vehicle), climb = ``velocity_z`` (up), altitude = ``position_z`` (m MSL),
  density NaN (not measured), ground speed = hypot(``velocity_x``, ``velocity_y``). Stamps =
  :data:`M100_T0_S` + the CSV's ``time`` (the CSV starts at 0).

Either way the bag is the one an imported autopilot log gives (:mod:`.log_import`): current
negative while discharging. :func:`read_flight` gives the same series as plain arrays
(:class:`FlightSeries`) for analysis without a bag (identification, bench).
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..ros import topics as T
from .command_line import cli_main
from .io import BagError
from .log_import import (ImportResult, add_aircraft_argument, run_import,
                         unknown_negative_airspeed, write_bag)

NAN = math.nan
M100_T0_S = 1_600_000_000.0      # stamp of M100 CSV time 0 (2020-09-13, the dataset's year)
M100_COLUMNS = ("time", "wind_speed", "battery_voltage", "battery_current", "position_z",
                "velocity_x", "velocity_y", "velocity_z")
PX4_TOPICS = {"battery": "battery_status_{}", "airspeed": "airspeed_validated_0",
              "air": "vehicle_air_data_0", "lpos": "vehicle_local_position_0"}


@dataclass
class FlightSeries:
    """One log as arrays, SI units. Battery: time [s], voltage [V], current [A, positive
    discharging]. Flight condition: time [s], true airspeed [m/s], climb rate [m/s, up],
    altitude [m AMSL], air density [kg/m^3, NaN = not measured], ground speed [m/s]."""

    source: str
    kind: str                         # "px4_csv" | "cmu_m100"
    battery_t_s: np.ndarray
    voltage_v: np.ndarray
    current_a: np.ndarray
    flight_t_s: np.ndarray
    airspeed_mps: np.ndarray
    climb_rate_mps: np.ndarray
    altitude_m: np.ndarray
    air_density_kgpm3: np.ndarray
    ground_speed_mps: np.ndarray
    notes: list[str] = field(default_factory=list)


def read_csv_columns(path: str | Path, columns: tuple[str, ...], time_column: str | None = None
                     ) -> dict[str, np.ndarray]:
    """The named columns of a CSV as float arrays, rows with a repeated or backward
    ``time_column`` (default: the first column asked for) dropped. ValueError naming the file
    on a missing column, an unreadable number or fewer than 2 rows."""
    path = Path(path)
    with path.open(newline="") as f:
        rows = csv.DictReader(f)
        missing = [c for c in columns if c not in (rows.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: missing column(s) {missing} (has {rows.fieldnames})")
        try:
            data = np.array([[float(r[c]) for c in columns] for r in rows], dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{path}: unreadable number ({exc})") from None
    if len(data) < 2:
        raise ValueError(f"{path}: fewer than 2 samples")
    k = columns.index(time_column or columns[0])
    keep = np.concatenate(([True], np.diff(data[:, k]) > 0))
    data = data[keep]
    return {c: data[:, i] for i, c in enumerate(columns)}


def _latest(t_src: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The latest ``values`` sample at or before each ``t`` (NaN before the first)."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    out = np.full(len(t), NAN)
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def px4_files(folder: str | Path, battery_instance: int = 1) -> dict[str, Path] | None:
    """The four ulog2csv topic files of ``folder`` (any log-name prefix), None if one is
    missing (then the folder is not a PX4 CSV export)."""
    folder = Path(folder)
    if not folder.is_dir():
        return None
    out = {}
    for key, topic in PX4_TOPICS.items():
        hits = sorted(folder.glob(f"*_{topic.format(battery_instance)}.csv"))
        if len(hits) != 1:
            return None
        out[key] = hits[0]
    return out


def read_px4_csv(folder: str | Path, battery_instance: int = 1) -> FlightSeries:
    """A PX4 ulog2csv export folder (see module docstring) -> :class:`FlightSeries`."""
    files = px4_files(folder, battery_instance)
    if files is None:
        raise BagError(f"'{folder}': not a PX4 CSV export folder (needs one each of "
                       + ", ".join(f"*_{t.format(battery_instance)}.csv"
                                   for t in PX4_TOPICS.values()) + ")")
    us = "timestamp"
    bat = read_csv_columns(files["battery"], (us, "voltage_v", "current_a"))
    arsp = read_csv_columns(files["airspeed"], (us, "true_airspeed_m_s"))
    air = read_csv_columns(files["air"], (us, "baro_alt_meter", "rho"))
    lpos = read_csv_columns(files["lpos"], (us, "vx", "vy", "vz"))
    notes = []
    v = np.where(bat["voltage_v"] > 0, bat["voltage_v"], NAN)
    i = bat["current_a"].copy()
    bad = (i == -1.0) | ~np.isfinite(i)
    i[bad] = NAN
    if bad.any():
        notes.append(f"battery current not measured (PX4 -1) in {int(bad.sum())} of {len(i)} "
                     "samples: NaN")
    t = arsp[us]
    tas = unknown_negative_airspeed(arsp["true_airspeed_m_s"], notes)
    rho = _latest(air[us], air["rho"], t)
    gs = np.hypot(_latest(lpos[us], lpos["vx"], t), _latest(lpos[us], lpos["vy"], t))
    return FlightSeries(
        str(Path(folder).resolve()), "px4_csv", bat[us] * 1e-6, v, i, t * 1e-6, tas,
        -_latest(lpos[us], lpos["vz"], t), _latest(air[us], air["baro_alt_meter"], t),
        np.where(rho > 0, rho, NAN), gs, notes)


def is_m100_csv(path: str | Path) -> bool:
    """True if ``path`` is a CSV whose header has the M100 columns."""
    p = Path(path)
    if not p.is_file() or p.suffix.lower() != ".csv":
        return False
    with p.open(newline="") as f:
        header = next(csv.reader(f), [])
    return set(M100_COLUMNS) <= set(header)


def read_m100(path: str | Path) -> FlightSeries:
    """A CMU DJI M100 flight CSV (see module docstring) -> :class:`FlightSeries`; times are
    the CSV's own (from 0), the bag adds :data:`M100_T0_S`."""
    c = read_csv_columns(path, M100_COLUMNS)
    t = c["time"]
    return FlightSeries(
        str(Path(path).resolve()), "cmu_m100", t, c["battery_voltage"], c["battery_current"],
        t, c["wind_speed"], c["velocity_z"], c["position_z"], np.full(len(t), NAN),
        np.hypot(c["velocity_x"], c["velocity_y"]),
        ["airspeed = anemometer air speed relative to the vehicle (a multirotor's); "
         "density not measured (NaN)"])


def read_flight(path: str | Path, battery_instance: int = 1) -> FlightSeries:
    """A PX4 CSV export folder or an M100 CSV file -> :class:`FlightSeries`."""
    p = Path(path)
    if p.is_dir():
        return read_px4_csv(p, battery_instance)
    if not p.is_file():
        raise BagError(f"log '{p}' does not exist")
    if not is_m100_csv(p):
        raise BagError(f"'{p}': not a known flight CSV (an M100 CSV has the columns "
                       f"{', '.join(M100_COLUMNS)}; a PX4 ulog2csv export is given as its "
                       "folder)")
    try:
        return read_m100(p)
    except ValueError as exc:
        raise BagError(str(exc)) from None


def is_flight_csv(path: str | Path) -> bool:
    """What :func:`read_flight` accepts (a PX4 export folder or an M100 CSV)."""
    return px4_files(path) is not None or is_m100_csv(path)


def default_time_offset_s(s: FlightSeries) -> float:
    """[s] added to a log's times in its bag: :data:`M100_T0_S` for an M100 CSV (it starts at
    0), 0 for PX4 (its own microseconds)."""
    return M100_T0_S if s.kind == "cmu_m100" else 0.0


def convert(path, out, *, battery_instance: int = 1, time_offset_s: float | None = None,
            overwrite: bool = False, aircraft: str = "") -> ImportResult:
    """Write the bag of one flight (see module docstring); ``time_offset_s`` [s] is added to
    every time (default: 0 for PX4, :data:`M100_T0_S` for an M100 CSV); ``aircraft``: the
    aircraft file the log is of, recorded in the bag (as the other importers)."""
    from ..autopilot import decode as D
    from ..autopilot.bridge_core import BatteryOut, FlightOut
    from ..ros.mavlink_bridge_node import output_to_msg

    s = read_flight(path, battery_instance)
    off = time_offset_s if time_offset_s is not None else default_time_offset_s(s)
    items: list = []

    def add(t_s: float, o) -> None:
        topic, msg = output_to_msg(o)
        items.append((int(round(t_s * 1e9)), T.absolute(topic), msg))

    inst = battery_instance if s.kind == "px4_csv" else 0
    no_data = 0
    for t, v, i in zip(s.battery_t_s + off, s.voltage_v, s.current_a):
        b = D.BatterySample(inst, float(v), float(i), NAN, NAN, NAN)
        if b.has_data:
            add(t, BatteryOut(float(t), b))
        else:
            no_data += 1
    notes = s.notes + ([f"no battery data (0 V and no current) in {no_data} of "
                        f"{len(s.voltage_v)} battery samples: not written"] if no_data else [])
    cols = zip(s.flight_t_s + off, s.airspeed_mps, s.climb_rate_mps, s.altitude_m,
               s.air_density_kgpm3, s.ground_speed_mps)
    for t, tas, climb, alt, rho, gs in cols:
        add(t, FlightOut(float(t), float(tas), float(climb), float(alt), float(rho), float(gs)))
    return write_bag(out, items, overwrite=overwrite, source=s.source, notes=notes,
                     aircraft=aircraft)


def _run(argv) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.bags.flight_csv",
                                 description="Real flight CSVs (a PX4 ulog2csv export folder, "
                                             "or a DJI M100 CSV) -> uav_prop bag: /battery, "
                                             "/uav_prop/flight_condition.")
    ap.add_argument("log", help="PX4 ulog2csv export folder or M100 flight CSV")
    ap.add_argument("--out", required=True, help="output bag directory")
    ap.add_argument("--battery-instance", type=int, default=1, metavar="N",
                    help="PX4 battery_status instance (default 1: the Solar Surfer's "
                         "propulsion pack)")
    ap.add_argument("--time-offset", type=float, default=None, metavar="S",
                    help="seconds added to every time (default 0 for PX4, "
                         f"{M100_T0_S:.0f} for M100)")
    add_aircraft_argument(ap)
    return run_import(ap, argv, lambda a: convert(
        a.log, a.out, battery_instance=a.battery_instance, time_offset_s=a.time_offset,
        overwrite=a.overwrite, aircraft=a.aircraft))


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
