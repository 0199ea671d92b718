"""PX4-style battery estimator, written from PX4's published algorithm (src/lib/battery).

Re-implemented from the description of PX4's ``Battery`` library (docs "Battery Estimation
Tuning" and the structure of ``battery.cpp``: voltage-based SOC with load compensation, a
recursive-least-squares internal-resistance estimate, fusion with coulomb counting by a
SOC-dependent weight, time remaining from the averaged current). No PX4 code is copied.

Per sample (measured pack voltage V [V], current I [A], dt [s]):

1. First-order filters (alpha = dt/(dt + tau)): V_f, I_f (tau 1 s, PX4's filtered voltage and
   current); I_avg (tau 50 s, PX4's "average current" for the time remaining).
2. Discharged charge Q_d += I dt (raw current).
3. RLS on the pack model V = OCV - R I, regressor phi = [1, -I_f], parameters
   theta = [OCV, R_pack], forgetting factor lambda = 0.95. Gain g = P phi/(lambda + phi' P phi),
   theta' = theta + g (V_f - phi' theta), P' = (P - g phi' P)/lambda. As in PX4 the new
   estimate is accepted only if the Frobenius-type norm of P' is below the previous one;
   otherwise only the OCV is re-anchored (OCV = V_f + R I_f). R_cell = max(R_pack/n, 0).
   Reset at the first sample (battery connected): theta = [V + 0.005 n I, 0.005 n ohm],
   P = diag(0.1 n, 0.1 n); only run while I_f > 0.
4. Load-compensated cell voltage v_c = V_f/n + R_cell I_f, low-passed (tau 1 s), mapped to
   SOC_v through the cell OCV curve (``ocv_curve``: monotone table; stock PX4 uses a straight
   line between BAT_V_EMPTY and BAT_V_CHARGED, available as ``linear_ocv``).
5. Fusion (capacity known): w = 0.03 (1 - SOC_v) per sample;
   SOC <- (1 - w) SOC + w SOC_v - I dt / C;  SOC >= 0;  SOC <= 1 - Q_d / C.
   Initialisation: SOC = SOC_v of the first sample (PX4 has no "initial SOC" setting).
6. Time remaining = SOC C / I_avg (PX4); to a reserve: (SOC - reserve) C / I_avg.

One-step-ahead voltage (for the benchmark): theta_OCV - R_pack I before the sample's update.
"""
from __future__ import annotations

import math

import numpy as np


