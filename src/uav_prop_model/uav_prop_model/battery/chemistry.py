"""The parameters of the equivalent circuit (Gong & Verstraete 2015, Table 2) and the cell
chemistries: the numbers, where the circuit's equations are :mod:`.circuit`.

:class:`BatteryParams` holds one characterised pack (``config/battery.yaml``, checked against
:data:`BATTERY_PARAMS`), with the pack scalings the paper used (:meth:`BatteryParams.scaled`)
and ageing (:meth:`BatteryParams.aged`). :data:`CHEMISTRY_TABLE` holds each chemistry's
open-circuit-voltage curve: a chemistry other than the characterised pack's own refits the
storage-capacitor polynomial C_b(SOC) (eq. 2) to its curve (:func:`storage_polynomial_for_ocv`)
and keeps the circuit's equations as they are. A new chemistry is one entry there.

Paper ambiguities and how they are resolved
-------------------------------------------
1. **SOC vs (1-SOC) in the exponentials.** ProgPy writes ``Rcp1*exp(Rcp2*(1-SOC))`` with
   Rcp2 > 0. Table 2 has Rcp2 = -15.81 < 0, so with SOC as printed in eq. (4) the
   resistance ``0.011*exp(-15.81*SOC)`` rises toward empty (0.011 ohm at SOC 0, 4.7e-4 ohm
   at 0.2, 1.5e-9 ohm at 1) -- the same physically expected shape as ProgPy's form. With
   (1-SOC) it would instead fall toward empty. The OCV polynomial (2) is verified to use
   SOC directly (below). We therefore use SOC everywhere, as printed.

2. **Rcp0 = 3.298e4 ohm is a misprint for 3.298e-4 ohm** (a lost minus sign in the
   exponent). Checked candidates, for the 3S 6600 mAh pack at the paper's ~7 A mean load
   (0.8*C_max = 21 120 C drawn in a ~50 min mission gives 7.0 A):

   * printed 3.298e4 ohm: tau_cp = R_cp*C_cp ~ 3.3e4 * 1e4 = 3.5e8 s (11 years): the Ccp
     branch never relaxes and integrates the discharge: simulated V_cp = 2.52 V at SOC 0.22,
     V_t = 8.49 V (7 A) / 8.53 V (5 A).
   * Rcp0/Rcp1 swapped (0.011 + 3.298e4*exp(-15.81*SOC)): R_cp = 0.016 ohm at SOC 1 but
     12 ohm at 0.5 and 1.0 kohm at 0.22, so again Ccp integrates from SOC ~0.8 on;
     simulated V_cp = 2.1 V at SOC 0.22, V_t = 8.91 V (7 A) / 9.02 V (5 A).
   * 3.298e-4 ohm (adopted): R_cp = 3.3e-4 ohm (SOC 1) ... 8.0e-4 ohm (SOC 0.2),
     tau_cp = 3.5 s ... 6.4 s; total DC resistance R_i + R_s + R_cp ~ 0.0176-0.018 ohm.
     At SOC 0.22 (OCV 11.135 V) the simulated terminal voltage is 11.046 V (5 A) /
     11.010 V (7 A), matching the paper's reported "final SOC 22 % at 11.05 V" of the
     dynamic mission; the other two candidates miss it by 2-2.5 V, which is also
     incompatible with the Fig. 22 voltage RMSE of 0.059 V. The "considerable time
     delays" at load changes and the voltage that "does not settle" come from the Rs||Cs
     pair (tau_s = 0.0077*3315 = 25.5 s), the few-second Rcp||Ccp pair and the OCV
     drifting with SOC.
   (``python -m uav_prop_model.battery.chemistry`` prints these candidate numbers.)

3. **OCV check** (Vb = q_b/C_b with q_b = SOC*C_max since q_max = C_max):
   SOC 1.0 -> 26400/2094.0 = 12.607 V, SOC 0.5 -> 13200/1149.2 = 11.486 V,
   SOC 0.2 -> 5280/476.3 = 11.086 V: a normal 3S LiPo curve (4.20/3.83/3.70 V per cell).

4. Table 2 gives q_max = C_max = 2.64e4 C (= 7.33 Ah), not 6.6 Ah x 3600 = 23 760 C; it
   is kept as printed (the fitted usable charge); ``capacity_ah`` = 6.6 is the nameplate
   used only as the reference for :meth:`BatteryParams.scaled`.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..config import ConfigError, config_dir
from ..params import Param, REQUIRED, load_params
from .circuit import BatteryCircuit

__all__ = ["BatteryParams", "BATTERY_PARAMS", "Chemistry", "CHEMISTRY_TABLE", "CHEMISTRIES",
           "LIION_OCV_PER_CELL", "storage_polynomial_for_ocv"]


# Parameter table of battery.yaml (section ``battery``): unit, allowed range, meaning.
BATTERY_PARAMS: dict[str, Param] = {
    "cells_series": Param(REQUIRED, "number of cells in series of the parameterised pack",
                          "-", 1, 24),
    "capacity_ah": Param(REQUIRED, "nameplate capacity of the parameterised pack",
                         "Ah", 0.05, 200.0),
    "r_s_ohm": Param(REQUIRED, "Rs, resistance of the Rs||Cs pair", "ohm", 1e-6, 10.0),
    "c_s_f": Param(REQUIRED, "Cs, capacitance of the Rs||Cs pair", "F", 1e-3, 1e7),
    "r_p_ohm": Param(REQUIRED, "Rp, parasitic (self-discharge) resistance", "ohm", 1.0, 1e12),
    "c_cp0_f": Param(REQUIRED, "Ccp0, constant term of Ccp(SOC), eq. 3", "F", 1e-3, 1e8),
    "c_cp1_f": Param(REQUIRED, "Ccp1, exponential amplitude of Ccp(SOC), eq. 3", "F", -1e8, 1e8),
    "c_cp2": Param(REQUIRED, "Ccp2, exponent rate of Ccp(SOC), eq. 3", "-", -100.0, 100.0),
    "q_max_c": Param(REQUIRED, "qmax, charge on Cb when full (SOC 1), eq. 5", "C", 1.0, 1e8),
    "c_max_c": Param(REQUIRED, "Cmax, usable charge capacity, eq. 5", "C", 1.0, 1e8),
    "r_i_ohm": Param(REQUIRED, "Ri, internal series resistance", "ohm", 0.0, 10.0),
    "r_cp0_ohm": Param(REQUIRED, "Rcp0, constant term of Rcp(SOC), eq. 4", "ohm", 0.0, 10.0),
    "r_cp1_ohm": Param(REQUIRED, "Rcp1, exponential amplitude of Rcp(SOC), eq. 4",
                       "ohm", 0.0, 1e3),
    "r_cp2": Param(REQUIRED, "Rcp2, exponent rate of Rcp(SOC), eq. 4", "-", -100.0, 100.0),
    "c_b0_f": Param(REQUIRED, "CCb0, constant term of Cb(SOC), eq. 2 (>0: OCV(0)=0)",
                    "F", 1e-3, 1e8),
    "c_b1_f": Param(REQUIRED, "Ccb1, linear term of Cb(SOC), eq. 2", "F", -1e8, 1e8),
    "c_b2_f": Param(REQUIRED, "CCb2, quadratic term of Cb(SOC), eq. 2", "F", -1e8, 1e8),
    "c_b3_f": Param(REQUIRED, "CCb3, cubic term of Cb(SOC), eq. 2", "F", -1e8, 1e8),
    "v_cutoff_per_cell_v": Param(3.0, "terminal cut-off voltage per cell", "V", 2.0, 4.0),
}


@dataclass(frozen=True)
class BatteryParams:
    """Equivalent-circuit parameters of one pack (SI units; defaults = Table 2, corrected).

    Resistances in ohm, capacitances in farad, charges in coulomb; ``c_cp2`` and ``r_cp2``
    are dimensionless exponent rates per unit SOC.
    """

    r_s_ohm: float = 0.0077
    c_s_f: float = 3.315e3
    r_p_ohm: float = 8.652e5
    c_cp0_f: float = 1.668e4
    c_cp1_f: float = -9.334e3
    c_cp2: float = -0.418
    q_max_c: float = 2.64e4
    c_max_c: float = 2.64e4
    r_i_ohm: float = 0.0095
    r_cp0_ohm: float = 3.298e-4  # printed 3.298e4; see module docstring
    r_cp1_ohm: float = 0.0110
    r_cp2: float = -15.81
    c_b0_f: float = 30.01
    c_b1_f: float = 2.18e3
    c_b2_f: float = 349.8
    c_b3_f: float = -465.8
    v_cutoff_per_cell_v: float = 3.0
    cells_series: int = 3
    capacity_ah: float = 6.6

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "BatteryParams":
        """Load the ``battery:`` section of a YAML file (default ``config_dir()/battery.yaml``).

        Raises :class:`ConfigError` naming the file, the key and its allowed range.
        """
        path = Path(path) if path is not None else config_dir() / "battery.yaml"
        vals = load_params(path, BATTERY_PARAMS, section="battery")
        cells = vals["cells_series"]
        if cells != int(cells):
            raise ConfigError(f"{path} [battery]: key 'cells_series' = {cells!r} must be an "
                              f"integer in {BATTERY_PARAMS['cells_series'].range_text()}")
        vals["cells_series"] = int(cells)
        p = cls(**vals)
        p.check_physical(str(path))
        return p

    def check_physical(self, source: str) -> None:
        """Cb(SOC) > 0 and the OCV curve monotone on [0, 1] (needed for SOC inversion)."""
        c = BatteryCircuit(self)
        socs = np.linspace(0.0, 1.0, 201)
        cb = [c.storage_capacitance_f(s) for s in socs]
        if min(cb) <= 0.0:
            raise ConfigError(f"{source} [battery]: Cb(SOC) from c_b0_f..c_b3_f is not positive "
                              f"on SOC [0, 1] (min {min(cb):g} F)")
        v = [c.ocv_at_soc_v(s) for s in socs]
        if any(b <= a for a, b in zip(v, v[1:])):
            raise ConfigError(f"{source} [battery]: open-circuit voltage qb/Cb is not strictly "
                              f"increasing in SOC on [0, 1]; check c_b0_f..c_b3_f")

    def scaled(self, cells_series: int, capacity_ah: float) -> "BatteryParams":
        """Same chemistry, other pack: linear scaling as the paper did (2200 -> 6600 mAh).

        With k = capacity_ah/self.capacity_ah and m = cells_series/self.cells_series:
        charges x k; capacitances x k/m (same charge, m-times the voltage); resistances
        x m/k; exponent rates and the per-cell cut-off unchanged. Hence OCV(SOC) x m and
        dSOC/dt at a given current x 1/k.
        """
        if cells_series < 1 or capacity_ah <= 0.0:
            raise ValueError("cells_series must be >= 1 and capacity_ah > 0")
        k = capacity_ah / self.capacity_ah
        m = cells_series / self.cells_series
        cf, rf = k / m, m / k
        return replace(
            self,
            r_s_ohm=self.r_s_ohm * rf, c_s_f=self.c_s_f * cf, r_p_ohm=self.r_p_ohm * rf,
            c_cp0_f=self.c_cp0_f * cf, c_cp1_f=self.c_cp1_f * cf,
            q_max_c=self.q_max_c * k, c_max_c=self.c_max_c * k,
            r_i_ohm=self.r_i_ohm * rf, r_cp0_ohm=self.r_cp0_ohm * rf,
            r_cp1_ohm=self.r_cp1_ohm * rf,
            c_b0_f=self.c_b0_f * cf, c_b1_f=self.c_b1_f * cf, c_b2_f=self.c_b2_f * cf,
            c_b3_f=self.c_b3_f * cf,
            cells_series=int(cells_series), capacity_ah=float(capacity_ah))

    def aged(self, capacity_scale: float = 1.0, resistance_scale: float = 1.0,
             slow_pair_scale: float | None = None) -> "BatteryParams":
        """The same pack aged: capacity fade k_c = ``capacity_scale``, resistance growth
        k_r = ``resistance_scale``.

        The charges (q_max, C_max) and the Cb(SOC) polynomial (c_b0..c_b3) x k_c, so OCV(SOC)
        is unchanged and the pack holds k_c times the charge; Ri, Rcp0, Rcp1 x k_r (C_cp, R_p,
        the exponent rates and ``capacity_ah`` unchanged); R_s x k_s (``slow_pair_scale``,
        k_r when None) with C_s unchanged, so the slow time constant R_s C_s grows with it.
        The bench's aged truths scale both with k_r; the adaptive filter estimates k_s apart
        (:mod:`uav_prop_model.filters.adaptive`).
        """
        kc, kr = capacity_scale, resistance_scale
        ks = kr if slow_pair_scale is None else slow_pair_scale
        return replace(self, q_max_c=self.q_max_c * kc, c_max_c=self.c_max_c * kc,
                       c_b0_f=self.c_b0_f * kc, c_b1_f=self.c_b1_f * kc,
                       c_b2_f=self.c_b2_f * kc, c_b3_f=self.c_b3_f * kc,
                       r_i_ohm=self.r_i_ohm * kr, r_s_ohm=self.r_s_ohm * ks,
                       r_cp0_ohm=self.r_cp0_ohm * kr, r_cp1_ohm=self.r_cp1_ohm * kr)

    def as_dict(self) -> dict[str, float]:
        """Parameter dictionary (ProgPy style ``parameters``)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


