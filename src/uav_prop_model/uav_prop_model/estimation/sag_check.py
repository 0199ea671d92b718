"""A voltage that does not sag under load (issue 27, item 4): the resistance cannot be learnt.

A LiPo's terminal voltage drops by at least I R_i the moment the current rises (R_i: the
pack's ohmic resistance, 9.5 mOhm for the paper's 3S pack; the RC pairs add more over
seconds). A voltage that stays flat while the current changes by amperes is not a pack's:
a voltage sensor that reports something else (a filtered or estimated voltage, the wrong
channel) or a simulated battery without internal resistance (SITL). Such a voltage says
nothing about the resistance, and the adaptive filter, fitting it, learnt its resistance
scale down to its floor with a shrinking sigma, so the SOC it then read from the loaded
voltage was confident and wrong (the fault case: 15 % of valid outputs beyond 2 sigma, 461
confidently wrong; a real no-sag log ended 3.7 sigma from its coulomb count).

:class:`SagCheck` fits, over the last ``window_s`` of 1 s block means (the measured voltage
and current by stamp), V = a + b t - R I (the OCV's slow fall in b): the voltage's own
resistance R with its standard error. "No sag" when R < ``flat_share`` x R_i while the fit
resolves R_i (standard error < ``resolve_share`` x R_i: the current changed enough); cleared
once a fit finds R > ``clear_share`` x R_i. Without current changes there is no verdict
either way (at rest every pack is flat).

The reaction (:func:`hold_resistance_at_prior`, the estimator's inputs): a diagnostic and a
note ("no sag under load: suspect voltage sensor or simulated battery", status DEGRADED);
the adaptive filter's resistance scales put back to their prior (1 +/- its sigma) and its
updates under load skipped while it lasts (``AdaptiveBatteryEKF.no_sag_reason``): the SOC
then follows the charge drawn, the voltage at rest still corrects it (at rest a flat voltage
is the OCV either way).
"""
from __future__ import annotations

import collections
import math

import numpy as np

from ..filters.scale_bounds import restore_scale_prior

__all__ = ["SagCheck", "hold_resistance_at_prior"]

BLOCK_S = 1.0          # [s] the voltage and current are averaged over blocks of this
MIN_BLOCKS = 20        # blocks before a fit


class SagCheck:
    """Does the measured voltage sag with the current? (see the module docstring)"""

    def __init__(self, window_s: float = 60.0, flat_share: float = 0.25,
                 resolve_share: float = 0.1, clear_share: float = 0.5):
        self.window_s = float(window_s)
        self.flat_share, self.resolve_share = float(flat_share), float(resolve_share)
        self.clear_share = float(clear_share)
        self.r_i_ohm = math.nan           # the configured pack's ohmic resistance
        self.detections = 0
        self.reset()

    def reset(self) -> None:
        self.reason = ""                  # non-empty while no sag is found
        self.fit_ohm = self.fit_se_ohm = math.nan
        self._blocks: collections.deque = collections.deque()   # (t, V, I) block means
        self._acc = [math.nan, 0.0, 0.0, 0]                      # t0, sum V, sum I, n

    def clear_window(self) -> None:
        """Forget the blocks, keep the verdict (a current in doubt: its samples are no
        evidence of the voltage's sag either way)."""
        self._blocks.clear()
        self._acc = [math.nan, 0.0, 0.0, 0]

    def observe(self, t_s: float, voltage_v: float, current_a: float) -> bool:
        """One sample (measured voltage, measured discharge current); True when the verdict
        changed with it."""
        if not (math.isfinite(t_s) and math.isfinite(voltage_v) and math.isfinite(current_a)):
            return False
        acc = self._acc
        if acc[3] and (t_s - acc[0] >= BLOCK_S or t_s < acc[0]):
            self._blocks.append((acc[0], acc[1] / acc[3], acc[2] / acc[3]))
            while self._blocks and t_s - self._blocks[0][0] > self.window_s:
                self._blocks.popleft()
            self._acc = acc = [math.nan, 0.0, 0.0, 0]
            changed = self._judge()
        else:
            changed = False
        if not acc[3]:
            acc[0] = t_s
        acc[1] += voltage_v
        acc[2] += current_a
        acc[3] += 1
        return changed

    def _judge(self) -> bool:
        """Fit the window and update the verdict; True when it changed."""
        ri = self.r_i_ohm
        if len(self._blocks) < MIN_BLOCKS or not ri > 0.0:
            return False
        b = np.array(self._blocks)
        t, v, i = b[:, 0] - b[-1, 0], b[:, 1], b[:, 2]
        a = np.column_stack([np.ones_like(t), t, -(i - i.mean())])
        coef, _, rank, _ = np.linalg.lstsq(a, v, rcond=None)
        if rank < 3:
            return False
        resid = v - a @ coef
        dof = len(v) - 3
        s2 = max(float(resid @ resid) / dof, (0.001 ** 2) / 12.0)   # >= a 1 mV quantum's
        cov = s2 * np.linalg.inv(a.T @ a)
        self.fit_ohm, self.fit_se_ohm = float(coef[2]), math.sqrt(float(cov[2, 2]))
        if self.fit_se_ohm >= self.resolve_share * ri:
            return False                  # the current did not change enough to tell
        was = bool(self.reason)
        if self.fit_ohm < self.flat_share * ri:
            if not was:
                self.detections += 1
            span = float(i.max() - i.min())
            self.reason = (f"no sag under load: voltage flat (R {1e3 * self.fit_ohm:.1f} +/- "
                           f"{1e3 * self.fit_se_ohm:.1f} mOhm vs the pack's "
                           f"{1e3 * ri:.1f} mOhm) while the current changed by {span:.1f} A: "
                           "suspect voltage sensor or simulated battery; resistance kept at "
                           "its prior, SOC from the charge drawn")
        elif self.fit_ohm > self.clear_share * ri:
            self.reason = ""
        return was != bool(self.reason)

    def values(self) -> dict:
        """For the diagnostics."""
        return {"no_sag": bool(self.reason), "sag_fit_ohm": self.fit_ohm,
                "sag_fit_std_ohm": self.fit_se_ohm, "no_sag_detections": self.detections}


def hold_resistance_at_prior(ekf, reason: str, rising: bool, voltage_v: float) -> None:
    """The adaptive filter's reaction to no sag: its ``no_sag_reason`` set (its updates under
    load skipped), and on the rising edge its resistance scales k_r, k_s put back to their
    prior (1, the prior sigma, uncorrelated: what it fitted from the flat voltage is not
    evidence) and the SOC's variance widened by the gap between its SOC and the SOC the
    voltage ``voltage_v`` would be as an open-circuit voltage: the SOC read from loaded
    voltages with a sag they did not have (the initialisation's too) is between the two. A
    filter without the scales (BatteryEKF) only gets the note."""
    if not hasattr(ekf, "no_sag_reason"):
        return
    ekf.no_sag_reason = reason
    if not (reason and rising and ekf.initialized):
        return
    c = ekf.circuit
    gap = c.soc_from_rest_voltage(voltage_v) - ekf.soc
    if math.isfinite(gap):
        ekf.inflate_soc_variance((gap * c.capacity_c) ** 2)
    a = ekf.adaptive
    for k, sig in ((4, a.initial_resistance_scale_sigma),
                   (6, a.initial_slow_resistance_scale_sigma)):
        restore_scale_prior(ekf.kf, k, sig)
