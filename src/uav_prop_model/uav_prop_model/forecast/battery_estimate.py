"""The pack as a filter estimates it, for the forecasts (ROS-free): circuit, charge state and
the sigmas and correlations of its charge, capacity and resistance errors
(:class:`~.uncertainty.Sources` takes them as one covariance)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..battery.circuit import BatteryCircuit, aged_circuit
from . import uncertainty as unc

__all__ = ["BatteryEstimate", "battery_estimate_of", "capacity_rel_sigma_of",
           "capacity_prior_conflict", "capacity_prior_conflict_var"]


@dataclass(frozen=True)
class BatteryEstimate:
    """The pack as estimated now: circuit (aged for the adaptive filter) and its state, the
    sigmas of its charge, capacity and resistance errors and their correlations (one
    covariance: :class:`~.uncertainty.Sources`)."""

    circuit: BatteryCircuit
    state: tuple
    soc: float
    soc_sigma: float
    capacity_rel_std: float = unc.PACK_PRIOR_PARAMS["capacity_rel_std"].default
    resistance_rel_std: float = unc.PACK_PRIOR_PARAMS["resistance_rel_std"].default
    soc_capacity_corr: float = 0.0      # correlation of the SOC and capacity errors
    soc_resistance_corr: float = 0.0    # ... of the SOC and resistance errors
    capacity_resistance_corr: float = 0.0


def _corr(cov: float, var_a: float, var_b: float) -> float:
    if not (var_a > 0.0 and var_b > 0.0):
        return 0.0
    return min(max(cov / math.sqrt(var_a * var_b), -1.0), 1.0)


def capacity_rel_sigma_of(f, default: float = BatteryEstimate.capacity_rel_std) -> float:
    """1-sigma relative error of the usable capacity as filter ``f`` carries it: the adaptive
    filter's sqrt(P[k_c, k_c]) / k_c, the fixed filter's consider prior (when active), else
    ``default`` (the node's ``capacity_rel_std``); the adaptive filter's with a prior the
    data conflict with let go (:func:`capacity_prior_conflict_var`)."""
    if hasattr(f, "endurance_model"):
        x, P = _with_capacity_conflict(f, np.asarray(f.state, float).ravel(),
                                       np.asarray(f.covariance, float))
        return math.sqrt(max(float(P[3, 3]), 0.0)) / float(x[3])
    con = getattr(f, "consider", None)
    if con is not None and con.active:
        return math.sqrt(con.v[1])
    return default


def _dc_resistance_gradient(f, aged: BatteryCircuit, n_states: int) -> np.ndarray:
    """g with e_R / R_dc = g . e_x: the relative error of the aged pack's DC resistance
    R_dc = R_fast + R_slow as a linear function of the filter's state error e_x, with
    R_fast = k_r (R_i + R_cp) (state 4) and R_slow = k_s R_s (state 6 when the filter has
    it; otherwise k_r scales all of R_dc)."""
    g = np.zeros(n_states)
    k_r = f.resistance_scale
    r_dc = aged.dc_resistance_ohm(f.soc)
    if hasattr(f, "slow_resistance_scale") and r_dc > 0.0:
        r_slow = aged.params.r_s_ohm
        g[4] = (r_dc - r_slow) / r_dc / k_r
        g[6] = r_slow / r_dc / f.slow_resistance_scale
    else:
        g[4] = 1.0 / k_r
    return g


def capacity_prior_conflict(k_c: float, var_kc: float, prior_sigma: float,
                            prior_mean: float = 1.0, scale_range: tuple[float, float] = (
                                -math.inf, math.inf)) -> tuple[float, float]:
    """(mean, variance) of k_c once a prior the data conflict with is let go (empirical Bayes).

    The filter's marginal posterior N(k_c, var_kc) is its prior N(prior_mean, s0^2) times
    what the data say, N(m_d, v_d): 1/v_d = 1/var_kc - 1/s0^2,
    m_d = v_d (k_c / var_kc - prior_mean / s0^2). Under the prior, m_d - prior_mean has
    variance s0^2 + v_d; the prior is let go only as far as the data reject it at the
    bounds' nominal coverage (z = :func:`~.uncertainty.z_of`): the narrowest prior variance
    under which the conflict is no surprise beyond z sigma,
    tau^2 = max(s0^2, (m_d - prior_mean)^2 / z^2 - v_d) (continuous: a conflict at the edge
    moves nothing; the plain maximum-likelihood d^2 - v_d let go of a right prior on a
    1-sigma fluctuation, and early in a flight, v_d large, m_d swings with every small move
    of k_c: on real M100 flights the endurance rose in steady flight), and the posterior
    under it is returned:
    variance 1 / (1 / tau^2 + 1 / v_d), mean its weighting of prior_mean and m_d. Data that
    agree with the prior (tau^2 = s0^2): the filter's own (k_c, var_kc); a pack aged far
    beyond s0 that the filter is still learning: nearer (m_d, v_d), the data's own -- the
    estimate moves toward the data and widens together. No data yet (var_kc >= s0^2):
    (k_c, var_kc).

    m_d is an extrapolation, (k_c - prior_mean) / (1 - var_kc / s0^2): with little data
    (var_kc within a few % of s0^2) a small move of k_c -- a linearisation or a model
    mismatch as much as a capacity -- puts it far outside any pack (on a 3 min real M100
    flight k_c 1.008 +/- 0.0498 gave m_d 1.97 +/- 0.56, and the forecast's capacity swung to
    1.25 and back: endurance slope -0.77 -> -2.46). A capacity outside ``scale_range`` (the
    filter's own clip of k_c, capacity_scale_min/max) is no capacity, so the conflict is
    judged with m_d clipped to it: data that cannot place k_c inside the range at the
    bounds' coverage (d^2 / z^2 <= s0^2 + v_d with |d| at most the range) move nothing;
    the posterior is that of the clipped m_d."""
    s0_2 = prior_sigma * prior_sigma
    if not (var_kc > 0.0 and s0_2 > 0.0) or var_kc >= s0_2:
        return k_c, var_kc
    info_d = 1.0 / var_kc - 1.0 / s0_2
    v_d = 1.0 / info_d
    m_d = min(max(v_d * (k_c / var_kc - prior_mean / s0_2), scale_range[0]), scale_range[1])
    z = unc.z_of()
    tau2 = max(s0_2, (m_d - prior_mean) ** 2 / (z * z) - v_d)
    if tau2 <= s0_2:
        return k_c, var_kc
    var = 1.0 / (1.0 / tau2 + info_d)
    return var * (prior_mean / tau2 + m_d * info_d), max(var_kc, var)


def capacity_prior_conflict_var(k_c: float, var_kc: float, prior_sigma: float,
                                prior_mean: float = 1.0, scale_range: tuple[float, float] = (
                                    -math.inf, math.inf)) -> float:
    """The variance of :func:`capacity_prior_conflict`."""
    return capacity_prior_conflict(k_c, var_kc, prior_sigma, prior_mean, scale_range)[1]


def _with_capacity_conflict(f, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, P) with k_c at :func:`capacity_prior_conflict`'s mean and variance, moved and
    widened along k_c's own direction of P (the Gaussian conditional: x + P[:, 3] dk / P33,
    P + lambda P[:, 3] P[3, :] / P33): the states correlated with k_c (the charge u above
    all: the coulombs counted into too large a pack lowered its SOC too little) take their
    share, the covariances stay those of one error."""
    p33 = float(P[3, 3])
    a = getattr(f, "adaptive", None)
    if a is None or not (p33 > 0.0):
        return x, P
    m, v = capacity_prior_conflict(float(x[3]), p33, a.initial_capacity_scale_sigma, 1.0,
                                   (a.capacity_scale_min, a.capacity_scale_max))
    lam = v / p33 - 1.0
    if not (lam > 0.0):
        return x, P
    col = P[:, 3].copy()
    return x + col * (m - float(x[3])) / p33, P + lam * np.outer(col, col) / p33


def battery_estimate_of(f, circuit: BatteryCircuit,
                        capacity_rel_std: float = BatteryEstimate.capacity_rel_std,
                        resistance_rel_std: float = BatteryEstimate.resistance_rel_std
                        ) -> BatteryEstimate:
    """The pack as a filter estimates it, with the uncertainty the filter itself carries
    (the three battery errors and their correlations: :mod:`.uncertainty`, module docstring):

    * an adaptive filter (one with ``endurance_model()``): its aged circuit and charge state;
      sigmas and correlations from its covariance P over (u, k_c, k_r, k_s), the resistance
      error that of the DC resistance (:func:`_dc_resistance_gradient`); the SOC sigma is the
      published one (under a flagged model mismatch larger than P's by a part uncorrelated
      with k_c, k_r: the correlations are scaled so the covariances stay P's);
    * the fixed filter with consider terms (``f.consider.active``): its state on ``circuit``,
      the published SOC sigma, the capacity and resistance sigmas of its consider priors and
      the correlations its consider sensitivity M gives -- the same priors that widened its
      SOC sigma, not a second constant;
    * otherwise (a fixed filter without consider terms) its state and sigma with the given
      ``capacity_rel_std`` / ``resistance_rel_std`` (uncorrelated)."""
    if hasattr(f, "endurance_model"):
        c, x, sig_q = f.endurance_model()
        P0 = np.asarray(f.covariance, dtype=float)
        xf0 = np.asarray(f.state, dtype=float).ravel()
        xf, P = _with_capacity_conflict(f, xf0, P0)
        soc = f.soc
        if xf[3] != xf0[3]:     # the capacity moved toward the data: its circuit and charge
            k_s = float(xf[6]) if xf.size > 6 else float(xf[4])
            c = aged_circuit(f.circuit.params, round(float(xf[3]), 3), round(float(xf[4]), 3),
                             round(k_s, 3))
            soc = f.soc + (xf[0] - xf0[0]) / f.circuit.params.c_max_c
            x = (float(c.charge_at_soc(soc)), float(xf[1]), float(xf[2]))
        p00, p33 = float(P[0, 0]), float(P[3, 3])
        g = _dc_resistance_gradient(f, c, P.shape[0])
        var_r = float(g @ P @ g)                  # (relative DC resistance error)^2
        sig_p0 = sig_q / c.params.c_max_c         # P's SOC sigma
        sig_p = sig_p0 * math.sqrt(p00 / P0[0, 0]) if P0[0, 0] > 0.0 else sig_p0
        # + the SOC a mismatch's voltage moved (the published sigma's excess over P's)
        sig = math.sqrt(sig_p ** 2 + max(f.soc_sigma ** 2 - sig_p0 ** 2, 0.0))
        k = sig_p / sig if sig > 0.0 else 1.0     # that part is uncorrelated with k_c, k_r
        return BatteryEstimate(c, tuple(x), soc, sig, math.sqrt(max(p33, 0.0)) / float(xf[3]),
                               math.sqrt(max(var_r, 0.0)),
                               k * _corr(float(P[0, 3]), p00, p33),
                               k * _corr(float(P[0] @ g), p00, var_r),
                               _corr(float(P[3] @ g), p33, var_r))
    state = tuple(f.charges_c)
    con = getattr(f, "consider", None)
    if con is not None and con.active:
        (m_qr, m_qc), _, _ = con.M
        v_r, v_c = con.v
        var_q = (f.soc_sigma * circuit.params.c_max_c) ** 2
        return BatteryEstimate(circuit, state, f.soc, f.soc_sigma, capacity_rel_sigma_of(f),
                               math.sqrt(v_r), _corr(m_qc * v_c, var_q, v_c),
                               _corr(m_qr * v_r, var_q, v_r), 0.0)
    return BatteryEstimate(circuit, state, f.soc, f.soc_sigma, capacity_rel_std,
                           resistance_rel_std)