# ---- cell chemistries ---------------------------------------------------------------------
# Generic NMC Li-ion open-circuit voltage per cell [V] at SOC 0, 0.1, ..., 1 (4.20 V full,
# 3.0 V empty: a representative curve, not one measured pack).
LIION_OCV_PER_CELL = (3.00, 3.45, 3.55, 3.62, 3.68, 3.74, 3.82, 3.91, 4.00, 4.09, 4.20)


@dataclass(frozen=True)
class Chemistry:
    """A cell chemistry: ``full_v_per_cell`` [V], the highest full-charge rest voltage per
    cell (the cell count of a rest voltage is the smallest that puts it at or below this);
    ``ocv_per_cell`` [V] at SOC 0, 1/(n-1), ..., 1, or None for the characterised pack's own
    OCV curve (the paper's LiPo)."""

    full_v_per_cell: float
    ocv_per_cell: tuple[float, ...] | None = None


CHEMISTRY_TABLE: dict[str, Chemistry] = {
    "lipo": Chemistry(4.35),                        # the paper's LiPo curve, 4.20 V/cell full
    "liion": Chemistry(4.25, LIION_OCV_PER_CELL),   # generic NMC Li-ion
}
CHEMISTRIES = tuple(CHEMISTRY_TABLE)


def storage_polynomial_for_ocv(p: BatteryParams, ocv_per_cell) -> dict[str, float]:
    """C_b polynomial (eq. 2) of ``p``'s pack with the OCV curve ``ocv_per_cell`` [V]:
    C_b(s) = q_b(s) / OCV(s), least squares on SOC 0.02..1 (q_b of s by eq. 5,
    :meth:`.circuit.BatteryCircuit.charge_at_soc`)."""
    socs = np.linspace(0.02, 1.0, 50)
    ocv = np.interp(socs, np.linspace(0.0, 1.0, len(ocv_per_cell)),
                    ocv_per_cell) * p.cells_series
    qb = BatteryCircuit(p).charge_at_soc(socs)
    cb = qb / ocv
    a = np.vander(socs, 4, increasing=True)
    coef = np.linalg.lstsq(a, cb, rcond=None)[0]
    return {"c_b0_f": float(coef[0]), "c_b1_f": float(coef[1]), "c_b2_f": float(coef[2]),
            "c_b3_f": float(coef[3])}


