"""A propeller coefficient curve CT(J) or CP(J) of one rpm group, from the measured UIUC nodes
(the data model of :class:`~.propeller.Propeller`, Gong & Verstraete 2015, eqs. 12-13):

* **Smoothing in J.** A monotone PCHIP through the nodes (C1, no overshoot, passes through every
  node) is sampled on a uniform grid ``dJ = 0.001`` common to all groups; evaluation is linear
  between grid samples (UIUC J values have 3 decimals, so measured nodes are grid nodes and are
  reproduced exactly).
* **Beyond the last measured J** (towards and past zero thrust): CT and CP continue along a
  straight line through the last point with the least-squares slope of the last 3 points
  (CT < 0: braking; CP < 0: windmilling, the air drives the shaft). A straight line would make
  thrust at fixed airspeed *rise* again as rpm -> 0 (T = rho D^4 (c0 n^2 - s V n / D)), so at
  the J where d(CT/J^2)/dJ = 0 (J = 2 c0/s for CT = c0 - s J) the curve switches, C1-smoothly,
  to CT = CT_e (J/J_e)^2, i.e. a thrust  T = CT_e rho V^2 D^2 / J_e^2  independent of rpm (the
  propeller acts as a drag body, drag ~ V^2). CP likewise switches at J = 3 p0 / (2 q) to
  CP = CP_e (J/J_e)^3, i.e. a constant extracted power ~ V^3. So thrust(rpm) at fixed V is
  non-decreasing, the rpm solve has one root, and T, P stay finite as rpm -> 0.
"""
from __future__ import annotations

import numpy as np

__all__ = ["CoefficientCurve", "switch_j", "J_STEP"]

J_STEP = 0.001                # uniform J grid of the tabulated curves
_TAIL_FIT_POINTS = 3          # points used for the slope of the linear J extrapolation


def _tail_line(x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Line through the last point with the least-squares slope of the last few points.

    Returns (intercept at J = 0, slope)."""
    xs, ys = x[-_TAIL_FIT_POINTS:], y[-_TAIL_FIT_POINTS:]
    xm = xs.mean()
    den = float(np.sum((xs - xm) ** 2))
    slope = float(np.sum((xs - xm) * (ys - ys.mean())) / den) if den > 0 else 0.0
    return float(y[-1] - slope * x[-1]), slope


def switch_j(x: np.ndarray, y: np.ndarray, power: int) -> float:
    """J where the tail line y = c0 + s J meets y_e (J/J_e)^power with equal slope.

    That is where d(y/J^power)/dJ = 0:  J_e = power c0 / ((power - 1) (-s)); never before the
    last measured J (if the line does not decrease, the power law starts right there)."""
    c0, slope = _tail_line(x, y)
    if slope < 0.0 and c0 > 0.0:
        return max(float(x[-1]), power * c0 / ((power - 1) * -slope))
    return float(x[-1])


class CoefficientCurve:
    """Coefficient curve CT(J) or CP(J) of one rpm group, tabulated on the common J grid."""

    def __init__(self, j_nodes: np.ndarray, y_nodes: np.ndarray, power: int, n_grid: int):
        from scipy.interpolate import PchipInterpolator  # construction only, not the hot path

        self.j_last = float(j_nodes[-1])
        c0, slope = _tail_line(j_nodes, y_nodes)
        je = switch_j(j_nodes, y_nodes, power)
        self.c0, self.slope, self.je, self.power = c0, slope, je, power
        self.ye = c0 + slope * je
        pchip = PchipInterpolator(j_nodes, y_nodes, extrapolate=False)
        grid = np.arange(n_grid) * J_STEP
        vals = np.empty(n_grid)
        inside = grid <= self.j_last
        vals[inside] = pchip(grid[inside])
        # exact node values (removes float noise of PCHIP at the nodes)
        idx = np.rint(j_nodes / J_STEP).astype(int)
        on_grid = (np.abs(idx * J_STEP - j_nodes) < 1e-9) & (idx < n_grid)
        vals[idx[on_grid]] = y_nodes[on_grid]
        vals[~inside] = self.analytic(grid[~inside])
        self.grid = [float(v) for v in vals]

    def analytic(self, j):
        """Extrapolation beyond the last measured J: line, then y_e (J/J_e)^power."""
        j = np.asarray(j, dtype=float)
        line = self.c0 + self.slope * j
        tail = self.ye * (j / self.je) ** self.power if self.je > 0 else line
        return np.where(j <= self.je, line, tail)

    def scalar_tail(self, j: float) -> float:
        if j <= self.je:
            return self.c0 + self.slope * j
        return self.ye * (j / self.je) ** self.power
