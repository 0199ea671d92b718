"""A battery pack from its nameplate: cells in series, capacity, chemistry, resistance.

A user of a real aircraft knows the nameplate (``6S 4500 mAh LiPo``), not the 19 circuit
elements of Table 2. :func:`pack_params` makes the circuit of such a pack from the paper's
characterised pack (``config/battery.yaml``), the way the paper itself scaled its 2200 mAh cell
data to the 6600 mAh pack (:meth:`BatteryParams.scaled`):

* ``cells_series`` and ``capacity_ah``: the paper's pack scaled to them (OCV x cells, charges
  x capacity, resistances x cells / capacity), and its usable capacity C_max set to the
  nameplate's: q_max, C_max and the storage capacitance C_b(SOC) x nameplate / C_max (as a
  capacity fade, :meth:`BatteryParams.aged`: OCV(SOC) unchanged). The characterised pack of
  Table 2 held C_max = 2.64e4 C = 7.33 Ah for its 6600 mAh nameplate, 11 % more (a new pack
  measured to its cut-off); that surplus is one pack's, not a property of every pack of that
  nameplate (ageing takes it away), and scaled along it a 4500 mAh nameplate read as 5.0 Ah.
  The nameplate is the capacity the user knows, the one the autopilot's coulomb count uses
  (PX4 ``BAT1_CAPACITY``) and the one ``make realdata`` counts SOC against; the adaptive
  filter's capacity scale learns the rest in flight. Another model's pack agrees: ProgPy's
  characterised 2.2 Ah cell has CMax 7777 C = 2.16 Ah. Without a nameplate capacity
  (``capacity_ah`` 0) the battery file's pack is used as characterised;
* ``chemistry``: one of :data:`~.chemistry.CHEMISTRY_TABLE`: ``lipo`` keeps the paper's LiPo
  OCV curve (4.20 V/cell full); ``liion`` fits the storage-capacitor polynomial C_b(SOC)
  (eq. 2) to a generic NMC Li-ion OCV curve (:data:`~.chemistry.LIION_OCV_PER_CELL`),
  keeping the circuit's equations as they are;
* ``resistance_ohm`` (optional, > 0): all resistances (R_i, R_s, R_cp) scaled together so that
  the pack's DC resistance R_i + R_s + R_cp(SOC 0.5) equals it. Without it, the estimator learns
  the resistance in flight (resistance scale state of the adaptive EKF).

:func:`detect_cells` reads the cell count off a rest voltage (``pack_cells_series: 0``), and
:func:`cells_mismatch` says when a voltage stream does not fit the configured count.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .circuit import BatteryCircuit
from .chemistry import CHEMISTRIES, CHEMISTRY_TABLE, BatteryParams, storage_polynomial_for_ocv

__all__ = ["PackNameplate", "PackError", "pack_params", "detect_cells", "cells_mismatch",
           "REST_V_PER_CELL"]

# Plausible rest voltage per cell [V] (LiPo up to 4.45 V: high-voltage LiPo; below 2.5 V a
# cell is damaged or the reading is wrong).
REST_V_PER_CELL = (2.5, 4.45)


class PackError(ValueError):
    """A pack that cannot be configured from the nameplate or a voltage that does not fit."""


@dataclass(frozen=True)
class PackNameplate:
    """What is printed on the pack. 0 = take the value of the battery file (or detect cells)."""

    cells_series: int = 0          # [-] 0 = detect from the first rest voltage
    capacity_ah: float = 0.0       # [Ah] 0 = the battery file's
    chemistry: str = "lipo"        # lipo | liion
    resistance_ohm: float = 0.0    # [ohm] DC resistance of the pack; 0 = scaled paper pack


def pack_params(base: BatteryParams, nameplate: PackNameplate,
                cells_series: int | None = None) -> BatteryParams:
    """Circuit parameters of the nameplate's pack (module docstring). ``cells_series``
    overrides a detected count when the nameplate says 0."""
    cells = cells_series if cells_series else nameplate.cells_series or base.cells_series
    cap = nameplate.capacity_ah or base.capacity_ah
    if nameplate.chemistry not in CHEMISTRIES:
        raise PackError(f"pack_chemistry {nameplate.chemistry!r} is not one of {CHEMISTRIES}")
    p = base if (cells == base.cells_series and cap == base.capacity_ah) else \
        base.scaled(int(cells), float(cap))
    if nameplate.capacity_ah > 0.0:          # usable capacity = the nameplate's
        p = p.aged(capacity_scale=nameplate.capacity_ah * 3600.0 / p.c_max_c)
    ocv = CHEMISTRY_TABLE[nameplate.chemistry].ocv_per_cell
    if ocv is not None:
        p = replace(p, **storage_polynomial_for_ocv(p, ocv))
        p.check_physical(f"{nameplate.chemistry} OCV fit for {cells}S")
    if nameplate.resistance_ohm > 0.0:
        k = nameplate.resistance_ohm / BatteryCircuit(p).dc_resistance_ohm()
        p = replace(p, r_i_ohm=p.r_i_ohm * k, r_s_ohm=p.r_s_ohm * k,
                    r_cp0_ohm=p.r_cp0_ohm * k, r_cp1_ohm=p.r_cp1_ohm * k)
    return p


def _fitting_counts(voltage_v: float) -> list[int]:
    lo, hi = REST_V_PER_CELL
    return [n for n in range(1, 25) if lo <= voltage_v / n <= hi]


def detect_cells(rest_voltage_v: float, chemistry: str = "lipo") -> int:
    """Cell count of a pack at rest: the smallest count that puts the voltage at or below the
    chemistry's full-charge voltage per cell; PackError (naming the voltage and the counts it
    could be) if that count leaves it outside REST_V_PER_CELL."""
    v = float(rest_voltage_v)
    lo, hi = REST_V_PER_CELL
    if not (math.isfinite(v) and v > 0.0):
        raise PackError(f"cannot detect the cell count from a voltage of {v} V")
    full = CHEMISTRY_TABLE.get(chemistry, CHEMISTRY_TABLE["lipo"]).full_v_per_cell
    n = max(1, math.ceil(v / full - 1e-9))
    fits = _fitting_counts(v)
    if not (lo <= v / n <= hi) or n > 24:
        raise PackError(f"rest voltage {v:.2f} V fits no cell count of {lo}-{hi} V/cell"
                        + (f" (it could be {', '.join(f'{k}S' for k in fits)})" if fits else "")
                        + ": set pack_cells_series")
    return n


def cells_mismatch(voltage_v: float, cells_series: int) -> str:
    """'' if the voltage fits ``cells_series`` at 2.5-4.45 V/cell, else the reason, naming the
    voltage, the per-cell voltage and the counts it would fit."""
    lo, hi = REST_V_PER_CELL
    per = voltage_v / cells_series
    if lo <= per <= hi:
        return ""
    fits = _fitting_counts(voltage_v)
    return (f"pack misconfigured: {voltage_v:.2f} V is {per:.2f} V/cell for the configured "
            f"{cells_series}S (plausible {lo}-{hi} V/cell); it fits "
            + (", ".join(f"{k}S" for k in fits) if fits else "no cell count")
            + " -- check pack_cells_series")
