r"""Consider parameters of the fixed-parameter filter (:class:`~.fixed.BatteryEKF`): the
pack's resistance and capacity are taken from battery.yaml and not estimated, but what their
uncertainty does to the SOC is carried into the published sigma (consider covariance
analysis, the "consider" half of a Schmidt-Kalman filter; issue 12).

Consider parameters (relative errors of the configured pack, zero mean, independent)::

    p_r = k_r - 1   (R_i, R_s, R_cp0, R_cp1 x k_r: BatteryParams.aged)
                    1-sigma consider_resistance_rel_std
    p_c = k_c - 1   (q_max, C_max, C_b(SOC) x k_c: same OCV(SOC) curve)
                    1-sigma consider_capacity_rel_std

In the filter's state coordinates (the charges of the configured pack, SOC = s0 + q_b/C_max)
the true process is the kernel's step at the scales (k_c, k_r, k_r) and the terminal voltage
V_p - I R_i k_r, so at p = 0 F_p is the kernel's columns d x_next/d(k_r, k_c)
(:func:`~uav_prop_model.battery.kernel.consider_step_jacobian`, from the same intermediate
terms as F) and H_p = (-I R_i, 0);
so a resistance error dR under load I moves the voltage-implied SOC by about
I dR / (dOCV/dSOC), a capacity error the coulomb count by (charge drawn) dC / C^2.

Linearised, the estimation error is e = e_w + M p: e_w from the noises (covariance P, the
filter's own) and the sensitivity M = d e / d p (3x2) of the filter as it runs, with its own
gain K (the estimate is not changed)::

    predict:  M <- F M + F_p
    update:   g = H M + H_p              (innovation sensitivity, 1x2)
              M <- M - K g               (a gated-out sample leaves M)

and the published covariance is P + M V M^T, V = lambda^2 diag(sigma_r^2, sigma_c^2). The
innovation's variance is likewise S + g V g^T (used by the gate and the NIS monitor). For a
linear model this is the exact error covariance over the prior of p.

Gross mismatch. The priors cover a pack "like" the configured one (tens of % resistance,
~10 % capacity). A pack far outside them (another chemistry, 3-7x the resistance) shows in
the innovations: the NIS monitor (:class:`~.consistency.NisMonitor`, NIS with the consider
variance included) flags "model mismatch", and while it lasts lambda grows e-fold every
``mismatch_inflation_tau_s`` (until the SOC sigma reaches ``mismatch_max_soc_sigma`` or
lambda ``MAX_SCALE``): the sigma widens to the size the innovations show. Once the model
fits again lambda decays back to 1 with ``mismatch_decay_tau_s``.
"""
from __future__ import annotations

import math

__all__ = ["MAX_SCALE", "ConsiderSensitivity"]

MAX_SCALE = 100.0       # largest lambda (multiplier of the consider sigmas) under a mismatch
_ZERO = ((0.0, 0.0), (0.0, 0.0), (0.0, 0.0))


class ConsiderSensitivity:
    """Sensitivity M (3x2) [C] of the filter's error to the consider parameters and their
    variances V = lambda^2 (sigma_r^2, sigma_c^2); see the module docstring."""

    def __init__(self, resistance_rel_std: float, capacity_rel_std: float):
        self.v0 = (float(resistance_rel_std) ** 2, float(capacity_rel_std) ** 2)
        self.active = self.v0[0] > 0.0 or self.v0[1] > 0.0
        self.reset()

    def reset(self) -> None:
        """M = 0 (a fresh start: the initial sigma covers the initial error); lambda = 1."""
        self.M = _ZERO
        self.scale = 1.0
        self.v = self.v0

    def predict(self, F, Fp) -> None:
        """M <- F M + F_p (F 3x3, F_p 3x2 nested tuples)."""
        (a0, b0), (a1, b1), (a2, b2) = self.M
        (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = F
        (q0r, q0c), (q1r, q1c), (q2r, q2c) = Fp
        self.M = ((f00 * a0 + f01 * a1 + f02 * a2 + q0r, f00 * b0 + f01 * b1 + f02 * b2 + q0c),
                  (f10 * a0 + f11 * a1 + f12 * a2 + q1r, f10 * b0 + f11 * b1 + f12 * b2 + q1c),
                  (f20 * a0 + f21 * a1 + f22 * a2 + q2r, f20 * b0 + f21 * b1 + f22 * b2 + q2c))

    def innovation(self, H, hp_r: float) -> tuple[tuple[float, float], float]:
        """(g, g V g^T): the innovation's sensitivity H M + H_p (H_p = (hp_r, 0)) [V] and
        its consider variance [V^2]."""
        M, v = self.M, self.v
        g = (H[0] * M[0][0] + H[1] * M[1][0] + H[2] * M[2][0] + hp_r,
             H[0] * M[0][1] + H[1] * M[1][1] + H[2] * M[2][1])
        return g, g[0] * g[0] * v[0] + g[1] * g[1] * v[1]

    def update(self, K, g) -> None:
        """M <- M - K g after an accepted update with gain K (3,)."""
        (a0, b0), (a1, b1), (a2, b2) = self.M
        g0, g1 = g
        self.M = ((a0 - K[0] * g0, b0 - K[0] * g1), (a1 - K[1] * g0, b1 - K[1] * g1),
                  (a2 - K[2] * g0, b2 - K[2] * g1))

    def qb_var(self) -> float:
        """(M V M^T)_00: the consider variance of q_b [C^2]."""
        m, v = self.M[0], self.v
        return m[0] * m[0] * v[0] + m[1] * m[1] * v[1]

    def covariance(self):
        """M V M^T (3x3 nested tuples) [C^2]."""
        M, v = self.M, self.v
        return tuple(tuple(M[i][0] * M[j][0] * v[0] + M[i][1] * M[j][1] * v[1]
                           for j in range(3)) for i in range(3))

    def as_dict(self) -> dict:
        """What a state file keeps: M [C] and lambda."""
        return {"M": [list(r) for r in self.M], "scale": self.scale}

    def restore(self, d) -> str:
        """Set M and lambda from :meth:`as_dict`; '' when done, else why it was ignored
        (nothing changed)."""
        try:
            M = tuple((float(r[0]), float(r[1])) for r in d["M"])
            lam = float(d["scale"])
        except (TypeError, KeyError, IndexError, ValueError) as exc:
            return f"consider terms malformed ({type(exc).__name__}: {exc})"
        if len(M) != 3 or not all(math.isfinite(v) for r in M for v in r) or \
                not 1.0 <= lam <= MAX_SCALE:
            return "consider terms out of range"
        self.M, self.scale = M, lam
        self.v = (self.v0[0] * lam * lam, self.v0[1] * lam * lam)
        return ""

    def advance(self, mismatch: bool, soc_sigma: float, sigma_cap: float, dt_s: float,
                grow_tau_s: float, decay_tau_s: float) -> None:
        """lambda over dt_s: x e^(dt/grow_tau) while ``mismatch`` (held once ``soc_sigma``
        reaches ``sigma_cap``, at most MAX_SCALE), else x e^(-dt/decay_tau) down to 1."""
        dt, lam = max(dt_s, 0.0), self.scale
        if mismatch:
            new = lam if soc_sigma >= sigma_cap else \
                min(MAX_SCALE, lam * math.exp(dt / grow_tau_s))
        else:
            new = max(1.0, lam * math.exp(-dt / decay_tau_s))
        if new != lam:
            self.scale = new
            self.v = (self.v0[0] * new * new, self.v0[1] * new * new)
