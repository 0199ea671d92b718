"""Honest near empty (issue 27, item 3): a weak or cold pack, and the OCV curve's knee.

**A weak or cold pack.** A pack whose resistance is far above the configured one (aged, or
cold: a LiPo's resistance doubles or triples below 10 degC) gives a loaded voltage far below
the filter's prediction the moment the current rises. The adaptive filter explains it as
resistance (k_r) within seconds and goes on, status OK -- but a pack that has grown its
resistance has rarely kept its capacity, and the real fleet's case ended "SOC 0.48 +/- 0.03,
196 s left, OK" while the autopilot said 0 % at 13.05 V under load.
:class:`WeakPackCheck` sees each filter update under load (current >= ``min_c_rate`` x the
configured pack's 1C): evidence is the voltage more than ``k_sigma`` innovation sigmas below
the filter's own prediction -- with the resistance it has learnt -- in most of the loaded
samples of ``window_s``: a sag the learnt resistance does not explain, persistently. The
learnt resistance itself is not evidence: a resistance the filter has learnt and that
predicts the voltage is a property of the pack, and the configured one (from a nameplate: the
scaled paper pack) is a hypothesis. The 21 real M100 packs learn 4.4-5.9x it and are healthy
(SOC within 0.003 of the coulomb count); a simulated pack with 5x the resistance learns the
same and is not told apart from them (docs/hardening.md). Such a finding declares it, for the life of the filter (a weak pack stays weak; a new filter
-- a swap, a reset -- starts over). The reaction: a note on every output (status DEGRADED,
"weak or cold pack", in the ``faults`` diagnostic too) and, once, the adaptive filter's
capacity-scale variance raised to ``capacity_std``^2 (a weak pack's nameplate capacity is
not to be trusted: 10-30 % optimistic on aged packs), so the SOC sigma and the endurance
bounds grow with the charge drawn as much as that allows, and the capacity is learnt from
the data as fast as it supports.

**The knee.** Near empty the OCV curve is steep, so a loaded voltage reads the SOC to a
thousandth -- on the configured curve. A real pack's knee sits a few percent of SOC away
from any generic curve (chemistry, ageing, temperature, C-rate), so near the knee the SOC
is not known better than where the knee can be: :func:`knee_soc_sigma` is ``knee_soc_std``
for SOC up to ``knee_soc_std`` above the knee (the highest SOC under the plateau where the
slope is twice the plateau's least slope; a knee 1 sigma higher) and falls linearly to 0
over the next 2 ``knee_soc_std`` of SOC (a knee 3 sigma higher still moves the voltage
there); on the plateau above that, 0. It is
combined in quadrature with the filter's sigma in the one published sigma
(``fault_checks.published_soc_sigma``) and the endurance bounds (``PackFilter.soc_floor``).
"""
from __future__ import annotations

import functools
import math
from collections import deque

import numpy as np

from .input_checks import LEVEL_WARN, DiagEntry

__all__ = ["WeakPackCheck", "knee_soc_sigma", "knee_soc"]

KNEE_SLOPE_RATIO = 2.0     # the knee: where the OCV slope is this many times the plateau's


@functools.lru_cache(maxsize=32)
def _knee_of(ocv_of_soc) -> float:
    s = np.linspace(0.01, 0.99, 99)
    v = np.array([float(ocv_of_soc(x)) for x in s])
    slope = np.gradient(v, s)
    k_min = int(np.argmin(slope))
    steep = np.nonzero(slope[:k_min] >= KNEE_SLOPE_RATIO * slope[k_min])[0]
    return float(s[steep[-1]]) if len(steep) else 0.0


def knee_soc(ocv_of_soc) -> float:
    """The SOC of the OCV curve's knee (see the module docstring); 0 without one."""
    try:
        return _knee_of(ocv_of_soc)
    except TypeError:          # an unhashable callable: not cached
        return _knee_of.__wrapped__(ocv_of_soc)


def knee_soc_sigma(ocv_of_soc, soc: float, knee_soc_std: float) -> float:
    """SOC sigma the knee's unknown position leaves at ``soc`` (module docstring)."""
    if not (knee_soc_std > 0.0 and math.isfinite(soc)):
        return 0.0
    over = soc - knee_soc(ocv_of_soc) - knee_soc_std
    if over <= 0.0:
        return knee_soc_std
    return knee_soc_std * max(0.0, 1.0 - over / (2.0 * knee_soc_std))


