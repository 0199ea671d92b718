"""Batch identification: named uncertain terms of any power model fitted to measured power.

The caller gives ``power_w(terms: dict[str, float], point) -> predicted battery power [W]``,
the points (e.g. :class:`~.segments.Segment`), their measured power and its standard
deviation, and a prior per term (:class:`Term`: the owner's description, mean and sigma).
:func:`fit_terms` minimises (scipy.optimize.least_squares, trust-region reflective, within the
terms' bounds)

    sum_i ((P_i - power_w(x, point_i)) / s_i)^2  +  sum_j ((x_j - mean_j) / sigma_j)^2

i.e. the prior enters as one pseudo-observation per term, so a term the data do not excite
stays at its prior mean with its prior sigma instead of running away.

Noise: ``s_i`` = the stated sigma. When the weighted data residuals say the noise is larger
(s2 = sum(r_i^2) / (n - p_eff) > 1, p_eff = the terms' effective number from the data, the
trace of the data's share of the information), every ``s_i`` is multiplied by sqrt(s2) and
the fit repeated (a few passes, until s2 stops changing): the stated noise is a floor, the
model error seen in the residuals is added when it exceeds it. Covariance = (J^T J)^-1 at the
solution, J the Jacobian of all weighted residuals (data with the final noise, and prior).

Result (:class:`FitResult`): the terms, their sigma and covariance (``term_order``), the
residuals per point (measured - model) [W], their RMS [W], relative error = RMS / mean
measured power, the noise scale sqrt(s2) used, number of points and the logs they came from.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

PowerModel = Callable[[Mapping[str, float], Any], float]


@dataclass(frozen=True)
class Term:
    """Prior of one uncertain term: mean, sigma (> 0) and hard bounds (in its own unit)."""

    mean: float
    sigma: float
    lower: float = -math.inf
    upper: float = math.inf

    def __post_init__(self):
        if not (self.sigma > 0.0 and math.isfinite(self.sigma)):
            raise ValueError(f"prior sigma must be finite and > 0, got {self.sigma!r}")
        if not self.lower <= self.mean <= self.upper:
            raise ValueError(f"prior mean {self.mean!r} outside [{self.lower}, {self.upper}]")


@dataclass
class FitResult:
    term_order: list[str]
    values: np.ndarray
    covariance: np.ndarray
    residuals_w: np.ndarray
    measured_w: np.ndarray
    noise_scale: float
    logs: list[str] = field(default_factory=list)

    @property
    def terms(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.term_order, self.values)}

    @property
    def sigma(self) -> dict[str, float]:
        return {k: float(math.sqrt(max(self.covariance[i, i], 0.0)))
                for i, k in enumerate(self.term_order)}

    @property
    def n_segments(self) -> int:
        return int(len(self.residuals_w))

    @property
    def residual_rms_w(self) -> float:
        return float(np.sqrt(np.mean(self.residuals_w ** 2))) if self.n_segments else math.nan

    @property
    def relative_error(self) -> float:
        return self.residual_rms_w / float(np.mean(np.abs(self.measured_w)))

    def as_dict(self) -> dict:
        """The ``identified:`` block of an aircraft file (plain types)."""
        return {"terms": {k: {"value": self.terms[k], "sigma": self.sigma[k]}
                          for k in self.term_order},
                "term_order": list(self.term_order),
                "covariance": [[float(x) for x in row] for row in self.covariance],
                "residual_rms_w": self.residual_rms_w,
                "relative_error": self.relative_error, "noise_scale": self.noise_scale,
                "segments": self.n_segments, "logs": list(self.logs)}


def _weighted(power_w, names, points, measured, sigma, prior_mean, prior_sigma):
    def fun(x):
        terms = dict(zip(names, x))
        pred = np.array([power_w(terms, p) for p in points], dtype=float)
        return np.concatenate(((measured - pred) / sigma, (x - prior_mean) / prior_sigma))
    return fun


def _solve(fun, x0, lo, hi, scale):
    from scipy.optimize import least_squares    # 0.25 s: not for `uav_prop calibrate --help`
    x0 = np.clip(x0, lo + 1e-12 * scale, hi - 1e-12 * scale)
    res = least_squares(fun, x0, bounds=(lo, hi), x_scale=scale, method="trf",
                        xtol=1e-10, ftol=1e-10, gtol=1e-10)
    return res.x, res.jac


def fit_terms(power_w: PowerModel, points: Sequence[Any], measured_w: Sequence[float],
              sigma_w: Sequence[float] | float, prior: Mapping[str, Term], *,
              logs: Sequence[str] = (), scale_noise: bool = True,
              max_passes: int = 6) -> FitResult:
    """Fit the terms of ``prior`` (see module docstring). ``sigma_w``: the measurement's
    standard deviation per point [W] (or one for all); ``scale_noise=False`` keeps it as
    stated (no inflation from the residuals)."""
    names = list(prior)
    n = len(points)
    if n == 0:
        raise ValueError("no points to fit")
    measured = np.asarray(measured_w, dtype=float)
    sig0 = np.broadcast_to(np.asarray(sigma_w, dtype=float), (n,)).copy()
    if not (np.all(sig0 > 0) and np.all(np.isfinite(sig0)) and np.all(np.isfinite(measured))):
        raise ValueError("measured power and its sigma must be finite, sigma > 0")
    mu = np.array([prior[k].mean for k in names])
    sp = np.array([prior[k].sigma for k in names])
    lo = np.array([prior[k].lower for k in names])
    hi = np.array([prior[k].upper for k in names])
    x, scale = mu.copy(), 1.0
    for _ in range(max_passes):
        fun = _weighted(power_w, names, points, measured, sig0 * scale, mu, sp)
        x, jac = _solve(fun, x, lo, hi, sp)
        r = fun(x)[:n]
        jd = jac[:n]
        info = jd.T @ jd + np.diag(1.0 / sp ** 2)
        p_eff = float(np.trace(np.linalg.solve(info, jd.T @ jd)))
        s2 = float(np.sum(r ** 2) / max(n - p_eff, 1.0))
        if not scale_noise or s2 <= 1.0 + 1e-3:
            break
        scale *= math.sqrt(s2)
    fun = _weighted(power_w, names, points, measured, sig0 * scale, mu, sp)
    jac = _jacobian(fun, x, sp)
    cov = np.linalg.pinv(jac.T @ jac)
    terms = dict(zip(names, x))
    resid = measured - np.array([power_w(terms, p) for p in points], dtype=float)
    return FitResult(names, x, cov, resid, measured, scale, sorted(set(logs)))


def _jacobian(fun, x, scale):
    """Central-difference Jacobian of ``fun`` at ``x`` (steps 1e-4 of each term's scale)."""
    cols = []
    for j in range(len(x)):
        h = 1e-4 * scale[j]
        e = np.zeros(len(x))
        e[j] = h
        cols.append((fun(x + e) - fun(x - e)) / (2.0 * h))
    return np.column_stack(cols)


def fit_segments(power_w: PowerModel, segments: Sequence[Any], prior: Mapping[str, Term], *,
                 model_sigma_w: float = 0.0, model_rel_sigma: float = 0.1,
                 min_sigma_w: float = 1e-3, **kwargs) -> FitResult:
    """:func:`fit_terms` on :class:`~.segments.Segment` s: measured = ``power_w``, sigma =
    hypot(``power_sem_w``, ``model_sigma_w``, ``model_rel_sigma`` x ``power_w``) (floored at
    ``min_sigma_w``): the mean's sampling error and the stated model error per segment (a
    fraction of the power: a steady-state model is not exact on a real window)."""
    meas = [s.power_w for s in segments]
    sig = [max(math.sqrt(s.power_sem_w ** 2 + model_sigma_w ** 2
                         + (model_rel_sigma * s.power_w) ** 2), min_sigma_w)
           for s in segments]
    return fit_terms(power_w, segments, meas, sig, prior,
                     logs=[getattr(s, "log", "") for s in segments], **kwargs)


# ---- what the vehicle-type models and the checks share --------------------------------------
def prior_terms(values: Mapping[str, float], uncertainty: Mapping[str, float], terms,
                sigma_default: Mapping[str, tuple[str, float]],
                bounds: Mapping[str, tuple[float, float]], clamp: bool = False
                ) -> dict[str, Term]:
    """The prior of ``terms``: each described value in ``values``, its sigma the file's
    ``uncertainty`` or ``sigma_default`` (``("rel", s)``: s x |value|, ``("abs", s)``: s),
    its ``bounds``; ``clamp``: the value held inside its bounds (a sentinel value such as a
    multirotor's figure of merit 0). The caller has checked the names."""
    out = {}
    for k in terms:
        kind, s = sigma_default[k]
        sigma = float(uncertainty[k]) if k in uncertainty else \
            (s * abs(values[k]) if kind == "rel" else s)
        lo, hi = bounds[k]
        out[k] = Term(min(max(values[k], lo), hi) if clamp else values[k], sigma, lo, hi)
    return out


def window_errors(power_w: PowerModel, terms: Mapping[str, float], windows) -> dict:
    """The model's power at ``terms`` against the measured ``power_w`` of each window (a
    held-out check): predictions, relative errors, their mean |.| and mean, and the energy's
    relative error."""
    pred = np.array([power_w(terms, w) for w in windows])
    meas = np.array([w.power_w for w in windows])
    rel = (pred - meas) / meas
    return {"predicted_w": pred.tolist(), "relative": rel.tolist(),
            "mean_abs_relative": float(np.mean(np.abs(rel))),
            "mean_relative": float(np.mean(rel)),
            "energy_relative": float((pred.sum() - meas.sum()) / meas.sum())}


def term_lines(res: FitResult, prior: Mapping[str, Term]) -> list[str]:
    """The report lines of a fit: each term described -> fitted, with sigmas, and the
    residual."""
    lines = ["term: described +/- sigma -> fitted +/- sigma"]
    lines += [f"  {k}: {prior[k].mean:.4g} +/- {prior[k].sigma:.2g} -> "
              f"{res.terms[k]:.4g} +/- {res.sigma[k]:.2g}" for k in res.term_order]
    lines.append(f"fit residual RMS {res.residual_rms_w:.1f} W ({res.relative_error:.1%} of "
                 f"the mean power), noise scale {res.noise_scale:.2f}")
    return lines
