"""The circuit's discrete step and terminal voltage with their Jacobians (plain floats), for
the filters: the state transition F, the measurement row H and the consider sensitivities
to the resistance and capacity scales (:mod:`.ekf`), and the same for the adaptive filter's
augmented state (:mod:`.ekf_adaptive`). The only copy of these equations."""
from __future__ import annotations

import math

import numpy as np

from .circuit import BatteryCircuit


def _h_row(c: BatteryCircuit, qb: float, qcp: float, qcs: float):
    """(V_p, H_0, H_1, H_2) at the state."""
    cmax = c._cmax
    s = c._soc_off + qb / cmax
    cb = c._cb(s)
    dcb = c._dcb(s)
    ec = math.exp(c._ccp2 * s)
    ccp = c._ccp0 + c._ccp1 * ec
    dccp = c._ccp1 * c._ccp2 * ec
    vp = qb / cb - qcp / ccp - qcs / c._cs
    h0 = 1.0 / cb - qb * dcb / (cb * cb * cmax) + qcp * dccp / (ccp * ccp * cmax)
    return vp, h0, -1.0 / ccp, -1.0 / c._cs


def _tau_p_and_slope(c: BatteryCircuit, s: float) -> tuple[float, float]:
    """(tau_p, dtau_p/dSOC) [s]: tau_p = R_cp(SOC) C_cp(SOC) (eqs. 3, 4) and its slope."""
    er = math.exp(c._rcp2 * s)
    rcp = c._rcp0 + c._rcp1 * er
    ec = math.exp(c._ccp2 * s)
    ccp = c._ccp0 + c._ccp1 * ec
    return rcp * ccp, c._rcp1 * c._rcp2 * er * ccp + rcp * c._ccp1 * c._ccp2 * ec


def _step_jac(c: BatteryCircuit, qb: float, qcp: float, qcs: float, cur: float, dt: float):
    """Next state (3 floats), F (3x3 nested tuples), G (3 floats) and F_p (3x2: d/dp of the
    next state for the consider parameters p = (k_r - 1, k_c - 1), see
    :mod:`uav_prop_model.filters.consider`); see the module docstring."""
    cmax = c._cmax
    vp, h0, h1, h2 = _h_row(c, qb, qcp, qcs)
    irp = 1.0 / c._rp
    g0, g1, g2 = h0 * irp, h1 * irp, h2 * irp
    ib = cur + vp * irp
    sm = c._soc_off + qb / cmax - 0.5 * ib * dt / cmax
    taup, dtaup = _tau_p_and_slope(c, sm)
    ap = math.exp(-dt / taup)
    bp = (1.0 - ap) * taup
    taus = c._tau_s
    as_ = math.exp(-dt / taus)
    bs = (1.0 - as_) * taus
    dq_dtau = qcp * ap * dt / (taup * taup) + ib * (1.0 - ap - ap * dt / taup)
    kk = dq_dtau * dtaup / cmax  # d q_cp+ / d(s_m * C_max)
    hdt = 0.5 * dt
    xn = (qb - ib * dt, ap * qcp + bp * ib, as_ * qcs + bs * ib)
    F = ((1.0 - dt * g0, -dt * g1, -dt * g2),
         (bp * g0 + kk * (1.0 - hdt * g0), ap + bp * g1 - kk * hdt * g1, bp * g2 - kk * hdt * g2),
         (bs * g0, bs * g1, as_ + bs * g2))
    G = (-dt, bp - kk * hdt, bs)
    dqs_dtau = qcs * as_ * dt / (taus * taus) + ib * (1.0 - as_ - as_ * dt / taus)
    ibdt = ib * dt
    Fp = ((0.0, ibdt), (dq_dtau * taup, kk * 0.5 * ibdt), (dqs_dtau * taus, 0.0))
    return xn, F, G, Fp


def step_and_jacobians(circuit: BatteryCircuit, x, current_a: float, dt_s: float):
    """(x_next, F, G) as numpy arrays: f(x, I, dt), df/dx (3x3), df/dI (3,)."""
    xn, F, G, _ = _step_jac(circuit, float(x[0]), float(x[1]), float(x[2]), float(current_a),
                            float(dt_s))
    return np.array(xn), np.array(F), np.array(G)


def consider_jacobians(circuit: BatteryCircuit, x, current_a: float, dt_s: float):
    """(F_p, H_p): d f/dp (3x2) [C] and d V_t/dp (2,) [V] for the consider parameters
    p = (k_r - 1, k_c - 1) at p = 0 (:mod:`uav_prop_model.filters.consider`)."""
    *_, Fp = _step_jac(circuit, float(x[0]), float(x[1]), float(x[2]), float(current_a),
                       float(dt_s))
    return np.array(Fp), np.array([-float(current_a) * circuit._ri, 0.0])


def measurement_jacobian(circuit: BatteryCircuit, x) -> np.ndarray:
    """H = dV_t/dx (1x3) [V/C]; independent of the current."""
    _, h0, h1, h2 = _h_row(circuit, float(x[0]), float(x[1]), float(x[2]))
    return np.array([[h0, h1, h2]])