class WeakPackCheck:
    """Is the pack far weaker than the configured one? (see the module docstring)"""

    def __init__(self, min_c_rate: float = 0.5, k_sigma: float = 3.0,
                 window_s: float = 5.0, capacity_std: float = 0.2):
        self.min_c_rate, self.k_sigma = float(min_c_rate), float(k_sigma)
        self.window_s = float(window_s)
        self.capacity_std = float(capacity_std)
        self.detections = 0
        self._ekf = None
        self.reset()

    @classmethod
    def from_settings(cls, p) -> "WeakPackCheck":
        """From the estimator's settings (``weak_pack_*``)."""
        return cls(capacity_std=p.weak_pack_capacity_std)

    def reset(self) -> None:
        self.reason = ""
        self.first_detected_s = math.nan
        self._run: deque[tuple[float, bool]] = deque()   # (t, evidence) of the loaded samples
        self._n_ev = 0                                    # evidence samples in _run

    def observe(self, t: float, voltage_v: float, predicted_v: float, current_a: float,
                ekf, notes: list[str]) -> None:
        """One filter update (``predicted_v``: the filter's voltage before it); a note added
        to ``notes`` while the pack is judged weak."""
        if ekf is not self._ekf:        # a new filter (reset, swap, re-init): start over
            self._ekf = ekf
            self.reset()
        if not self.reason and ekf.initialized:
            self._evidence(t, voltage_v, predicted_v, current_a, ekf)
        if self.reason:
            notes.append(self.reason)

    def _evidence(self, t, voltage_v, predicted_v, current_a, ekf) -> None:
        i_1c = ekf.circuit.capacity_c / 3600.0
        if not (math.isfinite(current_a) and current_a >= self.min_c_rate * i_1c):
            return
        deficit = predicted_v - voltage_v
        sd = math.sqrt(ekf.innovation_var_v2) if ekf.innovation_var_v2 > 0.0 else math.nan
        low_v = math.isfinite(deficit) and deficit > self.k_sigma * sd
        self._run.append((t, low_v))
        self._n_ev += low_v
        while self._run and t - self._run[0][0] > self.window_s:
            self._n_ev -= self._run.popleft()[1]
        n_ev = self._n_ev
        if t - self._run[0][0] < 0.8 * self.window_s or 2 * n_ev <= len(self._run):
            return
        kr, kr_sd = self._resistance(ekf)
        self.declare(t, f"voltage {voltage_v:.2f} V, {deficit:.2f} V below the prediction at "
                     f"{current_a:.1f} A with the resistance learnt ({kr:.2f} +/- "
                     f"{kr_sd:.2f} x the configured pack's)", ekf)

    def declare(self, t: float, what: str, ekf) -> None:
        """The pack judged weak at ``t`` (``what``: the evidence): named, capacity widened."""
        self.detections += 1
        self.first_detected_s = t
        self.reason = (f"weak or cold pack: {what}; capacity in doubt (+/- "
                       f"{100 * self.capacity_std:.0f} %), endurance bounds widened")
        self._widen_capacity(ekf)

    @staticmethod
    def _resistance(ekf) -> tuple[float, float]:
        """(k_r, its sigma) of the adaptive filter; (NaN, NaN) for the fixed one."""
        if not hasattr(ekf, "resistance_scale"):
            return math.nan, math.nan
        return float(ekf.resistance_scale), math.sqrt(max(float(ekf.kf.P[4, 4]), 0.0))

    def _widen_capacity(self, ekf) -> None:
        """The capacity scale's variance up to capacity_std^2 (its correlations kept in
        proportion: P stays positive semi-definite). A fixed filter has no scale."""
        if not hasattr(ekf, "capacity_scale"):
            return
        P = ekf.kf.P
        var = float(P[3, 3])
        if var >= self.capacity_std ** 2 or not var > 0.0:
            return
        g = self.capacity_std / math.sqrt(var)
        P[3, :] *= g
        P[:, 3] *= g

    def annotate(self, entry: DiagEntry) -> DiagEntry:
        """The ``faults`` diagnostic with the weak pack named (WARN) and its values."""
        entry.values.update({"weak_pack": bool(self.reason),
                             "weak_pack_detections": self.detections,
                             "first_weak_pack_s": self.first_detected_s})
        if self.reason:
            entry.message = self.reason if entry.message == "none" else \
                f"{entry.message}; {self.reason}"
            entry.level = max(entry.level, LEVEL_WARN)
        return entry
