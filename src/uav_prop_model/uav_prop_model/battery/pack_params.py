"""The pack's nameplate parameters, declared alike by every node that models the battery.

``pack_cells_series``, ``pack_capacity_ah``, ``pack_chemistry`` and ``pack_resistance_ohm``
(see :mod:`.pack`): one declaration here, used by the estimator, propulsion and battery
simulator nodes, so that one ``-p`` / YAML value configures the same pack in all.
"""
from __future__ import annotations

from pathlib import Path

from .chemistry import CHEMISTRIES, BatteryParams
from ..config import config_dir
from .pack import PackNameplate, pack_params
from ..params import Param, Settings

PACK_PARAMS: dict[str, Param] = {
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
    """The nameplate of a node's validated settings ``p``."""
    return PackNameplate(int(p.pack_cells_series), float(p.pack_capacity_ah),
                         str(p.pack_chemistry), float(p.pack_resistance_ohm))


def base_params(battery_file: str) -> BatteryParams:
    """The characterised pack the nameplate scales: ``battery_file`` or config/battery.yaml."""
    path = Path(battery_file) if battery_file else config_dir() / "battery.yaml"
    return BatteryParams.from_yaml(path)


def node_pack(p: Settings, battery_file: str = "",
              cells_series: int | None = None) -> BatteryParams:
    """The pack of a node: the battery file scaled to the nameplate of ``p``."""
    return pack_params(base_params(battery_file), nameplate(p), cells_series)