def _iterated_linearization(c: BatteryCircuit, x0, P, z: float, cur: float, R: float,
                            n_iter: int):
    """Linearisation point of the (iterated) EKF update.

    Returns (nu0, S0, x_i, H_i, hlin): the prior innovation and its variance (used for
    gating and NIS), the final linearisation point x_i, H at x_i, and the linearised
    prediction hlin = h(x_i) + H_i (x0 - x_i) so that the update is x0 + K (z - hlin).
    Gauss-Newton: x_{i+1} = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)); stops after
    ``n_iter`` linearisations or when q_b moves less than 1e-9 C_max.
    """
    ri = c._ri
    tol = 1e-9 * c._cmax
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = P
    a0, a1, a2 = x0
    xi = x0
    b0, b1, b2 = x0
    nu0 = S0 = 0.0
    for it in range(n_iter):
        vp, h0, h1, h2 = _h_row(c, b0, b1, b2)
        hlin = vp - cur * ri + h0 * (a0 - b0) + h1 * (a1 - b1) + h2 * (a2 - b2)
        nu = z - hlin
        p0 = p00 * h0 + p01 * h1 + p02 * h2
        p1 = p10 * h0 + p11 * h1 + p12 * h2
        p2 = p20 * h0 + p21 * h1 + p22 * h2
        S = h0 * p0 + h1 * p1 + h2 * p2 + R
        if it == 0:
            nu0, S0 = nu, S
        if it == n_iter - 1:
            break
        n0 = a0 + p0 / S * nu
        if abs(n0 - b0) < tol:
            break
        b0, b1, b2 = n0, a1 + p1 / S * nu, a2 + p2 / S * nu
        xi = (b0, b1, b2)
    return nu0, S0, xi, (h0, h1, h2), hlin


# ---- the adaptive filter's augmented model (battery.ekf_adaptive: u, q_cp, q_cs, k_c, k_r, b_v, k_s)
def adaptive_measurement(c: BatteryCircuit, x, current_a: float):
    """(h, H): predicted terminal voltage [V] and dh/dx (7,) for the augmented state."""
    u, qcp, qcs, kc, kr, bv, ks = np.asarray(x, dtype=float).tolist()   # plain floats
    vp, h0, h1, h2 = _h_row(c, u, qcp, qcs)
    h = vp - current_a * kr * c._ri + bv
    return h, np.array([h0, h1, h2, 0.0, -current_a * c._ri, 1.0, 0.0])


def adaptive_step_and_jacobians(c: BatteryCircuit, x, current_a: float, dt_s: float):
    """(x_next (7,), F (7x7), G (7,)) of one exponential step of the aged circuit; see the
    docstring of :mod:`uav_prop_model.filters.adaptive`."""
    u, qcp, qcs, kc, kr, bv, ks = np.asarray(x, dtype=float).tolist()   # plain floats
    cur, dt = float(current_a), float(dt_s)
    cmax = c._cmax
    vp, h0, h1, h2 = _h_row(c, u, qcp, qcs)
    irp = 1.0 / c._rp
    g0, g1, g2 = h0 * irp, h1 * irp, h2 * irp          # g = di_b/dx (plain floats: hot path)
    ib = cur + vp * irp
    kcm = kc * cmax
    sm = c._soc_off + u / cmax - 0.5 * ib * dt / kcm
    hk = -0.5 * dt / kcm
    dsm0, dsm1, dsm2 = hk * g0 + 1.0 / cmax, hk * g1, hk * g2
    dsm3 = 0.5 * dt * ib / (kc * kcm)
    t_p, dt_p = _tau_p_and_slope(c, sm)
    taup = kr * t_p
    ap = math.exp(-dt / taup)
    bp = (1.0 - ap) * taup
    t_s = c._tau_s
    taus = ks * t_s                                      # the slow pair: R_s x k_s, C_s
    as_ = math.exp(-dt / taus)
    bs = (1.0 - as_) * taus
    d_p = qcp * ap * dt / (taup * taup) + ib * (1.0 - ap - ap * dt / taup)
    d_s = qcs * as_ * dt / (taus * taus) + ib * (1.0 - as_ - as_ * dt / taus)
    kd = kr * dt_p * d_p                                 # d_p x dtau_p/dx = kd x ds_m/dx
    xn = np.array([u - ib * dt / kc, ap * qcp + bp * ib, as_ * qcs + bs * ib, kc, kr, bv, ks])
    dk = dt / kc
    F = np.array([
        [1.0 - dk * g0, -dk * g1, -dk * g2, ib * dt / (kc * kc), 0.0, 0.0, 0.0],
        [bp * g0 + kd * dsm0, ap + bp * g1 + kd * dsm1, bp * g2 + kd * dsm2, kd * dsm3,
         d_p * t_p, 0.0, 0.0],
        [bs * g0, bs * g1, as_ + bs * g2, 0.0, 0.0, 0.0, d_s * t_s],
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]])
    G = np.array([-dt / kc, bp - d_p * kr * dt_p * 0.5 * dt / kcm, bs, 0.0, 0.0, 0.0, 0.0])
    return xn, F, G
