"""What a run assumed (issue 23 item 5): the aircraft and the pack, and where each came from.

Every output says it -- the estimator's ``assumptions`` diagnostic, the ``uav_prop offline``
summary and its output bag's metadata (``custom_data``, keys ``uav_prop.<name>``), the
``uav_prop report`` summary, the dashboard header -- from one :class:`Assumptions`:

* the aircraft (``aircraft`` parameter): its name, whether it is the built-in default
  (``paper_uav``), its vehicle type, calibrated or not;
* the pack: cells in series, capacity and chemistry, each with its source: ``parameter``
  (a ``pack_*`` parameter), ``aircraft file`` (its ``pack:`` nameplate), ``detected`` (the
  cell count from the first voltage) or ``built-in default`` (the paper's 3S 6.6 Ah LiPo of
  config/battery.yaml; ``battery file`` for another aircraft's characterised pack);
* what the log says, when the run is on an imported log: the autopilot's vehicle type
  (:mod:`.autopilot.vehicle_type`) and its battery settings (PX4 ``BAT1_CAPACITY``,
  ``BAT1_N_CELLS``; ArduPilot ``BATT_CAPACITY``).

:meth:`Assumptions.warnings`: a real log (imported, or any bag the simulator did not make)
run on the built-in aircraft or the built-in pack capacity gets ONE plain warning naming the
parameter to give; a configured vehicle type the autopilot contradicts gets another. ROS-free.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from .aircraft_file import DEFAULT_AIRCRAFT, available_aircraft, load_aircraft
from .config import ConfigError, config_dir

__all__ = ["Assumptions", "AutopilotVehicle", "mismatch", "from_settings", "is_simulated", "PREFIX", "BUILT_IN",
           "DETECTED", "PARAMETER", "AIRCRAFT_FILE"]

PREFIX = "uav_prop."            # bag metadata custom_data keys: PREFIX + field name
PARAMETER, AIRCRAFT_FILE, DETECTED = "parameter", "aircraft file", "detected"
BUILT_IN = "built-in default"
PACK_FIELDS = ("cells_series", "capacity_ah", "chemistry")
LOG_FIELDS = ("vehicle_type", "vehicle_type_source", "log_pack", "real_log")
SIM_KEYS = ("uav_prop.mission", "uav_prop.seed")       # written by the simulator's bags
SIM_TOPIC = "/sim/battery_truth"


@dataclass(frozen=True)
class AutopilotVehicle:
    """The autopilot's vehicle type (``fixed_wing`` | ``multirotor`` | ``vtol`` | '' = not
    an aircraft type / unknown) and where it was read (``source``)."""

    vehicle_type: str
    source: str

    def text(self) -> str:
        return f"{self.vehicle_type or 'unknown'} ({self.source})"


def mismatch(configured_name: str, configured_type: str,
             autopilot: AutopilotVehicle | None) -> str:
    """'' or the sentence saying the configured aircraft is not what the autopilot flies."""
    if autopilot is None or not autopilot.vehicle_type or not configured_type or \
            autopilot.vehicle_type == configured_type:
        return ""
    return (f"vehicle type mismatch: the aircraft {configured_name} is {configured_type}, "
            f"the autopilot flies a {autopilot.vehicle_type} ({autopilot.source}): give "
            f"aircraft:=NAME of a {autopilot.vehicle_type}")


@dataclass
class Assumptions:
    """See the module docstring; the fields are the metadata / diagnostic keys."""

    aircraft: str = DEFAULT_AIRCRAFT
    aircraft_is_default: bool = True
    aircraft_vehicle_type: str = "fixed_wing"
    aircraft_calibrated: bool = False
    pack_cells_series: int = 0
    pack_capacity_ah: float = math.nan
    pack_chemistry: str = "lipo"
    pack_cells_source: str = BUILT_IN
    pack_capacity_source: str = BUILT_IN
    pack_chemistry_source: str = BUILT_IN
    pack_note: str = ""                 # e.g. "detected 6S from a rest voltage of 24.1 V"
    vehicle_type: str = ""              # the autopilot's (from the log / HEARTBEAT)
    vehicle_type_source: str = ""
    log_pack: str = ""                  # the log autopilot's battery settings, as text
    real_log: bool = False
    extra: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ text
    def aircraft_line(self) -> str:
        what = "built-in default, " if self.aircraft_is_default else ""
        cal = "calibrated" if self.aircraft_calibrated else "not calibrated"
        return f"{self.aircraft} ({what}{self.aircraft_vehicle_type}, {cal})"

    def pack_line(self) -> str:
        cells = f"{self.pack_cells_series}S" if self.pack_cells_series else "?S"
        cap = f"{self.pack_capacity_ah:g} Ah" if math.isfinite(self.pack_capacity_ah) else "? Ah"
        cells_src = self.pack_cells_source
        if cells_src == DETECTED:
            cells_src = self.pack_note or "to be detected from the first voltage"
        return (f"{cells} {cap} {self.pack_chemistry} (cells: {cells_src}; capacity: "
                f"{self.pack_capacity_source}; chemistry: {self.pack_chemistry_source})")

    def autopilot_line(self) -> str:
        if not self.vehicle_type_source:
            return ""
        return f"{self.vehicle_type or 'unknown'} ({self.vehicle_type_source})"

    def lines(self) -> list[tuple[str, str]]:
        """(label, text) rows for a summary: aircraft, pack, the autopilot's vehicle."""
        rows = [("aircraft", self.aircraft_line()), ("pack", self.pack_line())]
        if self.autopilot_line():
            rows.append(("autopilot vehicle", self.autopilot_line()))
        if self.log_pack:
            rows.append(("autopilot battery settings", self.log_pack))
        return rows

    def warnings(self) -> list[str]:
        """The plain warnings of the module docstring (at most one about the defaults)."""
        out = []
        ap = AutopilotVehicle(self.vehicle_type, self.vehicle_type_source) \
            if self.vehicle_type_source else None
        bad_type = mismatch(self.aircraft, self.aircraft_vehicle_type, ap)
        if self.real_log:
            said, give = [], []
            if self.aircraft_is_default:
                said.append("the built-in paper UAV (aircraft paper_uav, a fixed wing)")
                others = [a for a in available_aircraft() if a != DEFAULT_AIRCRAFT]
                give.append("aircraft:=NAME (" + (", ".join(others) if others else
                                                  "config/aircraft/NAME.yaml") + " or a path)")
            if self.pack_capacity_source == BUILT_IN:
                said.append(f"the paper's 3S 6.6 Ah pack (capacity {self.pack_capacity_ah:g} "
                            "Ah assumed)")
                give.append("-p pack_capacity_ah:=AH" + (
                    f" (the log's autopilot: {self.log_pack})" if self.log_pack else ""))
            if said:
                out.append(f"this log is run on {' and '.join(said)}: give "
                           f"{' and '.join(give)}")
        if bad_type:
            fits = _aircraft_of_type(self.vehicle_type)
            out.append(bad_type + (f" ({', '.join(fits)})" if fits else ""))
        return out

    # ------------------------------------------------------------------ storage
    def values(self, run_only: bool = False) -> dict[str, str]:
        """Every field as text (metadata with :data:`PREFIX`); ``run_only``: without what
        the log says (the estimator's diagnostic: it does not know the log)."""
        out = {}
        for f in fields(self):
            if f.name == "extra" or (run_only and f.name in LOG_FIELDS):
                continue
            v = getattr(self, f.name)
            out[f.name] = ("true" if v else "false") if isinstance(v, bool) else f"{v}"
        return out

    def custom_data(self) -> dict[str, str]:
        return {PREFIX + k: v for k, v in self.values().items()}

    def add_log(self, custom_data: Mapping[str, str], topics) -> "Assumptions":
        """What the input bag's metadata says of the log (the importer's keys) and whether
        it is a real log (not made by the simulator); returns self."""
        for name in LOG_FIELDS[:3]:
            setattr(self, name, str(custom_data.get(PREFIX + name, "")))
        self.real_log = not is_simulated(custom_data, topics)
        return self

    @classmethod
    def from_values(cls, values: Mapping[str, Any], prefix: str = "") -> "Assumptions | None":
        """From :meth:`values` (or metadata with ``prefix``); None when they hold no run's
        assumptions (no aircraft)."""
        if f"{prefix}aircraft" not in values or f"{prefix}pack_capacity_source" not in values:
            return None
        a = cls()
        for f in fields(cls):
            key = prefix + f.name
            if f.name == "extra" or key not in values:
                continue
            raw, default = str(values[key]), getattr(a, f.name)
            try:
                if isinstance(default, bool):
                    v: Any = raw.strip().lower() in ("true", "1", "yes")
                elif isinstance(default, int):
                    v = int(float(raw))
                elif isinstance(default, float):
                    v = float(raw)
                else:
                    v = raw
            except ValueError:
                continue
            setattr(a, f.name, v)
        return a


