"""Bounds of a stated nominal coverage, and how to score them (ROS-free).

Every forecast time T is where the charge drawn q(t) reaches the usable charge
Q = q_b - q_b(reserve). First-order error propagation around the nominal forecast, with
independent Gaussian sources:

* SOC: sigma_Q,soc = sigma_qb (the filter's SOC sigma x C_max);
* usable capacity: sigma_Q,cap = (capacity relative sigma) x Q (a pack with k_c less
  capacity holds k_c less charge above the reserve at the same SOC);
* load: the forecast battery power is off by a relative epsilon with sigma_load (learnt,
  :mod:`.load_forecast`), which scales q(t): dT/d(epsilon) = -q(T)/I(T);
* resistance: a relative change of the pack resistance changes the current at constant
  power by about I R_dc / V per unit relative change, added to the load term;
* numerics: half the forecast step, dt/2, as an independent floor.

    sigma_T^2 = (sigma_Q,soc^2 + sigma_Q,cap^2 + (sigma_eps q(T))^2) / I(T)^2 + (dt/2)^2

The landing SOC s_L = s_0 - q_L/C: sigma_L^2 = sigma_s0^2 + ((sigma_eps^2 + sigma_cap^2)
(q_L/C)^2). The interval is mean -/+ z sigma with z for the ``NOMINAL_COVERAGE`` (two-sided
Gaussian, 90 %: z = 1.645).

Scores for the bench: coverage (fraction of truths inside the interval), the PIT
Phi((truth - mean)/sigma) (uniform if calibrated) and the CRPS of the Gaussian forecast
(Gneiting & Raftery 2007, eq. 21: sigma [z(2 Phi(z) - 1) + 2 phi(z) - 1/sqrt(pi)]).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

__all__ = ["NOMINAL_COVERAGE", "z_of", "Sources", "time_sigma_s", "landing_soc_sigma",
           "interval", "pit", "crps_gaussian"]

NOMINAL_COVERAGE = 0.90
_N = NormalDist()


def z_of(coverage: float = NOMINAL_COVERAGE) -> float:
    """z of a central interval of this coverage (0.9 -> 1.645)."""
    return _N.inv_cdf(0.5 + 0.5 * coverage)


@dataclass(frozen=True)
class Sources:
    """1-sigma uncertainty sources of one forecast."""

    sigma_qb_c: float                  # SOC, as charge [C]
    capacity_rel: float = 0.0          # usable capacity, relative
    resistance_rel: float = 0.0        # pack resistance, relative
    load_rel: float = 0.0              # forecast battery power, relative
    dc_resistance_ohm: float = 0.0     # R_i + R_s + R_cp of the pack (resistance term)
    voltage_v: float = math.nan        # present terminal voltage (resistance term)
    current_a: float = math.nan
    dt_s: float = 0.0                  # forecast step (numerical floor dt/2)

    def load_total_rel(self) -> float:
        res = 0.0
        if self.resistance_rel > 0.0 and self.voltage_v > 0.0 and math.isfinite(self.current_a):
            res = self.resistance_rel * self.current_a * self.dc_resistance_ohm / self.voltage_v
        return math.hypot(self.load_rel, res)


def time_sigma_s(src: Sources, usable_c: float, drawn_c: float, current_a: float) -> float:
    """1-sigma of a forecast time where ``drawn_c`` is drawn at ``current_a`` at the end."""
    if not (current_a > 0.0) or not math.isfinite(drawn_c):
        return math.nan
    var_q = src.sigma_qb_c ** 2 + (src.capacity_rel * max(usable_c, 0.0)) ** 2 \
        + (src.load_total_rel() * drawn_c) ** 2
    return math.sqrt(var_q / current_a ** 2 + (0.5 * src.dt_s) ** 2)


def landing_soc_sigma(soc_sigma: float, src: Sources, drawn_c: float, capacity_c: float
                      ) -> float:
    f = drawn_c / capacity_c if capacity_c > 0.0 else math.nan
    return math.sqrt(soc_sigma ** 2 + (src.load_total_rel() ** 2 + src.capacity_rel ** 2)
                     * f * f)


def interval(mean: float, sigma: float, coverage: float = NOMINAL_COVERAGE,
             lo_min: float = -math.inf, hi_max: float = math.inf) -> tuple[float, float]:
    if not (math.isfinite(mean) and math.isfinite(sigma)):
        return math.nan, math.nan
    z = z_of(coverage)
    return max(lo_min, mean - z * sigma), min(hi_max, mean + z * sigma)


def pit(truth: float, mean: float, sigma: float) -> float:
    """Probability integral transform of the truth under N(mean, sigma^2)."""
    if not (sigma > 0.0):
        return 0.5 if truth == mean else (1.0 if truth > mean else 0.0)
    return _N.cdf((truth - mean) / sigma)


def crps_gaussian(truth: float, mean: float, sigma: float) -> float:
    """Continuous ranked probability score of N(mean, sigma^2) at the truth (units of it)."""
    if not (sigma > 0.0):
        return abs(truth - mean)
    z = (truth - mean) / sigma
    return sigma * (z * (2.0 * _N.cdf(z) - 1.0) + 2.0 * _N.pdf(z) - 1.0 / math.sqrt(math.pi))
