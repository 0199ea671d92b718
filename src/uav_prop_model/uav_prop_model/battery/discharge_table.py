"""The quasi-steady discharge tables of a circuit: its open-circuit voltage, DC resistance and
parasitic current on a fixed SOC grid, built once per circuit from its parameters alone (the
fast path of :func:`uav_prop_model.battery.endurance.endurance_quasi_steady` integrates over
them)."""
from __future__ import annotations

import math
import weakref

import numpy as np

from .circuit import BatteryCircuit

__all__ = ["DischargeTable", "discharge_table", "S_MIN", "S_MAX", "N_NODES"]

S_MIN, S_MAX, N_NODES = 0.0, 1.2, 481   # SOC grid of the tables, step 0.0025

_TABLES: "weakref.WeakKeyDictionary[BatteryCircuit, DischargeTable]" = \
    weakref.WeakKeyDictionary()


class DischargeTable:
    """Parameter-only tables on the SOC grid ``s`` (step ``h``): ``voc`` = V_oc(s) [V]
    (:meth:`~.circuit.BatteryCircuit.ocv_at_soc_v`), ``voc2`` its square, ``rtot4`` = 4 (R_i +
    R_s + R_cp(s)) [ohm], ``ip`` = V_oc/R_p [A]; the valid range [``s_lo``, ``s_hi``] (C_b > 0,
    V_oc finite and > 0) around SOC 0.5, and suffix maxima of the RC time constants
    (``tau_max_from``) and of 4 R_tot / V_oc^2 [1/W] (``load_max_from``) for O(1) checks."""

    def __init__(self, c: BatteryCircuit):
        s = np.linspace(S_MIN, S_MAX, N_NODES)
        cb = c.storage_capacitance_f(s)
        with np.errstate(all="ignore"):
            voc = c.ocv_at_soc_v(s)
        ok = (cb > 0.0) & np.isfinite(voc) & (voc > 0.0)
        # contiguous valid range around the middle of [0, 1]
        k_mid = int(round(0.5 / (S_MAX - S_MIN) * (N_NODES - 1)))
        lo = hi = k_mid
        okl = ok.tolist()
        if okl[k_mid]:
            down, up = okl[k_mid::-1], okl[k_mid:]     # the first invalid node either side
            lo = k_mid - (down.index(False) - 1 if False in down else k_mid)
            hi = k_mid + (up.index(False) - 1 if False in up else N_NODES - 1 - k_mid)
            self.s_lo, self.s_hi = float(s[lo]), float(s[hi])
        else:
            self.s_lo, self.s_hi = math.inf, -math.inf
        voc = np.where(ok, voc, 1.0)
        self.s = s
        self.h = (S_MAX - S_MIN) / (N_NODES - 1)
        self.voc = voc
        self.voc2 = voc * voc
        rcp, ccp = c.polarization_elements_on_grid((S_MIN, S_MAX, N_NODES))   # eqs. 4, 3
        self.rtot4 = 4.0 * (c.r_i_ohm + c.r_s_ohm + rcp)
        self.ip = voc / c.r_p_ohm                 # parasitic current [A]
        tau_cp = rcp * ccp
        # suffix maxima (max over nodes k..end): conservative O(1) checks per power row
        self.tau_max_from = np.maximum.accumulate(
            np.maximum(np.abs(tau_cp), c.tau_s_s)[::-1])[::-1].tolist()
        self.load_max_from = np.maximum.accumulate(
            np.where(ok, self.rtot4 / self.voc2, 0.0)[::-1])[::-1].tolist()  # 4R/V_oc^2 [1/W]

    def index(self, soc: float) -> int:
        """Grid node at or below ``soc``."""
        return min(max(int((soc - S_MIN) / self.h), 0), N_NODES - 2)


def discharge_table(c: BatteryCircuit) -> DischargeTable:
    """The tables of ``c``, built on first use (a circuit's parameters are fixed)."""
    t = _TABLES.get(c)
    if t is None:
        t = _TABLES[c] = DischargeTable(c)
    return t
