"""Recursive identification: the terms of :mod:`.fit` refined in flight, one observation at a
time (an extended Kalman filter on the term vector).

State: the term vector x (``term_order``) and its covariance P, initialised from the prior
(:class:`~.fit.Term` mean and sigma) or from a saved state (:meth:`RecursiveTerms.set_state`,
e.g. a previous flight's, so a second flight starts calibrated).

* predict (before each observation, ``dt_s`` since the last): P += diag(q_j^2 dt), q_j =
  ``random_walk`` [term unit / sqrt(s)] (a small random walk: the terms may drift slowly);
* update with a measured battery power z [W] at a flight point: h = dP/dx by central
  differences of ``power_w`` (steps 1e-4 of the prior sigmas), S = h P h^T + R, R = sigma^2
  (``measurement_sigma_w`` unless given per call), K = P h^T / S, x += K (z - power_w(x)),
  P = (I - K h) P (I - K h)^T + K R K^T (Joseph form), x clipped to the terms' bounds.

With no random walk and the same noise, the filter over the batch's points ends close to the
batch fit (:func:`~.fit.fit_terms` with ``scale_noise=False``): for a model linear in the
terms it is the same estimate.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from .fit import PowerModel, Term


class RecursiveTerms:
    """EKF on named power-model terms (see module docstring)."""

    def __init__(self, power_w: PowerModel, prior: Mapping[str, Term], *,
                 measurement_sigma_w: float, random_walk: Mapping[str, float] | float = 0.0):
        if not measurement_sigma_w > 0:
            raise ValueError("measurement_sigma_w must be > 0")
        self.power_w = power_w
        self.term_order = list(prior)
        self.prior = dict(prior)
        self.measurement_sigma_w = float(measurement_sigma_w)
        rw = random_walk if isinstance(random_walk, Mapping) else {
            k: float(random_walk) for k in self.term_order}
        self._q2 = np.array([float(rw.get(k, 0.0)) ** 2 for k in self.term_order])
        self._h = 1e-4 * np.array([prior[k].sigma for k in self.term_order])
        self._lo = np.array([prior[k].lower for k in self.term_order])
        self._hi = np.array([prior[k].upper for k in self.term_order])
        self.x = np.array([prior[k].mean for k in self.term_order], dtype=float)
        self.P = np.diag([prior[k].sigma ** 2 for k in self.term_order])
        self.n_updates = 0

    @property
    def terms(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.term_order, self.x)}

    @property
    def sigma(self) -> dict[str, float]:
        return {k: float(math.sqrt(self.P[i, i])) for i, k in enumerate(self.term_order)}

    def predict(self, dt_s: float) -> None:
        if dt_s > 0:
            self.P = self.P + np.diag(self._q2 * dt_s)

    def _gradient(self, point) -> np.ndarray:
        g = np.empty(len(self.x))
        for j, h in enumerate(self._h):
            e = np.zeros(len(self.x))
            e[j] = h
            hi = self.power_w(dict(zip(self.term_order, self.x + e)), point)
            lo = self.power_w(dict(zip(self.term_order, self.x - e)), point)
            g[j] = (hi - lo) / (2.0 * h)
        return g

    def update(self, point: Any, measured_w: float, *, dt_s: float = 0.0,
               sigma_w: float | None = None) -> float:
        """One observation; returns the innovation (measured - predicted) [W]. A non-finite
        measurement is skipped (NaN returned; the predict step still runs)."""
        self.predict(dt_s)
        if not math.isfinite(measured_w):
            return math.nan
        r = (sigma_w if sigma_w is not None else self.measurement_sigma_w) ** 2
        pred = self.power_w(self.terms, point)
        h = self._gradient(point)
        ph = self.P @ h
        s = float(h @ ph) + r
        k = ph / s
        innov = float(measured_w - pred)
        self.x = np.clip(self.x + k * innov, self._lo, self._hi)
        a = np.eye(len(self.x)) - np.outer(k, h)
        self.P = a @ self.P @ a.T + r * np.outer(k, k)
        self.n_updates += 1
        return innov

    def get_state(self) -> dict:
        """Plain-typed state (for a state file): term order, mean, covariance, updates."""
        return {"term_order": list(self.term_order), "mean": [float(v) for v in self.x],
                "covariance": [[float(v) for v in row] for row in self.P],
                "n_updates": self.n_updates}

    def set_state(self, state: Mapping) -> None:
        """Restore :meth:`get_state`'s output; the term order must be this filter's."""
        order = list(state["term_order"])
        if order != self.term_order:
            raise ValueError(f"state terms {order} are not this filter's {self.term_order}")
        x = np.asarray(state["mean"], dtype=float)
        p = np.asarray(state["covariance"], dtype=float)
        if x.shape != self.x.shape or p.shape != self.P.shape or not np.all(np.isfinite(p)):
            raise ValueError("state mean/covariance have the wrong shape or are not finite")
        self.x, self.P = x, 0.5 * (p + p.T)
        self.n_updates = int(state.get("n_updates", 0))
