"""The equivalent circuit of a LiPo battery (Gong & Verstraete 2015, Fig. 1, eqs. 2-5): its
equations, one method each of :class:`BatteryCircuit`. The parameters and the paper's
ambiguities (Rcp0 misprint, SOC in the exponentials): :mod:`.chemistry`; the step of the
dynamics and its Jacobians: :mod:`.kernel`.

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

The equations, one method of :class:`BatteryCircuit` each::

    SOC  = 1 - (q_max - q_b)/C_max                (eq. 5)  soc_at_charge, charge_at_soc
    C_b  = Cb0 + Cb1 SOC + Cb2 SOC^2 + Cb3 SOC^3  (eq. 2)  storage_capacitance_f
    C_cp = Ccp0 + Ccp1 exp(Ccp2 SOC)              (eq. 3)  polarization_capacitance_f
    R_cp = Rcp0 + Rcp1 exp(Rcp2 SOC)              (eq. 4)  polarization_resistance_ohm
    T    = R_cp C_cp  (the fast pair's time constant)  polarization_time_constant_s
    V_b  = q_b/C_b(SOC)   (open-circuit voltage)           ocv_at_soc_v
    V_p  = q_b/C_b - q_cp/C_cp - q_cs/C_s  (node P)        node_voltage_of_v
    i_b  = I + V_p/R_p    (through Cb and both pairs)      branch_current_a
    V_t  = V_p - I R_i    (terminal)                       terminal_voltage_of_node_v
"""
from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

from .kernel import step_charges

if TYPE_CHECKING:
    from .chemistry import BatteryParams

__all__ = ["BatteryCircuit", "PowerLimitError", "aged_circuit"]

# exp(rate x SOC) on a SOC grid, by (rate, grid): an aged pack keeps the exponent rates of
# eqs. 3 and 4, so the discharge tables of every aged circuit share these (math.exp per node:
# the same floats as the scalar methods)
_EXP_ON_GRID: dict[tuple[float, float, float, int], np.ndarray] = {}


def _exp_on_grid(rate: float, grid: tuple[float, float, int]) -> np.ndarray:
    key = (rate, *grid)
    e = _EXP_ON_GRID.get(key)
    if e is None:
        if len(_EXP_ON_GRID) > 64:
            _EXP_ON_GRID.clear()
        e = _EXP_ON_GRID[key] = np.array([math.exp(rate * v)
                                          for v in np.linspace(*grid).tolist()])
    return e


class PowerLimitError(ValueError):
    """Requested power exceeds the maximum the pack can deliver in its present state."""

    def __init__(self, power_w: float, max_power_w: float):
        super().__init__(f"requested battery power {power_w:.1f} W exceeds the maximum "
                         f"deliverable {max_power_w:.1f} W in the present state")
        self.power_w = power_w
        self.max_power_w = max_power_w


