"""An aircraft is a file: ``config/aircraft/NAME.yaml`` (issue 23), found, read and checked.

One file per aircraft holds what its owner knows, in sections:

* ``name``, ``description``, ``vehicle_type``: ``fixed_wing`` | ``multirotor`` | ``vtol``;
* ``airframe`` (fixed-wing: mass, span, wing area, drag polar; multirotor: mass, rotor count
  and diameter, figure of merit, drag area), ``propeller``, ``motor``, ``esc``: each either
  inline keys or ``{file: PATH}`` (relative to the aircraft file), read by the model that
  uses it (:mod:`uav_prop_model.propulsion`);
* ``battery``: ``{file: PATH}`` of the characterised circuit the nameplate scales (default
  ``config/battery.yaml``); ``pack``: the nameplate (``cells_series``, ``capacity_ah``,
  ``chemistry``, ``resistance_ohm``; 0 / absent = the battery file's);
* ``power_rel_std``: the stated 1-sigma relative uncertainty of the model's battery power
  (a described aircraft: wide; a calibrated one: the fit's);
* ``propulsion`` (a fixed-wing whose owner knows only an overall figure, instead of
  ``propeller``/``motor``/``esc``): ``efficiency`` (battery power -> thrust power T V) and
  optionally ``solar_power_w`` (power reaching the loads past the battery's current sensor,
  default 0); read by :mod:`uav_prop_model.propulsion.efficiency_chain`;
* ``uncertainty`` (optional): the owner's 1-sigma of a term ``uav_prop calibrate`` may fit
  (its prior), keyed by the term names of :data:`IDENTIFIED_KEYS`;
* ``identified`` (optional, written by ``uav_prop calibrate``): terms fitted on the
  aircraft's own flights (``terms: {NAME: {value, sigma}}``, covariance, term_order,
  residual_rms_w, relative_error, segments, logs, fitted_on). **They apply on load**: each
  term replaces the section key :data:`IDENTIFIED_KEYS` names (``cd0``, ``k_induced``,
  ``cl_min_drag``, ``payload_power_w``, a multirotor's ``figure_of_merit`` and
  ``drag_area_m2`` -> ``airframe``; ``propulsive_efficiency`` ->
  ``propulsion.efficiency``; ``solar_power_w`` -> ``propulsion.solar_power_w``) in
  :meth:`AircraftFile.section`; ``relative_error`` becomes :attr:`power_rel_std`.

This module only finds and reads the file (base layer: no physics); the nodes' pack
parameters (``pack_*``) override its nameplate (:mod:`uav_prop_model.battery.pack_params`).
The ``aircraft`` parameter, declared with the pack's, selects a file by name or path on every
node and command.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import ConfigError, config_dir, read_yaml
from .params import Param

__all__ = ["VEHICLE_TYPES", "DEFAULT_AIRCRAFT", "AIRCRAFT_PARAM", "AircraftFile", "IDENTIFIED_KEYS",
           "aircraft_path", "load_aircraft", "available_aircraft"]

VEHICLE_TYPES = ("fixed_wing", "multirotor", "vtol")
DEFAULT_AIRCRAFT = "paper_uav"
DEFAULT_POWER_REL_STD = 0.25       # a described aircraft's model power, before calibration
PACK_KEYS = ("cells_series", "capacity_ah", "chemistry", "resistance_ohm")
SECTIONS = ("airframe", "multirotor", "propeller", "motor", "esc", "propulsion", "battery",
            "pack", "identified", "vtol")
TOP_KEYS = ("name", "description", "vehicle_type", "power_rel_std", "source",
            "uncertainty") + SECTIONS
# identified term -> (section, key) it replaces on load
IDENTIFIED_KEYS = {"cd0": ("airframe", "cd0"), "k_induced": ("airframe", "k_induced"),
                   "cl_min_drag": ("airframe", "cl_min_drag"),
                   "payload_power_w": ("airframe", "payload_power_w"),
                   "figure_of_merit": ("airframe", "figure_of_merit"),
                   "drag_area_m2": ("airframe", "drag_area_m2"),
                   "propulsive_efficiency": ("propulsion", "efficiency"),
                   "solar_power_w": ("propulsion", "solar_power_w")}

AIRCRAFT_PARAM = Param(DEFAULT_AIRCRAFT, "aircraft file: a NAME in config/aircraft/ (e.g. "
                       "paper_uav, generic_quad) or a PATH to a .yaml; its vehicle type, "
                       "airframe, propeller, motor, ESC and pack nameplate (the pack_* "
                       "parameters override the nameplate)")


def aircraft_dir() -> Path:
    return config_dir() / "aircraft"


def available_aircraft() -> list[str]:
    """Names of the aircraft files in config/aircraft/."""
    try:
        return sorted(p.stem for p in aircraft_dir().glob("*.yaml"))
    except ConfigError:
        return []


def aircraft_path(name_or_path: str = "") -> Path:
    """The file of ``name_or_path``: a path to a file as given, else config/aircraft/NAME.yaml;
    ConfigError naming the ones there are when it does not exist."""
    name = str(name_or_path or DEFAULT_AIRCRAFT)
    p = Path(os.path.expanduser(name))
    if p.suffix in (".yaml", ".yml") or os.sep in name or p.is_file():
        if not p.is_file():
            raise ConfigError(f"aircraft file {p} does not exist")
        return p
    candidate = aircraft_dir() / f"{name}.yaml"
    if not candidate.is_file():
        raise ConfigError(f"unknown aircraft {name!r}: no {candidate}; available: "
                          f"{', '.join(available_aircraft()) or 'none'} (or give a path)")
    return candidate


@dataclass(frozen=True)
class AircraftFile:
    """One aircraft file, read and checked (module docstring)."""

    name: str
    path: Path
    vehicle_type: str
    data: dict[str, Any] = field(repr=False)
    is_default: bool = False

    @property
    def description(self) -> str:
        return str(self.data.get("description", ""))

    @property
    def power_rel_std(self) -> float:
        """Stated 1-sigma relative uncertainty of the model's battery power."""
        ident = self.data.get("identified") or {}
        if "relative_error" in ident:
            return float(ident["relative_error"])
        return float(self.data.get("power_rel_std", DEFAULT_POWER_REL_STD))

    @property
    def calibrated(self) -> bool:
        return bool(self.data.get("identified"))

    def has(self, section: str) -> bool:
        return section in self.data

    def identified_values(self, section: str) -> dict[str, float]:
        """The identified terms that replace keys of ``section`` ({section key: value})."""
        terms = (self.data.get("identified") or {}).get("terms") or {}
        out = {}
        for term, t in terms.items():
            if term not in IDENTIFIED_KEYS:
                raise ConfigError(f"{self.path}: identified term {term!r} unknown; known: "
                                  f"{', '.join(IDENTIFIED_KEYS)}")
            sec, key = IDENTIFIED_KEYS[term]
            if sec == section:
                out[key] = float(t["value"] if isinstance(t, dict) else t)
        return out

    def section(self, name: str, identified: bool = True) -> dict[str, Any]:
        """The section's keys: inline, or read from its ``file:`` (relative to this file),
        inline keys beside ``file`` overriding the file's; then (``identified``) the
        identified terms of the section (:data:`IDENTIFIED_KEYS`) over both."""
        raw = self.data.get(name)
        if raw is None:
            return dict(self.identified_values(name)) if identified else {}
        if not isinstance(raw, dict):
            raise ConfigError(f"{self.path}: section {name!r} must be a mapping, got {raw!r}")
        out = dict(raw)
        ref = out.pop("file", None)
        if ref is not None:
            out = {**read_yaml(self.section_file(name)), **out}
        return {**out, **self.identified_values(name)} if identified else out

    def section_file(self, name: str) -> Path | None:
        """The file a section refers to (``file:``), resolved; None when inline."""
        raw = self.data.get(name)
        if not isinstance(raw, dict) or "file" not in raw:
            return None
        p = Path(os.path.expanduser(str(raw["file"])))
        return p if p.is_absolute() else (self.path.parent / p).resolve()

    def battery_file(self) -> str:
        """The characterised pack's circuit file ('' = config/battery.yaml)."""
        p = self.section_file("battery")
        return str(p) if p is not None else ""

    def nameplate_values(self) -> dict[str, Any]:
        """The pack section's nameplate keys (absent = the battery file's)."""
        pack = self.section("pack")
        bad = sorted(set(pack) - set(PACK_KEYS))
        if bad:
            raise ConfigError(f"{self.path}: unknown pack key(s) {bad}; allowed: "
                              f"{', '.join(PACK_KEYS)}")
        return pack

    def summary(self) -> str:
        """One line for the outputs that say what they assumed."""
        what = "built-in default, " if self.is_default else ""
        cal = "calibrated" if self.calibrated else "described, not calibrated"
        return (f"aircraft {self.name} ({what}{self.vehicle_type}, {cal}, model power "
                f"+/-{100 * self.power_rel_std:.0f} %; {self.path})")