def _aircraft_of_type(vehicle_type: str) -> list[str]:
    """The aircraft files in config/aircraft/ of ``vehicle_type`` (for a mismatch's hint)."""
    out = []
    for name in available_aircraft():
        try:
            if load_aircraft(name).vehicle_type == vehicle_type:
                out.append(name)
        except ConfigError:
            continue
    return out


def _built_in_label(battery_file: str) -> str:
    """The source label of a battery-file value: built-in (config/battery.yaml) or not."""
    if not battery_file:
        return BUILT_IN
    try:
        if Path(battery_file).resolve() == (config_dir() / "battery.yaml").resolve():
            return BUILT_IN
    except OSError:
        pass
    return f"battery file {Path(battery_file).name}"


def from_settings(p: Mapping[str, Any], cells_series: int, capacity_ah: float,
                  pack_note: str = "", detects_cells: bool = False) -> Assumptions:
    """The assumptions of a node's validated settings ``p`` (``aircraft``, ``pack_*``,
    ``battery_file``) and the pack it made (``cells_series``, ``capacity_ah``);
    ``detects_cells``: a cell count of 0 is detected from the voltage (the estimator)."""
    af = load_aircraft(str(p.get("aircraft", "") or DEFAULT_AIRCRAFT))
    plate = af.nameplate_values()
    battery_file = str(p.get("battery_file", "") or "") or af.battery_file()
    default = _built_in_label(battery_file)

    def source(key: str, is_set: bool) -> str:
        if is_set:
            return PARAMETER
        return AIRCRAFT_FILE if plate.get(key) else default

    chem = str(p.get("pack_chemistry", "lipo"))
    cells_src = source("cells_series", bool(p.get("pack_cells_series")))
    if cells_src == default and detects_cells:
        cells_src = DETECTED
    return Assumptions(
        af.name, af.is_default, af.vehicle_type, af.calibrated, int(cells_series),
        float(capacity_ah), chem if chem != "lipo" else str(plate.get("chemistry", chem)),
        cells_src,
        source("capacity_ah", bool(p.get("pack_capacity_ah"))),
        source("chemistry", chem != "lipo"), pack_note)


def is_simulated(custom_data: Mapping[str, str], topics) -> bool:
    """A bag the simulator made (its metadata keys, or the simulator's truth topic)."""
    return any(k in custom_data for k in SIM_KEYS) or SIM_TOPIC in topics
