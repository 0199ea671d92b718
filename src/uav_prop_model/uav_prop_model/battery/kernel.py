r"""The circuit's discrete step and its Jacobians on plain floats: the one kernel of the
simulator (:meth:`BatteryCircuit.step_scalar <.circuit.BatteryCircuit.step_scalar>`), the
fixed filter (:mod:`uav_prop_model.filters.fixed`, with the consider sensitivities of
:mod:`uav_prop_model.filters.consider`) and the adaptive filter
(:mod:`uav_prop_model.filters.adaptive`), whose capacity, resistance and slow-pair scales
k_c, k_r, k_s are arguments here (1 = the configured pack).

The step
--------
The circuit's dynamics (:func:`derivatives`, with the equations of :mod:`.circuit`) are
dq_b/dt = -i_b, dq_cp/dt = i_b - q_cp/(R_cp C_cp), dq_cs/dt = i_b - q_cs/(R_s C_s). The
exponential integrator (:func:`_exponential_step`) freezes the branch current i_b at its
start-of-step value and the SOC-dependent R_cp, C_cp at the mid-step SOC
s_m = s - i_b dt/(2 k_c C_max); then::

    u+    = u - i_b dt / k_c
    q_cp+ = a_p q_cp + b_p i_b,   a_p = exp(-dt/tau_p), b_p = (1 - a_p) tau_p
    q_cs+ = a_s q_cs + b_s i_b,   a_s = exp(-dt/tau_s), b_s = (1 - a_s) tau_s
    tau_p = k_r R_cp(s_m) C_cp(s_m),  tau_s = k_s R_s C_s

u is the charge on C_b of the unaged-equivalent pack (q_b = k_c u; at k_c = 1 it is q_b) and
SOC = s0 + u/C_max. The step is unconditionally stable (0 < a < 1) for any dt and exact for
the RC pairs when the current is constant, so it serves from 1 ms to tens of seconds.

Jacobians (:func:`scaled_step_jacobians`)
-----------------------------------------
Primes are d/ds; H = (H0, H1, H2) = dV_p/d(u, q_cp, q_cs) (:func:`node_voltage_gradient`)::

    H0 = 1/C_b - u C_b'/(C_b^2 C_max) + q_cp C_cp'/(C_cp^2 C_max),  H1 = -1/C_cp,  H2 = -1/C_s
    g = di_b/dx = H / R_p
    ds_m/du = 1/C_max - dt g_u/(2 k_c C_max),  ds_m/dq_cp,cs = -dt g/(2 k_c C_max),
    ds_m/dk_c = dt i_b/(2 k_c^2 C_max)
    dtau_p/dx = k_r T'(s_m) ds_m/dx (T = R_cp C_cp, T' = R_cp' C_cp + R_cp C_cp'),
    dtau_p/dk_r = T(s_m),  dtau_s/dk_s = R_s C_s
    D_p = dq_cp+/dtau_p = q_cp a_p dt/tau_p^2 + i_b (1 - a_p - a_p dt/tau_p)   (D_s alike)
    du+/dx = e_u - dt g/k_c,  du+/dk_c = i_b dt/k_c^2
    dq_cp+/dx = a_p e_cp + b_p g + D_p dtau_p/dx,  dq_cs+/dx = a_s e_cs + b_s g + D_s dtau_s/dx
    G = df/dI = (-dt/k_c, b_p - D_p k_r T'(s_m) dt/(2 k_c C_max), b_s)

The measurement is V_t = V_p - I k_r R_i (+ the adaptive filter's bias b_v), so its row is
(H0, H1, H2) and dV_t/dk_r = -I R_i. All are checked against central finite differences in
``test/test_battery_ekf.py`` and ``test/test_battery_ekf_adaptive.py``.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .circuit import BatteryCircuit

# the adaptive filter's iterated update re-linearises only a step that moves the measurement
# gradient by at least this much (relative; :func:`adaptive_iterated_linearization`)
ITERATE_MIN_SLOPE_CHANGE = 0.01


def node_voltage_gradient(c: "BatteryCircuit", qb: float, qcp: float, qcs: float):
    """(V_p, H0, H1, H2): the node voltage (:meth:`.circuit.BatteryCircuit.node_voltage_of_v`)
    of the charges [C] and its gradient in them [V/C] (module docstring)."""
    cmax = c.capacity_c
    s = c.soc_at_charge(qb)
    cb = c.storage_capacitance_f(s)
    dcb = c.storage_capacitance_slope_f(s)
    ccp = c.polarization_capacitance_f(s)
    dccp = c.polarization_capacitance_slope_f(s)
    vp = c.node_voltage_of_v(qb, qcp, qcs, cb, ccp)
    h0 = 1.0 / cb - qb * dcb / (cb * cb * cmax) + qcp * dccp / (ccp * ccp * cmax)
    return vp, h0, -1.0 / ccp, -1.0 / c.c_s_f


def _exponential_step(c: "BatteryCircuit", s: float, u: float, qcp: float, qcs: float,
                      ib: float, dt: float, kc: float, kr: float, ks: float, jacobian: bool):
    """The exponential step with i_b frozen (module docstring) from the charges at SOC ``s``
    (eq. 5 of ``u``): the next charges (x_next) alone, or with ``jacobian`` with the
    intermediates the Jacobians need, (x_next, T, T', tau_p, a_p, b_p, tau_s, a_s, b_s)."""
    sm = s - 0.5 * ib * dt / (kc * c.capacity_c)
    t_p = c.polarization_time_constant_s(sm)
    taup = kr * t_p
    ap = math.exp(-dt / taup)
    bp = (1.0 - ap) * taup
    taus = ks * c.tau_s_s                    # the slow pair: R_s x k_s, C_s
    as_ = math.exp(-dt / taus)
    bs = (1.0 - as_) * taus
    xn = (u - ib * dt / kc, ap * qcp + bp * ib, as_ * qcs + bs * ib)
    if not jacobian:
        return xn
    return xn, t_p, c.polarization_time_constant_slope_s(sm), taup, ap, bp, taus, as_, bs


def derivatives(c: "BatteryCircuit", x, current_a: float) -> np.ndarray:
    """dx/dt [C/s] of the circuit's dynamics (module docstring) at the state ``x`` and
    ``current_a`` [A]: what :func:`_exponential_step` integrates."""
    qb, qcp, qcs = float(x[0]), float(x[1]), float(x[2])
    s = c.soc_at_charge(qb)
    ib = c.branch_current_a(current_a, c.node_voltage_v(qb, qcp, qcs))
    return np.array([-ib, ib - qcp / c.polarization_capacitance_f(s) /
                     c.polarization_resistance_ohm(s), ib - qcs / c.c_s_f / c.r_s_ohm])


def step_charges(c: "BatteryCircuit", qb: float, qcp: float, qcs: float, current_a: float,
                 dt_s: float) -> tuple[float, float, float]:
    """The charges (q_b, q_cp, q_cs) [C] after ``dt_s`` [s] at constant ``current_a`` [A]
    (the configured pack: k_c = k_r = k_s = 1): the exponential step (module docstring) with
    SOC (eq. 5), C_b (eq. 2), C_cp (eq. 3) and R_cp (eq. 4) of :mod:`.circuit`;
    :meth:`.circuit.BatteryCircuit.step_scalar` is this function."""
    s = c.soc_at_charge(qb)
    vp = c.node_voltage_of_v(qb, qcp, qcs, c.storage_capacitance_f(s),
                             c.polarization_capacitance_f(s))
    return _exponential_step(c, s, qb, qcp, qcs, c.branch_current_a(current_a, vp), dt_s,
                             1.0, 1.0, 1.0, False)


def step_charges_at_node(c: "BatteryCircuit", qb: float, qcp: float, qcs: float, vp: float,
                         current_a: float, dt_s: float) -> tuple[float, float, float]:
    """:func:`step_charges` given the node voltage ``vp`` [V] of the charges
    (:meth:`.circuit.BatteryCircuit.node_voltage_v`), for callers that already hold it."""
    return _exponential_step(c, c.soc_at_charge(qb), qb, qcp, qcs,
                             c.branch_current_a(current_a, vp), dt_s, 1.0, 1.0, 1.0, False)


def scaled_step_jacobians(c: "BatteryCircuit", u: float, qcp: float, qcs: float,
                          current_a: float, dt_s: float, kc: float = 1.0, kr: float = 1.0,
                          ks: float = 1.0):
    """(x_next, F, G, F_k) of one step of the pack with scales (k_c, k_r, k_s): the next
    charges (3 floats), F = d x_next/d(u, q_cp, q_cs) (3x3 nested tuples), G = d x_next/dI
    (3 floats) and F_k = d x_next/d(k_c, k_r, k_s) (3x3); module docstring."""
    vp, h0, h1, h2 = node_voltage_gradient(c, u, qcp, qcs)
    irp = 1.0 / c.r_p_ohm
    g0, g1, g2 = h0 * irp, h1 * irp, h2 * irp          # g = di_b/dx (plain floats: hot path)
    ib = c.branch_current_a(current_a, vp)
    xn, t_p, t_p_slope, taup, ap, bp, taus, as_, bs = _exponential_step(
        c, c.soc_at_charge(u), u, qcp, qcs, ib, dt_s, kc, kr, ks, True)
    cmax = c.capacity_c
    kcm = kc * cmax
    hk = -0.5 * dt_s / kcm
    dsm0, dsm1, dsm2 = hk * g0 + 1.0 / cmax, hk * g1, hk * g2
    dsm3 = 0.5 * dt_s * ib / (kc * kcm)
    d_p = qcp * ap * dt_s / (taup * taup) + ib * (1.0 - ap - ap * dt_s / taup)
    d_s = qcs * as_ * dt_s / (taus * taus) + ib * (1.0 - as_ - as_ * dt_s / taus)
    kd = kr * t_p_slope * d_p                      # d_p x dtau_p/dx = kd x ds_m/dx
    dk = dt_s / kc
    F = ((1.0 - dk * g0, -dk * g1, -dk * g2),
         (bp * g0 + kd * dsm0, ap + bp * g1 + kd * dsm1, bp * g2 + kd * dsm2),
         (bs * g0, bs * g1, as_ + bs * g2))
    G = (-dt_s / kc, bp - d_p * kr * t_p_slope * 0.5 * dt_s / kcm, bs)
    Fk = ((ib * dt_s / (kc * kc), 0.0, 0.0),
          (kd * dsm3, d_p * t_p, 0.0),
          (0.0, 0.0, d_s * c.tau_s_s))
    return xn, F, G, Fk


# ---- the fixed filter's model: x = (q_b, q_cp, q_cs) -------------------------------------------
def consider_step_jacobian(Fk) -> tuple:
    """F_p (3x2): d x_next/dp for the fixed filter's consider parameters p = (k_r - 1, k_c - 1)
    (:mod:`uav_prop_model.filters.consider`; k_r scales every resistance, R_s too) of the
    scales' columns F_k of :func:`scaled_step_jacobians`."""
    return ((Fk[0][1], Fk[0][0]), (Fk[1][1], Fk[1][0]), (Fk[2][2], Fk[2][0]))


def step_and_jacobians(circuit: "BatteryCircuit", x, current_a: float, dt_s: float):
    """(x_next, F, G) as numpy arrays: f(x, I, dt), df/dx (3x3), df/dI (3,)."""
    xn, F, G, _ = scaled_step_jacobians(circuit, float(x[0]), float(x[1]), float(x[2]),
                                        float(current_a), float(dt_s))
    return np.array(xn), np.array(F), np.array(G)


def consider_jacobians(circuit: "BatteryCircuit", x, current_a: float, dt_s: float):
    """(F_p, H_p): d f/dp (3x2) [C] and d V_t/dp (2,) [V] for the consider parameters
    p = (k_r - 1, k_c - 1) at p = 0 (:mod:`uav_prop_model.filters.consider`)."""
    *_, Fk = scaled_step_jacobians(circuit, float(x[0]), float(x[1]), float(x[2]),
                                   float(current_a), float(dt_s))
    return np.array(consider_step_jacobian(Fk)), \
        np.array([-float(current_a) * circuit.r_i_ohm, 0.0])


def measurement_jacobian(circuit: "BatteryCircuit", x) -> np.ndarray:
    """H = dV_t/dx (1x3) [V/C]; independent of the current."""
    _, h0, h1, h2 = node_voltage_gradient(circuit, float(x[0]), float(x[1]), float(x[2]))
    return np.array([[h0, h1, h2]])


def iterated_linearization(c: "BatteryCircuit", x0, P, z: float, current_a: float, R: float,
                           n_iter: int):
    """Linearisation point of the fixed filter's (iterated) EKF update.

    Returns (nu0, S0, x_i, H_i, hlin): the prior innovation and its variance (used for
    gating and NIS), the final linearisation point x_i, H at x_i, and the linearised
    prediction hlin = h(x_i) + H_i (x0 - x_i) so that the update is x0 + K (z - hlin).
    Gauss-Newton: x_{i+1} = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)); stops after
    ``n_iter`` linearisations or when q_b moves less than 1e-9 C_max.
    """
    tol = 1e-9 * c.capacity_c
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = P
    a0, a1, a2 = x0
    xi = x0
    b0, b1, b2 = x0
    nu0 = S0 = 0.0
    for it in range(n_iter):
        vp, h0, h1, h2 = node_voltage_gradient(c, b0, b1, b2)
        hlin = c.terminal_voltage_of_node_v(vp, current_a) + h0 * (a0 - b0) + h1 * (a1 - b1) + \
            h2 * (a2 - b2)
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


# ---- the adaptive filter's augmented model: x = (u, q_cp, q_cs, k_c, k_r, b_v, k_s) ------------
def adaptive_measurement(c: "BatteryCircuit", x, current_a: float):
    """(h, H): predicted terminal voltage V_t + b_v [V] and dh/dx (7,) for the augmented
    state."""
    u, qcp, qcs, kc, kr, bv, ks = np.asarray(x, dtype=float).tolist()   # plain floats
    vp, h0, h1, h2 = node_voltage_gradient(c, u, qcp, qcs)
    h = c.terminal_voltage_of_node_v(vp, current_a, kr) + bv
    return h, np.array([h0, h1, h2, 0.0, -current_a * c.r_i_ohm, 1.0, 0.0])


def adaptive_voltage(c: "BatteryCircuit", x, current_a: float) -> float:
    """h of :func:`adaptive_measurement` alone (the same floats; ``x``: 7 floats)."""
    u, qcp, qcs, _, kr, bv, _ = x
    return c.terminal_voltage_of_node_v(c.node_voltage_v(u, qcp, qcs), current_a, kr) + bv


def joseph_scalar_update(P0: np.ndarray, H: np.ndarray, nu: float, R: float, x0: np.ndarray,
                         held=()):
    """(x, P, K) of a scalar measurement's update in Joseph form about the prior (x0, P0):
    K = P0 H / (H P0 H^T + R) with the gains of the indices ``held`` set to 0, x = x0 + K nu,
    P = A P0 A^T + R K K^T (A = I - K H) expanded as P0 - K PH^T - PH K^T + S K K^T (the
    outer products as broadcasts). (filterpy's generic update does the same for a vector
    measurement: it inverts the 1x1 S with scipy.linalg.inv and deep-copies z, two thirds of
    its time.)"""
    PH = P0 @ H
    S = float(H @ PH) + R
    K = PH / S
    for i in held:
        K[i] = 0.0
    return x0 + K * nu, P0 + K[:, None] * (S * K - PH) - PH[:, None] * K, K


def adaptive_step_rows(c: "BatteryCircuit", x, current_a: float, dt_s: float):
    """(x_next (7 floats), the top three rows of F (3 x 7 nested tuples), G's first three) of
    one step of the aged circuit from the plain floats ``x`` (:func:`scaled_step_jacobians`;
    F's last four rows are the identity: the scales and the bias are random walks, G's last
    four entries are 0)."""
    u, qcp, qcs, kc, kr, bv, ks = x
    xn, F, G, Fk = scaled_step_jacobians(c, u, qcp, qcs, current_a, dt_s, kc, kr, ks)
    (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = F
    (k00, k01, k02), (k10, k11, k12), (k20, k21, k22) = Fk
    return (*xn, kc, kr, bv, ks), ((f00, f01, f02, k00, k01, 0.0, k02),
                                   (f10, f11, f12, k10, k11, 0.0, k12),
                                   (f20, f21, f22, k20, k21, 0.0, k22)), G


def adaptive_step_and_jacobians(c: "BatteryCircuit", x, current_a: float, dt_s: float):
    """(x_next (7,), F (7x7), G (7,)) of one step of the aged circuit
    (:func:`adaptive_step_rows` as arrays)."""
    xn, rows, G = adaptive_step_rows(c, np.asarray(x, dtype=float).tolist(), float(current_a),
                                     float(dt_s))
    Fa = np.eye(7)
    Fa[:3] = rows
    return np.array(xn), Fa, np.array([*G, 0.0, 0.0, 0.0, 0.0])


def adaptive_iterated_linearization(c: "BatteryCircuit", x0, Pl, PH, S: float, nu: float,
                                    h: float, h_row, z: float, current_a: float, R: float,
                                    n_iter: int):
    """(H, hlin) of the adaptive filter's iterated (Gauss-Newton) update, as
    :func:`iterated_linearization` for the augmented state: from the prior x0 (7 floats),
    P (nested lists), P H, S, the innovation ``nu``, the prediction ``h`` and its row
    ``h_row`` = (H0, H1, H2, dh/dk_r) at x0, re-linearise at
    x_i = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)) up to ``n_iter`` linearisations (or until u
    moves less than 1e-9 C_max); the OCV curve bends enough that a plain update overshoots a
    30-point SOC error and turns overconfident. The final update is about the last point x_l:
    hlin = h(x_l) + H_l (x0 - x_l).

    A step that changes the gradient (H0, H1, H2) by less than ``ITERATE_MIN_SLOPE_CHANGE``
    (relative) is the plain update, about x0: there is no linearisation error worth correcting,
    and the iterate's gradient would depend on this sample's noise, so its gain would be
    correlated with the innovation it multiplies -- a drift along the SOC-bias ridge
    proportional to the noise variance (docs/adaptive_filter.md: 4 SOC points at 4 sigma near
    the knee with 10 mV of white voltage noise)."""
    h0, h1, h2, h4 = h_row
    H, hlin = (h0, h1, h2, 0.0, h4, 1.0, 0.0), h
    xi = [a + p / S * nu for a, p in zip(x0, PH)]
    tol = 1e-9 * c.capacity_c
    rel = ITERATE_MIN_SLOPE_CHANGE     # compared without dividing: a flat OCV (h0 = 0) iterates
    for it in range(n_iter - 1):
        vp, g0, g1, g2 = node_voltage_gradient(c, xi[0], xi[1], xi[2])
        if it == 0 and abs(g0 - h0) < rel * abs(h0) and abs(g1 - h1) < rel * abs(h1) \
                and abs(g2 - h2) < rel * abs(h2):
            break
        hi = c.terminal_voltage_of_node_v(vp, current_a, xi[4]) + xi[5]
        PHi = [r[0] * g0 + r[1] * g1 + r[2] * g2 + r[4] * h4 + r[5] for r in Pl]
        Si = g0 * PHi[0] + g1 * PHi[1] + g2 * PHi[2] + h4 * PHi[4] + PHi[5] + R
        lin = hi + g0 * (x0[0] - xi[0]) + g1 * (x0[1] - xi[1]) + g2 * (x0[2] - xi[2]) \
            + h4 * (x0[4] - xi[4]) + (x0[5] - xi[5])
        e = z - lin
        xn = [a + p / Si * e for a, p in zip(x0, PHi)]
        H, hlin = (g0, g1, g2, 0.0, h4, 1.0, 0.0), lin
        done = abs(xn[0] - xi[0]) < tol
        xi = xn
        if done:
            break
    return H, hlin