class BatteryCircuit:
    """Equivalent-circuit battery: named states, one input, outputs V_t, SOC, V_b.

    The state ``x`` is a length-3 array ``(qb_c, qcp_c, qcs_c)`` in coulombs. All methods
    are pure (no internal state), so one instance can serve many simulations/filters.
    Read-only parameters, plain float attributes: ``capacity_c`` C_max [C] (eq. 5),
    ``r_i_ohm`` R_i, ``r_s_ohm`` R_s, ``r_p_ohm`` R_p [ohm], ``c_s_f`` C_s [F], ``tau_s_s``
    R_s C_s [s].
    """

    STATE_NAMES = ("qb_c", "qcp_c", "qcs_c")
    INPUT_NAMES = ("current_a",)
    OUTPUT_NAMES = ("terminal_voltage_v", "soc", "open_circuit_voltage_v")

    def __init__(self, params: "BatteryParams"):
        self.params = params
        p = params
        # Plain float attributes (the hot paths read them without a call): R_s, C_s, R_p [ohm,
        # F, ohm], tau_s = R_s C_s [s], C_max (eq. 5) [C], R_i [ohm].
        self.r_s_ohm = p.r_s_ohm
        self.c_s_f = p.c_s_f
        self.r_p_ohm = p.r_p_ohm
        self._gp = 1.0 / p.r_p_ohm          # parasitic conductance [S]
        self.tau_s_s = p.r_s_ohm * p.c_s_f
        self._ccp0, self._ccp1, self._ccp2 = p.c_cp0_f, p.c_cp1_f, p.c_cp2
        self._rcp0, self._rcp1, self._rcp2 = p.r_cp0_ohm, p.r_cp1_ohm, p.r_cp2
        self._cb0, self._cb1, self._cb2, self._cb3 = p.c_b0_f, p.c_b1_f, p.c_b2_f, p.c_b3_f
        self.capacity_c = p.c_max_c
        self.r_i_ohm = p.r_i_ohm
        self._soc_off = 1.0 - p.q_max_c / p.c_max_c  # SOC = soc_off + qb/Cmax
        self.v_cutoff_v = p.v_cutoff_per_cell_v * p.cells_series
        self._ocv_table: tuple[np.ndarray, np.ndarray] | None = None   # built on first use

    # ---- eq. 5: SOC <-> charge on Cb ------------------------------------------------------
    def charge_at_soc(self, soc: float) -> float:
        """q_b [C] on Cb at ``soc`` (eq. 5 solved for q_b; not clipped; floats or arrays)."""
        return (soc - self._soc_off) * self.capacity_c

    def soc_at_charge(self, qb_c: float) -> float:
        """SOC [-] of the charge ``qb_c`` [C] on Cb (eq. 5; not clipped)."""
        return self._soc_off + qb_c / self.capacity_c

    # ---- the SOC-dependent elements, eqs. 2-4 ----------------------------------------------
    def storage_capacitance_f(self, soc):
        """C_b(SOC) [F], eq. 2 (a float or a numpy array of SOCs)."""
        return self._cb0 + soc * (self._cb1 + soc * (self._cb2 + soc * self._cb3))

    def storage_capacitance_slope_f(self, soc: float) -> float:
        """dC_b/dSOC [F] of eq. 2."""
        return self._cb1 + soc * (2.0 * self._cb2 + 3.0 * soc * self._cb3)

    def polarization_capacitance_f(self, soc: float) -> float:
        """C_cp(SOC) [F], eq. 3."""
        return self._ccp0 + self._ccp1 * math.exp(self._ccp2 * soc)

    def polarization_capacitance_slope_f(self, soc: float) -> float:
        """dC_cp/dSOC [F] of eq. 3."""
        return self._ccp1 * self._ccp2 * math.exp(self._ccp2 * soc)

    def polarization_resistance_ohm(self, soc: float) -> float:
        """R_cp(SOC) [ohm], eq. 4 (Rcp0 corrected, :mod:`.chemistry`)."""
        return self._rcp0 + self._rcp1 * math.exp(self._rcp2 * soc)

    def polarization_elements_on_grid(self, grid: tuple[float, float, int]):
        """(R_cp, C_cp) [ohm, F] (eqs. 4, 3) on the SOC grid ``np.linspace(*grid)`` as
        arrays, the same floats as :meth:`polarization_resistance_ohm` and
        :meth:`polarization_capacitance_f` node by node (the exponentials cached per rate)."""
        return (self._rcp0 + self._rcp1 * _exp_on_grid(self._rcp2, grid),
                self._ccp0 + self._ccp1 * _exp_on_grid(self._ccp2, grid))

    def polarization_time_constant_s(self, soc: float) -> float:
        """T = R_cp(SOC) C_cp(SOC) [s], the time constant of the Rcp||Ccp pair (eqs. 3, 4)."""
        return self.polarization_resistance_ohm(soc) * self.polarization_capacitance_f(soc)

    def polarization_time_constant_slope_s(self, soc: float) -> float:
        """dT/dSOC = R_cp' C_cp + R_cp C_cp' [s] of :meth:`polarization_time_constant_s`
        (the slopes of eqs. 3, 4)."""
        return self._rcp1 * self._rcp2 * math.exp(self._rcp2 * soc) * \
            self.polarization_capacitance_f(soc) + self.polarization_resistance_ohm(soc) * \
            self._ccp1 * self._ccp2 * math.exp(self._ccp2 * soc)

    # ---- open-circuit voltage V_b = q_b/C_b (eqs. 2, 5) ------------------------------------
    def ocv_at_soc_v(self, soc):
        """Open-circuit voltage q_b/C_b(SOC) [V] of a rested pack at ``soc`` (eqs. 2, 5;
        floats or arrays)."""
        return self.charge_at_soc(soc) / self.storage_capacitance_f(soc)

    def ocv_slope_v(self, soc: float) -> float:
        """dOCV/dSOC = C_max/C_b - q_b C_b'/C_b^2 [V] of :meth:`ocv_at_soc_v`."""
        cb = self.storage_capacitance_f(soc)
        return self.capacity_c / cb - self.charge_at_soc(soc) * \
            self.storage_capacitance_slope_f(soc) / (cb * cb)

    def dc_resistance_ohm(self, soc: float = 0.5) -> float:
        """Steady-state (DC) resistance R_i + R_s + R_cp(SOC) [ohm] (R_p's leak neglected)."""
        return self.r_i_ohm + self.r_s_ohm + self.polarization_resistance_ohm(soc)

    # ---- outputs ------------------------------------------------------------------------
    def initial_state(self, soc: float = 1.0) -> np.ndarray:
        """Rested pack at ``soc``: q_b = q_max - (1-SOC)*C_max, RC branches empty [C]."""
        return np.array([self.charge_at_soc(float(soc)), 0.0, 0.0])

    def soc(self, x) -> float:
        """State of charge of the state ``x`` (:meth:`soc_at_charge`, eq. 5; not clipped)."""
        return self.soc_at_charge(float(x[0]))

    def open_circuit_voltage_v(self, x) -> float:
        """V_b [V], the voltage of the storage capacitor, of the state ``x``
        (:meth:`ocv_at_soc_v` of its charge)."""
        qb = float(x[0])
        return qb / self.storage_capacitance_f(self.soc_at_charge(qb))

    def node_voltage_of_v(self, qb_c: float, qcp_c: float, qcs_c: float, cb_f: float,
                          ccp_f: float) -> float:
        """V_p = V_b - V_cp - V_cs = q_b/C_b - q_cp/C_cp - q_cs/C_s [V], the voltage of node P,
        of the charges [C] and the capacitances C_b, C_cp [F] at their SOC."""
        return qb_c / cb_f - qcp_c / ccp_f - qcs_c / self.c_s_f

    def node_voltage_v(self, qb_c: float, qcp_c: float, qcs_c: float) -> float:
        """V_p [V] (:meth:`node_voltage_of_v`) of the charges [C] (plain floats: the hot path
        of :meth:`internal_voltage_v`)."""
        s = self.soc_at_charge(qb_c)
        return self.node_voltage_of_v(qb_c, qcp_c, qcs_c, self.storage_capacitance_f(s),
                                      self.polarization_capacitance_f(s))

    def internal_voltage_v(self, x) -> float:
        """V_p [V] of the state ``x``: the terminal voltage at zero current."""
        return self.node_voltage_v(float(x[0]), float(x[1]), float(x[2]))

    def branch_voltages_v(self, x) -> tuple[float, float]:
        """(V_cp, V_cs) = (q_cp/C_cp(SOC), q_cs/C_s) [V], the voltages of the two RC pairs."""
        return float(x[1]) / self.polarization_capacitance_f(self.soc(x)), float(x[2]) / self.c_s_f

    def branch_current_a(self, current_a: float, vp_v: float) -> float:
        """i_b = I + V_p/R_p [A]: the current through Cb and both RC pairs, the terminal
        current plus the parasitic one."""
        return current_a + vp_v * self._gp

    def terminal_voltage_of_node_v(self, vp_v: float, current_a: float,
                                   resistance_scale: float = 1.0) -> float:
        """V_t = V_p - I k_r R_i [V] (I > 0 discharging; k_r = ``resistance_scale``, 1 for
        the configured pack)."""
        return vp_v - current_a * resistance_scale * self.r_i_ohm

    def node_voltage_of_terminal_v(self, vt_v: float, current_a: float) -> float:
        """V_p = V_t + I R_i [V]: :meth:`terminal_voltage_of_node_v` solved for V_p (the
        configured pack)."""
        return vt_v + current_a * self.r_i_ohm

    def terminal_voltage_v(self, x, current_a: float) -> float:
        """V_t [V] of the state ``x`` at ``current_a`` (:meth:`terminal_voltage_of_node_v`)."""
        return self.terminal_voltage_of_node_v(self.internal_voltage_v(x), current_a)

    # ---- dynamics: the kernel's exponential step ---------------------------------------------
    #: The charges (q_b, q_cp, q_cs) [C] after ``dt_s`` [s] at constant ``current_a`` [A] on
    #: plain floats: :func:`.kernel.step_charges` itself (the exponential step), so the hot
    #: path of the simulator and the forecasts pays no extra call.
    step_scalar = step_charges

    def step(self, x, current_a: float, dt_s: float) -> np.ndarray:
        """Advance the state by ``dt_s`` at constant ``current_a`` (:meth:`step_scalar`)."""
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
            self._ocv_table = (socs, self.ocv_at_soc_v(socs))
        ocv_soc, ocv_v = self._ocv_table
        if v <= ocv_v[0]:
            return 0.0
        if v >= ocv_v[-1]:
            return 1.0
        s = float(np.interp(v, ocv_v, ocv_soc))
        for _ in range(2):
            s -= (self.ocv_at_soc_v(s) - v) / self.ocv_slope_v(s)
        return min(1.0, max(0.0, s))

    def max_power_w(self, x) -> float:
        """Largest instantaneous power V_t*I = (V_p - I R_i) I, i.e. V_p^2/(4 R_i) [W]."""
        vp = self.internal_voltage_v(x)
        return math.inf if self.r_i_ohm <= 0.0 else vp * vp / (4.0 * self.r_i_ohm)

    def current_for_power_vp(self, vp: float, power_w: float) -> float:
        """Current [A] drawing ``power_w`` at internal voltage ``vp`` (scalar hot path)."""
        ri = self.r_i_ohm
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


@functools.lru_cache(maxsize=64)
def aged_circuit(params: "BatteryParams", capacity_scale: float, resistance_scale: float,
                 slow_pair_scale: float) -> BatteryCircuit:
    """``BatteryCircuit(params.aged(k_c, k_r, k_s))``, the last 64 kept: an adaptive filter's
    rounded scales wander back and forth across a rounding step, and each circuit builds its
    discharge table once (a circuit is pure, so one serves every caller)."""
    return BatteryCircuit(params.aged(capacity_scale, resistance_scale, slow_pair_scale))
