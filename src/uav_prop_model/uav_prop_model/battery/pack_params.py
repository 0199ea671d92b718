"""The pack's nameplate parameters, declared alike by every node that models the battery.

``aircraft`` (:mod:`uav_prop_model.aircraft_file`: its ``pack`` nameplate and ``battery``
file) and ``pack_cells_series``, ``pack_capacity_ah``, ``pack_chemistry`` and
``pack_resistance_ohm`` (see :mod:`.pack`), which override the aircraft file's nameplate: one
declaration here, used by the estimator, propulsion and battery simulator nodes, so that one
``-p`` / YAML value configures the same pack in all.
"""
from __future__ import annotations

from pathlib import Path

from ..aircraft_file import AIRCRAFT_PARAM, load_aircraft
from .chemistry import CHEMISTRIES, BatteryParams
from ..config import config_dir
from .pack import PackNameplate, pack_params
from ..params import Param, Settings

PACK_PARAMS: dict[str, Param] = {
    "aircraft": AIRCRAFT_PARAM,
    "pack_cells_series": Param(0, "cells in series of the pack; 0 = detect from the first rest "
                               "voltage (2.5-4.45 V/cell) in the estimator, the battery file's "
                               "count elsewhere", "-", 0, 24),
    "pack_capacity_ah": Param(0.0, "nameplate capacity of the pack; 0 = the battery file's",
                              "Ah", 0.0, 1000.0),
    "pack_chemistry": Param("lipo", "cell chemistry: its open-circuit-voltage curve",
                            choices=CHEMISTRIES),
    "pack_resistance_ohm": Param(0.0, "DC resistance of the pack if known (all circuit "
                                 "resistances scaled to it); 0 = the paper's pack scaled to the "
                                 "nameplate, the estimator learns it in flight", "ohm", 0.0, 10.0),
}


def nameplate(p: Settings) -> PackNameplate:
    """The nameplate of a node's validated settings ``p``: the aircraft file's ``pack``,
    each ``pack_*`` parameter that is set (non-zero; a chemistry other than the default)
    overriding it."""
    file = load_aircraft(p.aircraft).nameplate_values() if "aircraft" in p else {}
    default_chem = PACK_PARAMS["pack_chemistry"].default
    return PackNameplate(
        int(p.pack_cells_series or file.get("cells_series", 0)),
        float(p.pack_capacity_ah or file.get("capacity_ah", 0.0)),
        str(p.pack_chemistry if p.pack_chemistry != default_chem
            else file.get("chemistry", default_chem)),
        float(p.pack_resistance_ohm or file.get("resistance_ohm", 0.0)))


def aircraft_battery_file(p: Settings, battery_file: str = "") -> str:
    """The characterised pack's file: ``battery_file`` if given, else the aircraft file's
    ``battery`` section ('' = config/battery.yaml)."""
    if battery_file or "aircraft" not in p:
        return battery_file
    return load_aircraft(p.aircraft).battery_file()


def base_params(battery_file: str) -> BatteryParams:
    """The characterised pack the nameplate scales: ``battery_file`` or config/battery.yaml."""
    path = Path(battery_file) if battery_file else config_dir() / "battery.yaml"
    return BatteryParams.from_yaml(path)


def node_pack(p: Settings, battery_file: str = "",
              cells_series: int | None = None) -> BatteryParams:
    """The pack of a node: the battery file (else the aircraft's) scaled to the nameplate
    of ``p``."""
    return pack_params(base_params(aircraft_battery_file(p, battery_file)), nameplate(p),
                       cells_series)
