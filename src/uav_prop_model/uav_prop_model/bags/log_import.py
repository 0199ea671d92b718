"""What the log importers (:mod:`.ulog`, :mod:`.mavlog`) share: the bag they write.

The bag has the topics the live ``mavlink_bridge`` publishes, with the same types and
conventions, so ``uav_prop offline``, ``uav_prop report`` and ``uav_prop replay`` treat an
imported log as a recording of the bridge:

* ``/uav_prop/flight_condition`` FlightCondition (true airspeed; only where the log has an
  airspeed: a multicopter log gives none, and the bag is then battery-only)
* ``/battery`` sensor_msgs/BatteryState (current negative while discharging; "not measured"
  sentinels -> NaN)
* ``/uav_prop/navigation`` NavigationState, ``/uav_prop/mission_plan`` MissionPlan (if the
  log holds the mission).

Log time = header stamp = the log's own time (see each importer). Messages are written in
time order with the project's atomic writer (:class:`~uav_prop_model.bags.io.BagWriter`).

The bag's metadata (``custom_data``) says where it came from (``uav_prop.imported_from``),
the vehicle type the autopilot flies (``uav_prop.vehicle_type``, ``uav_prop.vehicle_type_source``:
:mod:`~uav_prop_model.autopilot.vehicle_type`) and the autopilot's battery settings
(``uav_prop.log_pack``, and the pack capacity it was set up for as a number,
``uav_prop.log_capacity_ah``: ``uav_prop offline`` runs the log on it where no parameter or
aircraft-file nameplate gives one), which ``uav_prop offline`` / ``report`` then name;
``--aircraft NAME`` (or ``aircraft:=NAME``) records the aircraft to run the log on
(``uav_prop.aircraft``: offline uses it unless given another) and is checked against the
autopilot's vehicle type.

One airspeed rule for every importer (:func:`unknown_negative_airspeed`): a negative true
airspeed is the sensor's zero offset at rest or near hover (a surface vehicle on the water, a
VTOL hovering), not a measurement: it becomes NaN, "unknown", so the flight condition is not
a flight sample (the propulsion node rejects it as non-finite and the estimator uses the
measured power), and the count is a note in the import summary.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..aircraft_file import load_aircraft
from ..autopilot.vehicle_type import AutopilotVehicle, mismatch
from ..ros import topics as T
from ..ros.param_overrides import aircraft_args
from .io import BagError, BagWriter, type_name
from .qos import topic_qos

TOPICS = T.typed(T.FLIGHT_CONDITION, T.BATTERY, T.NAVIGATION, T.MISSION_PLAN)


@dataclass
class ImportResult:
    out: Path
    counts: dict[str, int]
    duration_s: float
    notes: list[str] = field(default_factory=list)
    metadata: dict[str, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> str:
        lines = [f"{self.out}: {self.duration_s:.1f} s of log -> " + ", ".join(
            f"{t} {n}" for t, n in self.counts.items())]
        md = self.metadata
        if md.get("uav_prop.vehicle_type_source"):
            lines.append(f"autopilot vehicle: {md.get('uav_prop.vehicle_type') or 'unknown'} "
                         f"({md['uav_prop.vehicle_type_source']})")
        if md.get("uav_prop.log_pack"):
            lines.append(f"autopilot battery settings: {md['uav_prop.log_pack']}")
        if md.get("uav_prop.aircraft"):
            lines.append(f"aircraft to run it on: {md['uav_prop.aircraft']}")
        lines += [f"note: {n}" for n in self.notes]
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def unknown_negative_airspeed(tas, notes: list[str]) -> np.ndarray:
    """``tas`` [m/s] with its negatives as NaN (module docstring), a note if there were any."""
    out = np.array(tas, dtype=float)
    neg = out < 0.0
    if neg.any():
        notes.append(f"negative true airspeed (the sensor's offset at rest or near hover) in "
                     f"{int(neg.sum())} of {len(out)} samples: unknown (NaN), not flight")
        out[neg] = np.nan
    return out


def add_aircraft_argument(ap) -> None:
    """``--overwrite`` and ``--aircraft NAME`` of the importers (``aircraft:=NAME`` is turned
    into the latter by :func:`run_import`)."""
    ap.add_argument("--overwrite", action="store_true", help="replace an existing OUT")
    ap.add_argument("--aircraft", default="", metavar="NAME",
                    help="aircraft file (config/aircraft/NAME.yaml or a path) to run the log "
                         "on, recorded in the bag and checked against the autopilot's vehicle "
                         "type")


def run_import(ap, argv, convert) -> int:
    """An importer's command line: parse ``argv`` with ``ap`` (``aircraft:=NAME`` accepted),
    ``convert(args)`` -> ImportResult, print its summary."""
    print(convert(ap.parse_args(aircraft_args(argv, to="--aircraft"))).summary())
    return 0


def log_metadata(source: str, vehicle: AutopilotVehicle | None, log_pack: str,
                 aircraft: str = "", log_capacity_ah: float = float("nan")
                 ) -> tuple[dict[str, str], list[str]]:
    """The bag's custom_data (module docstring) and the warnings (a vehicle type mismatch)."""
    md = {"uav_prop.imported_from": source}
    if vehicle is not None:
        md["uav_prop.vehicle_type"] = vehicle.vehicle_type
        md["uav_prop.vehicle_type_source"] = vehicle.source
    if log_pack:
        md["uav_prop.log_pack"] = log_pack
    if log_capacity_ah > 0.0:           # NaN: not set
        md["uav_prop.log_capacity_ah"] = f"{log_capacity_ah:g}"
    warnings = []
    if aircraft:
        af = load_aircraft(aircraft)        # ConfigError (one line, exit 2) if unknown
        md["uav_prop.aircraft"] = aircraft
        bad = mismatch(af.name, af.vehicle_type, vehicle)
        warnings += [bad] if bad else []
    return md, warnings


def write_bag(out: str | Path, items: list[tuple[int, str, object]], *, overwrite: bool,
              source: str, notes: list[str], vehicle: AutopilotVehicle | None = None,
              log_pack: str = "", aircraft: str = "",
              log_capacity_ah: float = float("nan")) -> ImportResult:
    """``items`` = (log time ns, absolute topic, rclpy message); written sorted by time,
    with the metadata of :func:`log_metadata`."""
    md, warnings = log_metadata(source, vehicle, log_pack, aircraft, log_capacity_ah)
    if not items:
        raise BagError(f"{source}: nothing to import (no battery, airspeed or position data "
                       f"found)")
    items.sort(key=lambda it: it[0])
    with BagWriter(out, overwrite=overwrite, custom_data=md) as w:
        for topic in sorted({t for _, t, _ in items}):
            want = TOPICS.get(topic)
            got = type_name(next(m for _, t, m in items if t == topic))
            if want is not None and got != want:
                raise BagError(f"internal: {topic} is {got}, expected {want}")
            w.add_topic(topic, got, topic_qos(topic, depth=50))
        for t_ns, topic, msg in items:
            w.write(topic, t_ns, msg)
        counts = dict(w.counts)
    return ImportResult(Path(out), counts, (items[-1][0] - items[0][0]) / 1e9, notes, md,
                        warnings)


def check_input(path: str | Path, suffixes: tuple[str, ...]) -> Path:
    p = Path(path)
    if not p.is_file():
        raise BagError(f"log '{p}' does not exist or is not a file")
    if p.suffix.lower() not in suffixes:
        raise BagError(f"log '{p}': expected a {'/'.join(suffixes)} file")
    return p

