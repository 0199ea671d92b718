"""Equivalent-circuit LiPo battery model (Gong & Verstraete 2015, Fig. 1, eqs. 2-5, Table 2).

Circuit (same topology as NASA ProgPy's ``BatteryCircuit``, written independently)::

          +---[Ri]---o  terminal (+), V_t
          |
     node P (voltage V_p) ----------+
          |                         |
     [Rcp || Ccp]  (V_cp)          [Rp]   parasitic (self-discharge) path
          |                         |
     [Rs  || Cs ]  (V_cs)           |
          |                         |
        [Cb]  (V_b = q_b / C_b)     |
          |                         |
          +-------------------------+----o  terminal (-)

The storage capacitor Cb, the two RC pairs and the parasitic resistor Rp form a loop; the
internal series resistance Ri sits between node P and the + terminal.

States (coulombs): ``qb_c`` charge on Cb, ``qcp_c`` charge on Ccp, ``qcs_c`` charge on Cs.
Input: battery current ``I`` [A], **positive while discharging**.

Constitutive relations (SOC-dependent elements, eqs. 2-5)::

    SOC   = 1 - (q_max - q_b) / C_max                                   (5)
    C_b   = Cb0 + Cb1*SOC + Cb2*SOC^2 + Cb3*SOC^3                        (2)   [F]
    C_cp  = Ccp0 + Ccp1*exp(Ccp2*SOC)                                    (3)   [F]
    R_cp  = Rcp0 + Rcp1*exp(Rcp2*SOC)                                    (4)   [ohm]
    V_b = q_b/C_b,  V_cp = q_cp/C_cp,  V_cs = q_cs/C_s
    V_p = V_b - V_cp - V_cs            (voltage of node P)
    i_p = V_p / R_p                     (parasitic current)
    i_b = I + i_p                       (current through Cb and both RC pairs)
    V_t = V_p - I*R_i                   (terminal voltage)

Dynamics::

    dq_b/dt  = -i_b
    dq_cp/dt =  i_b - q_cp/(R_cp*C_cp)
    dq_cs/dt =  i_b - q_cs/(R_s*C_s)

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
   (``python -m uav_prop_model.battery.circuit`` prints these candidate numbers.)

3. **OCV check** (Vb = q_b/C_b with q_b = SOC*C_max since q_max = C_max):
   SOC 1.0 -> 26400/2094.0 = 12.607 V, SOC 0.5 -> 13200/1149.2 = 11.486 V,
   SOC 0.2 -> 5280/476.3 = 11.086 V: a normal 3S LiPo curve (4.20/3.83/3.70 V per cell).

4. Table 2 gives q_max = C_max = 2.64e4 C (= 7.33 Ah), not 6.6 Ah x 3600 = 23 760 C; it
   is kept as printed (the fitted usable charge); ``capacity_ah`` = 6.6 is the nameplate
   used only as the reference for :meth:`BatteryParams.scaled`.

Integration
-----------
:meth:`BatteryCircuit.step` is an exponential (exact for piecewise-constant current)
integrator: over a step the branch current i_b is frozen at its start-of-step value, the
SOC-dependent R_cp, C_cp are frozen at the mid-step SOC, and then::

    q_b+  = q_b - i_b*dt
    q_cp+ = a_p*q_cp + (1 - a_p)*tau_p*i_b,   a_p = exp(-dt/tau_p), tau_p = R_cp*C_cp
    q_cs+ = a_s*q_cs + (1 - a_s)*tau_s*i_b,   a_s = exp(-dt/tau_s), tau_s = R_s*C_s

which is unconditionally stable (0 < a < 1) for any dt and exact for the RC pairs when
the current is constant, so it serves from 1 ms to tens of seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from ..config import ConfigError, config_dir
from ..params import Param, REQUIRED, load_params

__all__ = ["BatteryParams", "BatteryCircuit", "PowerLimitError", "BATTERY_SPECS"]


class PowerLimitError(ValueError):
    """Requested power exceeds the maximum the pack can deliver in its present state."""

    def __init__(self, power_w: float, max_power_w: float):
        super().__init__(f"requested battery power {power_w:.1f} W exceeds the maximum "
                         f"deliverable {max_power_w:.1f} W in the present state")
        self.power_w = power_w
        self.max_power_w = max_power_w


# Parameter table of battery.yaml (section ``battery``): unit, allowed range, meaning.
BATTERY_SPECS: dict[str, Param] = {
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
        vals = load_params(path, BATTERY_SPECS, section="battery")
        cells = vals["cells_series"]
        if cells != int(cells):
            raise ConfigError(f"{path} [battery]: key 'cells_series' = {cells!r} must be an "
                              f"integer in {BATTERY_SPECS['cells_series'].range_text()}")
        vals["cells_series"] = int(cells)
        p = cls(**vals)
        p._check_physical(str(path))
        return p

    def _check_physical(self, source: str) -> None:
        """Cb(SOC) > 0 and the OCV curve monotone on [0, 1] (needed for SOC inversion)."""
        c = BatteryCircuit(self)
        socs = np.linspace(0.0, 1.0, 201)
        cb = [c._cb(s) for s in socs]
        if min(cb) <= 0.0:
            raise ConfigError(f"{source} [battery]: Cb(SOC) from c_b0_f..c_b3_f is not positive "
                              f"on SOC [0, 1] (min {min(cb):g} F)")
        v = [c._ocv_of_soc(s) for s in socs]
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
        (:mod:`.ekf_adaptive`).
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


class BatteryCircuit:
    """Equivalent-circuit battery: named states, one input, outputs V_t, SOC, V_b.

    The state ``x`` is a length-3 array ``(qb_c, qcp_c, qcs_c)`` in coulombs. All methods
    are pure (no internal state), so one instance can serve many simulations/filters.
    """

    STATE_NAMES = ("qb_c", "qcp_c", "qcs_c")
    INPUT_NAMES = ("current_a",)
    OUTPUT_NAMES = ("terminal_voltage_v", "soc", "open_circuit_voltage_v")

    def __init__(self, params: BatteryParams):
        self.params = params
        p = params
        # Cached floats for the scalar hot path.
        self._rs, self._cs, self._rp = p.r_s_ohm, p.c_s_f, p.r_p_ohm
        self._tau_s = p.r_s_ohm * p.c_s_f
        self._ccp0, self._ccp1, self._ccp2 = p.c_cp0_f, p.c_cp1_f, p.c_cp2
        self._rcp0, self._rcp1, self._rcp2 = p.r_cp0_ohm, p.r_cp1_ohm, p.r_cp2
        self._cb0, self._cb1, self._cb2, self._cb3 = p.c_b0_f, p.c_b1_f, p.c_b2_f, p.c_b3_f
        self._qmax, self._cmax, self._ri = p.q_max_c, p.c_max_c, p.r_i_ohm
        self._soc_off = 1.0 - p.q_max_c / p.c_max_c  # SOC = soc_off + qb/Cmax
        self.v_cutoff_v = p.v_cutoff_per_cell_v * p.cells_series
        self._ocv_table: tuple[np.ndarray, np.ndarray] | None = None   # built on first use

    # ---- read-only parameters and the SOC <-> charge map (public) --------------------------
    @property
    def r_i_ohm(self) -> float:
        """R_i, the internal series resistance [ohm]."""
        return self._ri

    @property
    def capacity_c(self) -> float:
        """C_max, the usable charge capacity [C] (eq. 5)."""
        return self._cmax

    @property
    def r_s_ohm(self) -> float:
        """R_s, the resistance of the slow Rs||Cs pair [ohm]."""
        return self._rs

    @property
    def r_p_ohm(self) -> float:
        """R_p, the parasitic (self-discharge) resistance [ohm]."""
        return self._rp

    @property
    def c_s_f(self) -> float:
        """C_s, the capacitance of the slow Rs||Cs pair [F]."""
        return self._cs

    @property
    def tau_s_s(self) -> float:
        """tau_s = R_s C_s, the time constant of the slow pair [s]."""
        return self._tau_s

    def charge_at_soc(self, soc: float) -> float:
        """q_b [C] on Cb at ``soc`` (eq. 5 solved for q_b; not clipped)."""
        return self._qb_of_soc(soc)

    def soc_at_charge(self, qb_c: float) -> float:
        """SOC [-] of the charge ``qb_c`` [C] on Cb (eq. 5; not clipped)."""
        return self._soc_of_qb(qb_c)

    def storage_capacitance_f(self, soc):
        """C_b(SOC) [F], eq. 2 (a float or a numpy array of SOCs)."""
        return self._cb(soc)

    def polarization_capacitance_f(self, soc: float) -> float:
        """C_cp(SOC) [F], eq. 3."""
        return self._ccp(soc)

    def polarization_resistance_ohm(self, soc: float) -> float:
        """R_cp(SOC) [ohm], eq. 4."""
        return self._rcp(soc)

    def ocv_at_soc_v(self, soc: float) -> float:
        """Open-circuit voltage q_b/C_b(SOC) [V] of a rested pack at ``soc`` (eqs. 2, 5)."""
        return self._ocv_of_soc(soc)

    # ---- element laws -------------------------------------------------------------------
    def _cb(self, soc: float) -> float:
        """C_b(SOC) [F], eq. 2."""
        return self._cb0 + soc * (self._cb1 + soc * (self._cb2 + soc * self._cb3))

    def _dcb(self, soc: float) -> float:
        """dC_b/dSOC [F]."""
        return self._cb1 + soc * (2.0 * self._cb2 + 3.0 * soc * self._cb3)

    def _ccp(self, soc: float) -> float:
        """C_cp(SOC) [F], eq. 3."""
        return self._ccp0 + self._ccp1 * math.exp(self._ccp2 * soc)

    def _rcp(self, soc: float) -> float:
        """R_cp(SOC) [ohm], eq. 4 (Rcp0 corrected, see module docstring)."""
        return self._rcp0 + self._rcp1 * math.exp(self._rcp2 * soc)

    def _soc_of_qb(self, qb: float) -> float:
        return self._soc_off + qb / self._cmax

    def _qb_of_soc(self, soc: float) -> float:
        return (soc - self._soc_off) * self._cmax

    def _ocv_of_soc(self, soc: float) -> float:
        return self._qb_of_soc(soc) / self._cb(soc)

    def ocv_slope_v(self, soc: float) -> float:
        """dOCV/dSOC = C_max/C_b - q_b C_b'/C_b^2 [V] (OCV = q_b/C_b(SOC), eqs. 2 and 5)."""
        cb = self._cb(soc)
        return self._cmax / cb - self._qb_of_soc(soc) * self._dcb(soc) / (cb * cb)

    def dc_resistance_ohm(self, soc: float = 0.5) -> float:
        """Steady-state (DC) resistance R_i + R_s + R_cp(SOC) [ohm] (R_p's leak neglected)."""
        return self._ri + self._rs + self._rcp(soc)

    # ---- outputs ------------------------------------------------------------------------
    def initial_state(self, soc: float = 1.0) -> np.ndarray:
        """Rested pack at ``soc``: q_b = q_max - (1-SOC)*C_max, RC branches empty [C]."""
        return np.array([self._qb_of_soc(float(soc)), 0.0, 0.0])

    def soc(self, x) -> float:
        """State of charge, eq. 5: SOC = 1 - (q_max - q_b)/C_max (not clipped)."""
        return self._soc_off + float(x[0]) / self._cmax

    def open_circuit_voltage_v(self, x) -> float:
        """V_b = q_b / C_b(SOC) [V] (voltage of the storage capacitor)."""
        qb = float(x[0])
        return qb / self._cb(self._soc_of_qb(qb))

    def node_voltage_v(self, qb_c: float, qcp_c: float, qcs_c: float) -> float:
        """V_p = q_b/C_b - q_cp/C_cp - q_cs/C_s [V] of the charges (plain floats: the hot
        path of :meth:`internal_voltage_v`)."""
        s = self._soc_off + qb_c / self._cmax
        return qb_c / self._cb(s) - qcp_c / self._ccp(s) - qcs_c / self._cs


    def internal_voltage_v(self, x) -> float:
        """V_p = V_b - V_cp - V_cs [V]: terminal voltage at zero current for this state."""
        return self.node_voltage_v(float(x[0]), float(x[1]), float(x[2]))

    def terminal_voltage_v(self, x, current_a: float) -> float:
        """V_t = V_b - V_cp - V_cs - I*R_i [V] (I > 0 discharging)."""
        return self.node_voltage_v(float(x[0]), float(x[1]), float(x[2])) - current_a * self._ri

    # ---- dynamics -----------------------------------------------------------------------
    def derivatives(self, x, current_a: float) -> np.ndarray:
        """Continuous-time dx/dt [C/s] (see module docstring)."""
        qb, qcp, qcs = float(x[0]), float(x[1]), float(x[2])
        s = self._soc_of_qb(qb)
        ccp = self._ccp(s)
        vcp = qcp / ccp
        vcs = qcs / self._cs
        ib = current_a + (qb / self._cb(s) - vcp - vcs) / self._rp
        return np.array([-ib, ib - vcp / self._rcp(s), ib - vcs / self._rs])

    def step_scalar(self, qb: float, qcp: float, qcs: float, current_a: float,
                    dt_s: float) -> tuple[float, float, float]:
        """Exponential step on plain floats (hot path of :meth:`step`)."""
        s = self._soc_off + qb / self._cmax
        ib = current_a + (qb / self._cb(s) - qcp / self._ccp(s) - qcs / self._cs) / self._rp
        sm = s - 0.5 * ib * dt_s / self._cmax
        tau_p = (self._rcp0 + self._rcp1 * math.exp(self._rcp2 * sm)) * \
            (self._ccp0 + self._ccp1 * math.exp(self._ccp2 * sm))
        ap = math.exp(-dt_s / tau_p)
        as_ = math.exp(-dt_s / self._tau_s)
        return (qb - ib * dt_s,
                ap * qcp + (1.0 - ap) * tau_p * ib,
                as_ * qcs + (1.0 - as_) * self._tau_s * ib)

    def step(self, x, current_a: float, dt_s: float) -> np.ndarray:
        """Advance the state by ``dt_s`` at constant ``current_a`` (exponential integrator)."""
        return np.array(self.step_scalar(float(x[0]), float(x[1]), float(x[2]),
                                         float(current_a), float(dt_s)))

    # ---- inversions ---------------------------------------------------------------------
    def soc_from_rest_voltage(self, voltage_v: float) -> float:
        """SOC whose open-circuit voltage equals ``voltage_v`` (rested pack), clipped [0, 1].

        OCV(SOC) is strictly increasing (checked at load); a 2001-point table is inverted
        by linear interpolation and refined with two Newton steps on V_b(SOC).
        """
        v = float(voltage_v)
        if self._ocv_table is None:   # (SOC, OCV) table, built once per circuit when needed
            socs = np.linspace(0.0, 1.0, 2001)
            self._ocv_table = (socs, (socs - self._soc_off) * self._cmax / self._cb(socs))
        ocv_soc, ocv_v = self._ocv_table
        if v <= ocv_v[0]:
            return 0.0
        if v >= ocv_v[-1]:
            return 1.0
        s = float(np.interp(v, ocv_v, ocv_soc))
        for _ in range(2):
            s -= (self._ocv_of_soc(s) - v) / self.ocv_slope_v(s)
        return min(1.0, max(0.0, s))

    def max_power_w(self, x) -> float:
        """Largest instantaneous power V_t*I = (V_p - I R_i) I, i.e. V_p^2/(4 R_i) [W]."""
        vp = self.internal_voltage_v(x)
        return math.inf if self._ri <= 0.0 else vp * vp / (4.0 * self._ri)

    def current_for_power_vp(self, vp: float, power_w: float) -> float:
        """Current [A] drawing ``power_w`` at internal voltage ``vp`` (scalar hot path)."""
        ri = self._ri
        if ri <= 0.0:
            return power_w / vp
        disc = vp * vp - 4.0 * ri * power_w
        if disc < 0.0:
            raise PowerLimitError(power_w, vp * vp / (4.0 * ri))
        # Smaller root of Ri I^2 - Vp I + P = 0, in the cancellation-free form.
        return 2.0 * power_w / (vp + math.sqrt(disc))

    def current_for_power(self, x, power_w: float) -> float:
        """Solve V_t(I)*I = P for the low-current (physical) root [A].

        V_t = V_p - I R_i with V_p fixed by the state, so I = 2P/(V_p + sqrt(V_p^2 - 4 R_i P)).
        Raises :class:`PowerLimitError` if P > V_p^2/(4 R_i). Negative P (charging) gives
        negative I.
        """
        return self.current_for_power_vp(self.internal_voltage_v(x), float(power_w))


def _candidates_report() -> None:  # pragma: no cover - documentation helper
    """Print the numbers behind the Rcp0 decision (``python -m uav_prop_model.battery.circuit``)."""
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
                  f"(V_cp {x[1] / bc._ccp(bc.soc(x)):.3f} V)")


if __name__ == "__main__":  # pragma: no cover
    _candidates_report()
