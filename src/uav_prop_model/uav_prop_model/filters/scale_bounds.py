"""The adaptive filter's learnt scales within their bounds: projected along the covariance.

k_c, k_r and k_s (:mod:`.adaptive`) are kept within [min, max] (``AdaptiveConfig``'s
``capacity_scale_min/max``, ``resistance_scale_min/max``). An update that leaves a scale
outside is not clipped in that one state: the update also moved the states correlated with it
(the SOC, the bias, the other scales) by what the scale's change needed to fit the voltage,
and a clip of the scale alone keeps that part. At constant current k_r trades with the SOC and
b_v (the same loaded voltage), so a lone clip left the SOC moved for a resistance the filter
then did not have; every further update repeated it and, at the next load step, the voltage
the clipped resistances could not explain went into b_v and k_c (a nominal pack started 30
SOC points off: k_c 0.97 -> 1.5 and "usable capacity 1.41x the nameplate", test_adaptive_bounds).

Instead the estimate is projected onto the active bounds (the estimate-projection method of
the constrained Kalman filter, D. Simon, IET Control Theory Appl. 4(8), 2010):
x <- x + P D^T (D P D^T)^-1 (d - D x), D selecting the scales outside, d their bounds; the
correlated states move with the scale. P is left as it is (the projected covariance is
smaller; keeping P is the conservative choice, and it lets the scale leave the bound again).

A scale whose learnt value is not evidence (k_c learnt from a suspect voltage, k_r and k_s from
a voltage without sag) goes back to its prior instead (:func:`restore_scale_prior`).
"""
from __future__ import annotations

import numpy as np

__all__ = ["project_onto_bounds", "restore_scale_prior"]


def project_onto_bounds(x: np.ndarray, P: np.ndarray, bounds) -> tuple:
    """Project the state ``x`` (n x 1, in place) onto the bounds ``bounds`` ((index, lo, hi),
    ...) of the states outside them, along ``P`` (see the module docstring); returns the
    indices that were outside (empty: nothing done)."""
    idx, target = [], []
    for i, lo, hi in bounds:
        v = float(x[i, 0])
        if not lo <= v <= hi:
            idx.append(i)
            target.append(min(max(v, lo), hi))
    if idx:
        d = [t - float(x[i, 0]) for i, t in zip(idx, target)]
        if len(idx) == 1:       # (D P D^T)^-1 d by hand for one or two scales: a numpy
            w = [d[0] / float(P[idx[0], idx[0]])]    # solve on 2x2 was ~45 us per update
        elif len(idx) == 2:
            a, b, c = (float(P[idx[0], idx[0]]), float(P[idx[0], idx[1]]),
                       float(P[idx[1], idx[1]]))
            det = a * c - b * b
            w = [(c * d[0] - b * d[1]) / det, (a * d[1] - b * d[0]) / det]
        else:
            w = np.linalg.solve(P[np.ix_(idx, idx)], np.array(d)).tolist()
        for i, wi in zip(idx, w):
            x[:, 0] += P[:, i] * wi
        x[idx, 0] = target        # exactly at the bound (the solve's rounding)
    return tuple(idx)


def restore_scale_prior(kf, k: int, sigma: float) -> None:
    """State ``k`` (a scale) of filterpy filter ``kf`` back to its prior 1 +/- ``sigma``,
    uncorrelated with the rest (P stays positive semi-definite: the rest's block is a
    principal submatrix of P)."""
    kf.x[k, 0] = 1.0
    kf.P[k, :] = 0.0
    kf.P[:, k] = 0.0
    kf.P[k, k] = sigma * sigma
