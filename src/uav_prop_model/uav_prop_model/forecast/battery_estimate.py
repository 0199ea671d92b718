"""The pack as a filter estimates it, for the forecasts (ROS-free): circuit, charge state and
the sigmas and correlations of its charge, capacity and resistance errors
(:class:`~.uncertainty.Sources` takes them as one covariance)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..battery.circuit import BatteryCircuit
from . import uncertainty as unc

__all__ = ["BatteryEstimate", "battery_estimate_of", "capacity_rel_sigma_of"]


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
    ``default`` (the node's ``capacity_rel_std``)."""
    if hasattr(f, "endurance_model"):
        return math.sqrt(max(float(f.covariance[3, 3]), 0.0)) / f.capacity_scale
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
        P = np.asarray(f.covariance, dtype=float)
        p00, p33 = float(P[0, 0]), float(P[3, 3])
        g = _dc_resistance_gradient(f, c, P.shape[0])
        var_r = float(g @ P @ g)                  # (relative DC resistance error)^2
        sig_p = sig_q / c.params.c_max_c          # P's SOC sigma
        sig = max(f.soc_sigma, sig_p)             # + the SOC a mismatch's voltage moved
        k = sig_p / sig if sig > 0.0 else 1.0     # that part is uncorrelated with k_c, k_r
        return BatteryEstimate(c, tuple(x), f.soc, sig, capacity_rel_sigma_of(f),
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
