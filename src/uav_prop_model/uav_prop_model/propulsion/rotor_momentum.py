"""Momentum theory of a lifting rotor in hover, climb and forward flight (the equations the
multirotor chain, :mod:`.rotorcraft`, uses; one home each).

References: J. G. Leishman, *Principles of Helicopter Aerodynamics*, 2nd ed., Cambridge
2006, ch. 2 (hover and axial flight, figure of merit) and ch. 5 (forward flight: Glauert's
induced velocity, the power components); W. Johnson, *Helicopter Theory*, 1980, sec. 4.1.

    v_h  = sqrt(T / (2 rho A))                          hover induced velocity
    P_h  = T v_h = T^1.5 / sqrt(2 rho A)                 ideal hover power
    FM   = P_h / P_hover                                 figure of merit
    v_i  = v_h^2 / sqrt(V_p^2 + (V_n + v_i)^2)           Glauert, V_n through the disk
                                                         (climb and tilt), V_p in its plane
    P    = kappa T v_i + T V_n + P_0 (1 + K mu^2)        shaft power: induced, parasite +
                                                         climb (T V_n), profile
    mu   = V_p / (Omega R),  K = 4.65                    profile-power growth (Leishman
                                                         ch. 5; Bramwell's 4.65)
"""
from __future__ import annotations

import math

__all__ = ["hover_induced_velocity_mps", "ideal_hover_power_w", "induced_velocity_mps",
           "in_vortex_ring_state", "PROFILE_GROWTH_K", "DEFAULT_INDUCED_POWER_FACTOR"]

PROFILE_GROWTH_K = 4.65
DEFAULT_INDUCED_POWER_FACTOR = 1.15     # kappa, non-uniform inflow and tip loss (Leishman ch. 3)
_BISECT_ITER = 60
_MARCH_STEPS = 200


def hover_induced_velocity_mps(thrust_n: float, density_kgpm3: float, area_m2: float) -> float:
    """v_h = sqrt(T / (2 rho A)) (T >= 0)."""
    return math.sqrt(max(thrust_n, 0.0) / (2.0 * density_kgpm3 * area_m2))


def ideal_hover_power_w(thrust_n: float, density_kgpm3: float, area_m2: float) -> float:
    """P_h = T^1.5 / sqrt(2 rho A) = T v_h."""
    return thrust_n * hover_induced_velocity_mps(thrust_n, density_kgpm3, area_m2)


def _glauert_residual(v: float, v_h: float, v_n: float, v_p: float) -> float:
    return v * math.sqrt(v_p * v_p + (v_n + v) ** 2) - v_h * v_h


def induced_velocity_mps(v_h: float, v_n: float, v_p: float) -> float:
    """The induced velocity v_i >= 0 solving Glauert's equation (module docstring).

    V_n >= 0 (climb, or the forward tilt in level flight): the residual v sqrt(V_p^2 +
    (V_n + v)^2) - v_h^2 rises monotonically with v, its one root lies in (0, v_h]: bisection.
    V_n < 0 (descent): the residual can have several roots; the smallest positive one is taken
    (the working state, and in a fast descent the windmill-brake state), found by marching up
    from 0 and bisecting the first sign change. Momentum theory is not valid in the vortex ring
    state (:func:`in_vortex_ring_state`); the root is then only an estimate."""
    if v_h <= 0.0:
        return 0.0
    lo, hi = 0.0, v_h
    if v_n < 0.0:
        step = (abs(v_n) + 2.0 * v_h) / _MARCH_STEPS
        hi = step
        while _glauert_residual(hi, v_h, v_n, v_p) < 0.0 and hi < abs(v_n) + 3.0 * v_h:
            lo, hi = hi, hi + step
    for _ in range(_BISECT_ITER):
        mid = 0.5 * (lo + hi)
        if _glauert_residual(mid, v_h, v_n, v_p) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def in_vortex_ring_state(v_h: float, v_n: float, v_p: float) -> bool:
    """Approximate vortex-ring region (Leishman ch. 2/5: descent at -2 < V_n/v_h < -0.25 with
    little edgewise speed, |V_p| < v_h), where momentum theory does not hold."""
    return v_h > 0.0 and -2.0 < v_n / v_h < -0.25 and abs(v_p) < v_h
