"""Bounds of a stated nominal coverage, and how to score them (ROS-free).

Every forecast time T is where the charge drawn q(t) reaches the usable charge
Q = q_b - q_b(reserve). First-order error propagation around the nominal forecast, with
independent Gaussian sources:

* SOC: sigma_Q,soc = sigma_qb (the filter's SOC sigma x C_max);
* usable capacity: sigma_Q,cap = (capacity relative sigma) x Q (a pack with k_c less
  capacity holds k_c less charge above the reserve at the same SOC); the adaptive filter
  estimates both, and its covariance correlates them (rho, from its P: a larger capacity
  means the coulombs drawn lowered the SOC less), so var_Q = sigma_Q,soc^2 + sigma_Q,cap^2
  + 2 rho sigma_Q,soc sigma_Q,cap;
* load: the forecast battery power is off by a relative epsilon with sigma_load (learnt,
  :mod:`.load_forecast`), which scales q(t): dT/d(epsilon) = -q(T)/I(T);
* resistance: a relative change of the pack resistance changes the current at constant
  power by about I R_dc / V per unit relative change, added to the load term;
* numerics: half the forecast step, dt/2, as an independent floor.

    sigma_T^2 = (var_Q + (sigma_eps q(T))^2) / I(T)^2 + (dt/2)^2

The time itself is a ratio, T = Q / I (charge over the mean current), and the sources are
relative errors of Q or of the load, so T is taken as **log-normal** around the forecast
(its median) and standard deviation sigma_T (log-space sigma s from the two,
:func:`log_sigma`; s ~ sigma_T / T when small): the interval is T exp(-/+ z s).
A load forecast 30 % too high shortens T by 23 %, one 30 % too low lengthens it by 43 %; a
symmetric interval in T would miss the long side. For sigma_T / T << 1 both agree.

The landing SOC s_L = s_0 - q_L/C: sigma_L^2 = sigma_s0^2 + ((sigma_eps^2 + sigma_cap^2)
(q_L/C)^2). The interval is mean -/+ z sigma with z for the ``NOMINAL_COVERAGE`` (two-sided
Gaussian, 90 %: z = 1.645).

Scores for the bench: coverage (fraction of truths inside the interval), the PIT
Phi((truth - mean)/sigma) (uniform if calibrated) and the CRPS of the Gaussian forecast
(Gneiting & Raftery 2007, eq. 21: sigma [z(2 Phi(z) - 1) + 2 phi(z) - 1/sqrt(pi)]); for
the log-normal times the PIT Phi(ln(truth / T) / s) and the log-normal CRPS (Baran & Lerch
2015, eq. 5: y [2 Phi(w) - 1] - 2 e^(mu + s^2/2) [Phi(w - s) + Phi(s / sqrt 2) - 1],
w = (ln y - mu) / s, mu = ln T).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

__all__ = ["NOMINAL_COVERAGE", "z_of", "Sources", "time_sigma_s", "landing_soc_sigma",
           "interval", "pit", "crps_gaussian", "time_interval", "pit_time", "crps_time"]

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
    soc_capacity_corr: float = 0.0     # correlation of the SOC and capacity errors (adaptive)

    def charge_var_c2(self, usable_c: float) -> float:
        """Variance [C^2] of the usable charge Q = k_c (u - u_res): SOC, capacity and, for
        a filter that estimates both (u and k_c correlate through the coulombs counted),
        their covariance 2 rho sigma_qb sigma_cap Q."""
        cap = self.capacity_rel * max(usable_c, 0.0)
        return self.sigma_qb_c ** 2 + cap ** 2 \
            + 2.0 * self.soc_capacity_corr * self.sigma_qb_c * cap

    def load_total_rel(self) -> float:
        res = 0.0
        if self.resistance_rel > 0.0 and self.voltage_v > 0.0 and math.isfinite(self.current_a):
            res = self.resistance_rel * self.current_a * self.dc_resistance_ohm / self.voltage_v
        return math.hypot(self.load_rel, res)


def time_sigma_s(src: Sources, usable_c: float, drawn_c: float, current_a: float) -> float:
    """1-sigma of a forecast time where ``drawn_c`` is drawn at ``current_a`` at the end."""
    if not (current_a > 0.0) or not math.isfinite(drawn_c):
        return math.nan
    var_q = src.charge_var_c2(usable_c) + (src.load_total_rel() * drawn_c) ** 2
    return math.sqrt(var_q / current_a ** 2 + (0.5 * src.dt_s) ** 2)


def landing_soc_sigma(soc_sigma: float, src: Sources, drawn_c: float, capacity_c: float
                      ) -> float:
    f = drawn_c / capacity_c if capacity_c > 0.0 else math.nan
    return math.sqrt(max(soc_sigma ** 2 + (src.load_total_rel() ** 2 + src.capacity_rel ** 2)
                         * f * f + 2.0 * src.soc_capacity_corr * soc_sigma
                         * src.capacity_rel * f, 0.0))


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


# ---- the forecast time: log-normal around the forecast (module docstring) --------------------
def log_sigma(median: float, sigma: float) -> float:
    """The log-space sigma s of the log-normal with this median and standard deviation:
    sd^2 = median^2 x (x^2 - x), x = e^(s^2) (s ~ sigma / median when that is small; a
    sigma much larger than the median gives a finite s, not an interval from 0 to inf)."""
    if not (median > 0.0 and sigma >= 0.0) or not math.isfinite(sigma):
        return math.nan
    r = sigma / median
    x = 0.5 * (1.0 + math.sqrt(1.0 + 4.0 * r * r))
    return math.sqrt(math.log(x))


def time_interval(median_s: float, sigma_s: float, coverage: float = NOMINAL_COVERAGE
                  ) -> tuple[float, float]:
    """Central interval of a forecast time [s]: median x exp(-/+ z sigma / median)."""
    s = log_sigma(median_s, sigma_s)
    if not (math.isfinite(median_s) and math.isfinite(s)):
        if median_s == 0.0:
            return 0.0, 0.0
        return math.nan, math.nan
    k = math.exp(z_of(coverage) * s)
    return median_s / k, median_s * k


def pit_time(truth_s: float, median_s: float, sigma_s: float) -> float:
    """PIT of a true time under the log-normal forecast (median, relative sigma)."""
    s = log_sigma(median_s, sigma_s)
    if not (truth_s > 0.0) or not (s > 0.0):
        return pit(truth_s, median_s, 0.0)
    return _N.cdf(math.log(truth_s / median_s) / s)


def crps_time(truth_s: float, median_s: float, sigma_s: float) -> float:
    """CRPS [s] of the log-normal forecast time at the true time (Baran & Lerch 2015)."""
    s = log_sigma(median_s, sigma_s)
    if not (s > 0.0) or not (truth_s > 0.0):
        return abs(truth_s - median_s)
    mu = math.log(median_s)
    w = (math.log(truth_s) - mu) / s
    return truth_s * (2.0 * _N.cdf(w) - 1.0) - 2.0 * math.exp(mu + 0.5 * s * s) * (
        _N.cdf(w - s) + _N.cdf(s / math.sqrt(2.0)) - 1.0)