def _candidates_report() -> None:  # pragma: no cover - documentation helper
    """Print the numbers behind the Rcp0 decision
    (``python -m uav_prop_model.battery.chemistry``)."""
    base = BatteryParams()
    cands = {
        "adopted Rcp0=3.298e-4": base,
        "printed Rcp0=3.298e4": replace(base, r_cp0_ohm=3.298e4),
        "swapped Rcp0<->Rcp1": replace(base, r_cp0_ohm=0.0110, r_cp1_ohm=3.298e4),
    }
    c = BatteryCircuit(base)
    print("OCV at SOC 1.0/0.5/0.2: " + " / ".join(
        f"{c.open_circuit_voltage_v(c.initial_state(s)):.3f} V" for s in (1.0, 0.5, 0.2)))
    for name, p in cands.items():
        bc = BatteryCircuit(p)
        for label, i_a in (("7 A", 7.0), ("5 A", 5.0)):
            x = bc.initial_state(1.0)
            while bc.soc(x) > 0.22:
                x = bc.step(x, i_a, 1.0)
            print(f"{name:24s} {label}: V_t at SOC 0.22 = {bc.terminal_voltage_v(x, i_a):.3f} V "
                  f"(V_cp {bc.branch_voltages_v(x)[0]:.3f} V)")


if __name__ == "__main__":  # pragma: no cover
    _candidates_report()
