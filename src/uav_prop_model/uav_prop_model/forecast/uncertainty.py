"""Bounds of a stated nominal coverage, and how to score them (ROS-free).

Every forecast time T is where the charge drawn q(t) reaches the usable charge
Q = q_b - q_b(reserve). First-order error propagation around the nominal forecast: with the
errors (truth - estimate) of the charge e_q [C], the relative usable capacity e_c, the
relative pack resistance e_r and the relative forecast battery power e_l, the charge the
forecast gets wrong by the time T is

    dQ = e_q + Q e_c - q(T) (g_r e_r + e_l),      g_r = I R_dc / V

(a pack with e_c more capacity holds e_c more charge above the reserve at the same SOC; a
resistance e_r higher draws about I R_dc / V e_r more current at the same power, as does a
load e_l higher). The battery's three errors come from ONE covariance, with their
correlations (:class:`Sources`):

* the adaptive filter estimates all three; its covariance P gives the sigmas and the
  correlations (u-k_c: the coulombs drawn lower the SOC less in a larger pack; u-k_r: the
  sag under load is SOC or resistance);
* the fixed filter does not estimate capacity and resistance but carries their prior
  (``consider_capacity_rel_std``, ``consider_resistance_rel_std``) in its SOC sigma through
  the consider sensitivity M (``filters.consider``): e_q = e_w + M (e_r, e_c), so
  cov(e_q, e_c) = M_qc sigma_c^2, cov(e_q, e_r) = M_qr sigma_r^2 -- the SAME capacity error
  that made the counted coulombs wrong makes the charge left wrong, so the two add
  linearly ((M_qc + Q) e_c, capacity drift of a whole flight), not in quadrature;
* load: sigma_l learnt (:mod:`.load_forecast`), independent of the battery.

    var(dQ) = a C a^T + (q(T) sigma_l)^2,    a = (1, Q, -q(T) g_r)
    sigma_T^2 = var(dQ) / I(T)^2 + (dt/2)^2             (numerical floor: half a step)

The time itself is a ratio, T = Q / I (charge over the mean current), and the sources are
relative errors of Q or of the load, so T is taken as **log-normal** around the forecast
(its median) and standard deviation sigma_T (log-space sigma s from the two,
:func:`log_sigma`; s ~ sigma_T / T when small): the interval is T exp(-/+ z s).
A load forecast 30 % too high shortens T by 23 %, one 30 % too low lengthens it by 43 %; a
symmetric interval in T would miss the long side. For sigma_T / T << 1 both agree.

The landing SOC s_L = s_0 - q_L/C has the same form with Q -> q_L (the charge drawn until
the landing: a larger pack drops less SOC for it): sigma_L = sqrt(var(dQ)) / C with
a = (1, q_L, -q_L g_r). The interval is mean -/+ z sigma with z for the ``NOMINAL_COVERAGE``
(two-sided Gaussian, 90 %: z = 1.645).

Each term's share and each source's true error against its sigma, over truth packs drawn
from the filters' priors or bench scenarios: ``python -m uav_prop_model.bench.bound_terms``.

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

from ..params import Param

__all__ = ["NOMINAL_COVERAGE", "PACK_PRIOR_PARAMS", "z_of", "Sources", "time_sigma_s",
           "landing_soc_sigma", "interval", "pit", "crps_gaussian", "time_interval", "pit_time",
           "crps_time"]

NOMINAL_COVERAGE = 0.90
_N = NormalDist()

# The capacity and resistance sigmas of a filter that carries none (the bounds' e_c, e_r);
# declared once here, the estimator node's parameters of these names.
PACK_PRIOR_PARAMS: dict[str, Param] = {
    "capacity_rel_std": Param(0.03, "1-sigma relative uncertainty of the usable capacity "
                              "(ageing, temperature, pack-to-pack) for a filter that carries "
                              "none (adapt_parameters false and no consider terms); the "
                              "adaptive filter's own k_c sigma or the consider prior is used "
                              "otherwise. Widens the present-power endurance bounds by -/+ "
                              "bounds_k_sigma x the capacity sigma", "-", 0.0, 0.5,
                              runtime_changeable=True),
    "resistance_rel_std": Param(0.1, "1-sigma relative pack resistance uncertainty of the "
                                "fixed filter (forecast bounds)", "-", 0.0, 2.0),
}


def z_of(coverage: float = NOMINAL_COVERAGE) -> float:
    """z of a central interval of this coverage (0.9 -> 1.645)."""
    return _N.inv_cdf(0.5 + 0.5 * coverage)


@dataclass(frozen=True)
class Sources:
    """1-sigma uncertainty sources of one forecast and the correlations of the battery's
    (module docstring)."""

    sigma_qb_c: float                  # charge (SOC) [C]
    capacity_rel: float = 0.0          # usable capacity, relative
    resistance_rel: float = 0.0        # pack resistance, relative
    load_rel: float = 0.0              # forecast battery power, relative
    dc_resistance_ohm: float = 0.0     # R_i + R_s + R_cp of the pack (resistance term)
    voltage_v: float = math.nan        # present terminal voltage (resistance term)
    current_a: float = math.nan
    dt_s: float = 0.0                  # forecast step (numerical floor dt/2)
    soc_capacity_corr: float = 0.0     # correlation of the charge and capacity errors
    soc_resistance_corr: float = 0.0   # ... of the charge and resistance errors
    capacity_resistance_corr: float = 0.0

    def resistance_gain(self) -> float:
        """g_r = I R_dc / V: relative current change per relative resistance change."""
        if self.voltage_v > 0.0 and math.isfinite(self.current_a):
            return self.current_a * self.dc_resistance_ohm / self.voltage_v
        return 0.0

    def charge_var_terms(self, usable_c: float, drawn_c: float = 0.0) -> dict[str, float]:
        """The terms [C^2] of var(dQ), dQ = e_q + Q e_c - q (g_r e_r + e_l), with
        Q = ``usable_c`` and q = ``drawn_c`` (the charge drawn until the time in question):
        ``charge``, ``capacity``, ``resistance`` (variances), ``charge_capacity``,
        ``charge_resistance``, ``capacity_resistance`` (twice the covariances, signed) and
        ``load`` (independent of the battery). :meth:`charge_var_c2` is their sum."""
        sq = self.sigma_qb_c
        sc = self.capacity_rel * max(usable_c, 0.0)
        q = max(drawn_c, 0.0) if math.isfinite(drawn_c) else 0.0
        sr = self.resistance_rel * self.resistance_gain() * q
        return {"charge": sq * sq, "capacity": sc * sc, "resistance": sr * sr,
                "charge_capacity": 2.0 * self.soc_capacity_corr * sq * sc,
                "charge_resistance": -2.0 * self.soc_resistance_corr * sq * sr,
                "capacity_resistance": -2.0 * self.capacity_resistance_corr * sc * sr,
                "load": (self.load_rel * q) ** 2}

    def charge_var_c2(self, usable_c: float, drawn_c: float = 0.0) -> float:
        """Variance [C^2] of the charge error dQ (:meth:`charge_var_terms`): the battery's
        three errors with their correlations, the load independent."""
        t = self.charge_var_terms(usable_c, drawn_c)
        load = t.pop("load")
        return max(sum(t.values()), 0.0) + load


def time_sigma_s(src: Sources, usable_c: float, drawn_c: float, current_a: float) -> float:
    """1-sigma of a forecast time where ``drawn_c`` is drawn at ``current_a`` at the end."""
    if not (current_a > 0.0) or not math.isfinite(drawn_c):
        return math.nan
    var_q = src.charge_var_c2(usable_c, drawn_c)
    return math.sqrt(var_q / current_a ** 2 + (0.5 * src.dt_s) ** 2)


def landing_soc_sigma(src: Sources, drawn_c: float, capacity_c: float) -> float:
    """1-sigma of the SOC at the landing after ``drawn_c`` more is drawn (module docstring)."""
    if not (capacity_c > 0.0) or not math.isfinite(drawn_c):
        return math.nan
    return math.sqrt(src.charge_var_c2(drawn_c, drawn_c)) / capacity_c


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