class PX4StyleEstimator:
    LAMBDA = 0.95
    R_DEFAULT_CELL_OHM = 0.005
    OCV_DEFAULT_CELL_V = 4.2
    OCV_COV_CELL = 0.1
    R_COV_CELL = 0.1
    WEIGHT_V = 3e-2

    def __init__(self, n_cells: int, capacity_c: float, ocv_cell_v: np.ndarray,
                 ocv_soc: np.ndarray, r_internal_cell_ohm: float | None = None,
                 filter_tau_s: float = 1.0, avg_current_tau_s: float = 50.0,
                 avg_current_init_a: float = 7.0):
        self.n = int(n_cells)
        self.capacity_c = float(capacity_c)
        self._ocv_v = np.asarray(ocv_cell_v, float)
        self._ocv_s = np.asarray(ocv_soc, float)
        if np.any(np.diff(self._ocv_v) <= 0):
            raise ValueError("ocv_cell_v must be strictly increasing with SOC")
        self.r_internal_cell_ohm = r_internal_cell_ohm
        self.tau_f = filter_tau_s
        self.tau_avg = avg_current_tau_s
        self.i_avg = avg_current_init_a
        self.initialized = False
        self.soc = math.nan
        self.soc_v = math.nan
        self.discharged_c = 0.0
        self.r_cell_ohm = self.R_DEFAULT_CELL_OHM
        n = self.n
        self.theta = np.array([self.OCV_DEFAULT_CELL_V * n, self.R_DEFAULT_CELL_OHM * n])
        self.Pr = np.diag([self.OCV_COV_CELL * n, self.R_COV_CELL * n])
        self._pnorm = self._norm(self.Pr)
        self.v_f = self.i_f = self.vc_f = math.nan

    @staticmethod
    def linear_ocv(v_empty_cell: float = 3.5, v_charged_cell: float = 4.05):
        """Stock PX4 voltage map: a line between BAT_V_EMPTY and BAT_V_CHARGED."""
        return np.array([v_empty_cell, v_charged_cell]), np.array([0.0, 1.0])

    @staticmethod
    def _norm(P) -> float:
        return math.sqrt(P[0, 0] ** 2 + 2.0 * P[1, 0] ** 2 + P[1, 1] ** 2)

    def _soc_of_cell_v(self, v: float) -> float:
        return float(np.interp(v, self._ocv_v, self._ocv_s))

    def _rls(self, v: float, i: float) -> None:
        phi = np.array([1.0, -i])
        err = v - float(phi @ self.theta)
        Pphi = self.Pr @ phi
        g = Pphi / (self.LAMBDA + float(phi @ Pphi))
        theta = self.theta + g * err
        P = (self.Pr - np.outer(g, phi @ self.Pr)) / self.LAMBDA
        nrm = self._norm(P)
        if nrm < self._pnorm:
            self.theta, self.Pr, self._pnorm = theta, P, nrm
            self.r_cell_ohm = max(theta[1] / self.n, 0.0)
        else:
            self.theta[0] = v + self.theta[1] * i

    def _reset_rls(self, v: float, i: float) -> None:
        """On connection: theta = [V, R_default n] (so the first residual is ~0), P reset."""
        n = self.n
        self.theta = np.array([v + self.R_DEFAULT_CELL_OHM * n * i, self.R_DEFAULT_CELL_OHM * n])
        self.Pr = np.diag([self.OCV_COV_CELL * n, self.R_COV_CELL * n])
        self._pnorm = self._norm(self.Pr)
        self.r_cell_ohm = self.R_DEFAULT_CELL_OHM

    def predicted_voltage_v(self, current_a: float) -> float:
        return float(self.theta[0] - self.theta[1] * current_a)

    def step(self, current_a: float, voltage_v: float, dt_s: float) -> float:
        """Process one sample; returns the one-step-ahead predicted voltage [V]."""
        v_pred = self.predicted_voltage_v(current_a) if self.initialized else math.nan
        if not self.initialized:
            self.v_f, self.i_f = voltage_v, current_a
            self._reset_rls(voltage_v, current_a)
        else:
            a = dt_s / (dt_s + self.tau_f)
            self.v_f += a * (voltage_v - self.v_f)
            self.i_f += a * (current_a - self.i_f)
            aa = dt_s / (dt_s + self.tau_avg)
            self.i_avg += aa * (max(current_a, 0.0) - self.i_avg)
            self.discharged_c += current_a * dt_s
        r_cell = self.r_internal_cell_ohm
        if self.i_f > 1e-6:
            self._rls(self.v_f, self.i_f)
            vc = self.v_f / self.n + (self.r_cell_ohm if r_cell is None else r_cell) * self.i_f
        else:
            vc = self.v_f / self.n
        if not self.initialized:
            self.vc_f = vc
        else:
            self.vc_f += dt_s / (dt_s + self.tau_f) * (vc - self.vc_f)
        self.soc_v = self._soc_of_cell_v(self.vc_f)
        if not self.initialized:
            self.soc = self.soc_v
            self.initialized = True
            return v_pred
        w = self.WEIGHT_V * (1.0 - self.soc_v)
        soc = (1.0 - w) * self.soc + w * self.soc_v - current_a * dt_s / self.capacity_c
        soc = max(soc, 0.0)
        self.soc = min(soc, max(1.0 - self.discharged_c / self.capacity_c, 0.0))
        return v_pred

    def time_remaining_s(self, reserve_soc: float = 0.0) -> float:
        """PX4: (SOC - reserve) C / I_avg [s]."""
        return max(self.soc - reserve_soc, 0.0) * self.capacity_c / max(self.i_avg, 1e-6)