_LOADED: dict[tuple, AircraftFile] = {}     # (path, mtime, size) -> the file, read once


def load_aircraft(name_or_path: str = "") -> AircraftFile:
    """Find, read and check an aircraft file (ConfigError with the file and key). A file is
    read once while it is unchanged (the nodes ask for it from several parts and, before the
    cell count is known, for every battery sample); treat the result as read-only."""
    path = aircraft_path(name_or_path)
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _LOADED:
        _LOADED[key] = _read_aircraft(path)
    return _LOADED[key]


def _read_aircraft(path: Path) -> AircraftFile:
    data = read_yaml(path)
    bad = sorted(set(data) - set(TOP_KEYS))
    if bad:
        raise ConfigError(f"{path}: unknown key(s) {bad}; allowed: {', '.join(TOP_KEYS)}")
    vt = data.get("vehicle_type")
    if vt not in VEHICLE_TYPES:
        raise ConfigError(f"{path}: vehicle_type {vt!r} must be one of "
                          f"{', '.join(VEHICLE_TYPES)}")
    rel = data.get("power_rel_std", DEFAULT_POWER_REL_STD)
    if not isinstance(rel, (int, float)) or not 0.0 < float(rel) <= 5.0:
        raise ConfigError(f"{path}: power_rel_std {rel!r} must be a number in (0, 5]")
    name = str(data.get("name") or path.stem)
    default = path.resolve() == (aircraft_dir() / f"{DEFAULT_AIRCRAFT}.yaml").resolve()
    af = AircraftFile(name, path, vt, data, default)
    af.nameplate_values()
    return af
