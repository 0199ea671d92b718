"""Battery samples faster than the filter's update period, averaged into one update.

The filters' noise model is per sample of a ~10 Hz sensor: the voltage noise and the load
model's error in R, the current noise through G in Q. At 1 kHz the same per-sample R weighs
each voltage as if its error were independent of the next one's, 100x as much information per
second as at 10 Hz, and the current noise (0.1 A on a current that is constant within 0.1 s)
shows up as current changes without a voltage response: the adaptive filter learnt its
resistance scale down to 0.35 in 20 s and then gated the voltages out (issue 27: 21 % valid,
NIS 108). Averaging the samples of each ``min_update_period_s`` (by their stamps, not their
arrival) makes the update rate, the noise of what the filter sees and the information per
second the same for any sensor rate from 10 Hz up; slower inputs pass unchanged.

:class:`SampleWindow` takes one checked sample (:class:`~.input_checks.BatteryCheck`) and its
stamp at a time and returns the sample to step the filter with, or None while the window is
not complete. A window is complete once its samples span 0.75 x the period since the last
filter step (a 10 Hz input with jittered stamps is not merged in pairs). Means weighted by
each sample's stamp gap (the time it stands for since the sample before): the charge drawn
over the window is its mean current times its length, and the mean terminal voltage goes with
the mean current (the RC pairs, >= 1 s, do not move within it). Equal weights were wrong on
uneven stamps: a 10 ms pair at a 5 Hz log's start (the real Solar Surfer) weighed a sample
standing for 10 ms as much as the next one standing for 190 ms.
A sample without a usable voltage passes through (its own handling: rejected and said) and
starts a new window.
"""
from __future__ import annotations

import math
from dataclasses import replace

from .input_checks import BatteryCheck

__all__ = ["SampleWindow", "COMPLETE_SHARE"]

COMPLETE_SHARE = 0.75   # a window is complete when it spans this share of the period


class SampleWindow:
    """Average the battery samples of each ``period_s`` (stamps) into one filter update."""

    def __init__(self, period_s: float):
        self.period_s = float(period_s)
        self.averaged = 0            # samples that went into a mean of more than one
        self.clear()

    def clear(self) -> None:
        """Forget the window (a time jump, a reset): the next sample starts one."""
        self._t0: float | None = None      # stamp of the last sample handed on
        self._t_last: float | None = None  # stamp of the last sample taken (its gap's start)
        self._n = 0
        self._w = self._w_i = 0.0          # summed stamp gaps (of the usable currents)
        self._sum_v = self._sum_i = 0.0    # gap-weighted sums

    def take(self, t_s: float, r: BatteryCheck) -> BatteryCheck | None:
        """The sample to step the filter with at stamp ``t_s`` (the window's mean when it
        spans the period), or None: kept in the window."""
        if self.period_s <= 0.0 or not r.voltage_ok or not math.isfinite(t_s):
            self.clear()
            self._t0 = self._t_last = t_s if math.isfinite(t_s) else None
            return r
        if self._t0 is None or t_s <= self._t_last:
            self.clear()
            self._t0 = self._t_last = t_s
            return r
        gap = t_s - self._t_last
        self._t_last = t_s
        self._n += 1
        self._w += gap
        self._sum_v += gap * r.voltage_v
        if r.current_ok:
            self._w_i += gap
            self._sum_i += gap * r.discharge_current_a
        if t_s - self._t0 < COMPLETE_SHARE * self.period_s - 1e-9:   # (float stamps)
            return None
        out = self._mean(r)
        self.clear()
        self._t0 = self._t_last = t_s
        return out

    def _mean(self, r: BatteryCheck) -> BatteryCheck:
        """The window's mean sample (the latest's reasons when no current in it was usable)."""
        if self._n == 1:
            return r
        self.averaged += self._n
        v = self._sum_v / self._w
        if self._w_i > 0.0:
            return replace(r, voltage_v=v, discharge_current_a=self._sum_i / self._w_i,
                           current_reason="")
        return replace(r, voltage_v=v)
