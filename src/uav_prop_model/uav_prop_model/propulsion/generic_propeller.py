"""A propeller from its diameter and pitch alone, when no measured table is named: blade-
element momentum theory (BEMT) at a stated blade geometry, tabulated once as CT(J), CP(J)
and then used exactly like a measured table (:class:`.propeller.Propeller`: the same
coefficient curves, J extrapolation, rpm solve and flags).

Stated geometry (an aircraft file's ``propeller: {diameter_m: D, pitch_m: P}``):

* planform: the chord distribution c/R(r/R) of the APC 11x7 Thin Electric measured by UIUC
  (``data/propellers/apce_11x7/apce_11x7_geom.txt``), scaled to D -- a typical hobby
  planform (solidity ~0.1); ``blade_count`` 2;
* twist: a constant geometric pitch, beta(r) = atan(P / (2 pi r)) (the nominal pitch of
  the name "13x4.5" is taken as the helix of the blade's chord line);
* section: thin cambered low-Reynolds airfoil (Re ~ 1e5), ASSUMPTION: lift slope
  a = 0.85 * 2 pi /rad, zero-lift angle -3 deg, CL_max 1.1 (held beyond stall), drag
  CD = 0.02 + 0.03 (CL - 0.3)^2 (+ 1.5 sin^2 of the angle beyond stall).

BEMT, per annulus of radius r, width dr (axial induction only: swirl is neglected,
Glauert's a' ~ 0 for lightly loaded propellers; Prandtl tip loss F):

    blade element:  dT = 1/2 rho W^2 B c (CL cos(phi) - CD sin(phi)) dr
                    dQ = 1/2 rho W^2 B c (CL sin(phi) + CD cos(phi)) r dr
    momentum:       dT = 4 pi r rho (V + v) v F dr
    phi = atan((V + v) / (Omega r)),  W^2 = (V + v)^2 + (Omega r)^2,  alpha = beta - phi
    F = 2/pi acos(exp(-B (R - r) / (2 r sin(phi))))

solved for the induced velocity v by bisection per annulus (v = 0 where the element gives
no thrust at all), integrated by the trapezoid rule, with CT = T/(rho n^2 D^4),
CP = 2 pi Q/(rho n^3 D^5) on J = 0, 0.02, ... up to the first J of zero thrust. The model
has no Reynolds-number effect: the coefficients are the same at every rpm.

Expected accuracy: compared with the UIUC measurements of the APC 11x7E (test_rotorcraft):
static CT within ~15 %, CP within ~25 %, the zero-thrust J within ~15 %; for another
propeller family (carbon multirotor props, wide blades) expect +/-20-30 % on power at a
thrust. The operating points say so: regime 'generic_model' (inside the computed J range) or
'j_extrapolated' beyond it.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..config import ConfigError, data_dir
from ..params import Param, REQUIRED
from .propeller import Propeller, PropellerPoint

__all__ = ["GenericPropeller", "GENERIC_PROPELLER_PARAMS", "bemt_coefficients"]

GENERIC_PROPELLER_PARAMS = {
    "diameter_m": Param(REQUIRED, "propeller diameter D", "m", 0.05, 2.0),
    "pitch_m": Param(REQUIRED, "geometric pitch P (advance per turn of the blade helix)",
                     "m", 0.01, 3.0),
    "blade_count": Param(2, "number of blades B", "-", 2, 6),
    "rpm_min": Param(500.0, "lowest allowed operating speed (ESC idle)", "rpm", 50.0, 50000.0),
    "rpm_max": Param(0.0, "highest allowed operating speed; 0 = APC's thin-electric limit "
                     "150000 / D[in]", "rpm", 0.0, 50000.0),
}
PLANFORM_FILE = "propellers/apce_11x7/apce_11x7_geom.txt"
LIFT_SLOPE_PER_RAD = 0.85 * 2.0 * math.pi
ALPHA_ZERO_LIFT_RAD = math.radians(-3.0)
CL_MAX = 1.1
CD_MIN, CD_K, CL_MIN_DRAG = 0.02, 0.03, 0.3
CD_STALL = 1.5
J_STEP_GENERIC = 0.02
N_STATIONS = 40


def _planform() -> tuple[np.ndarray, np.ndarray]:
    """(r/R, c/R) of the stated planform (module docstring)."""
    path = data_dir() / PLANFORM_FILE
    try:
        rows = np.loadtxt(path, skiprows=1)
    except OSError as exc:
        raise ConfigError(f"generic propeller: planform file {path} unreadable: {exc}")
    x = np.linspace(rows[0, 0], 1.0, N_STATIONS)
    return x, np.interp(x, rows[:, 0], rows[:, 1])


def _section(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CL, CD of the stated airfoil at angle of attack alpha [rad]."""
    cl_lin = LIFT_SLOPE_PER_RAD * (alpha - ALPHA_ZERO_LIFT_RAD)
    cl = np.clip(cl_lin, -0.6 * CL_MAX, CL_MAX)
    beyond = np.maximum(np.abs(cl_lin) - np.abs(cl), 0.0) / LIFT_SLOPE_PER_RAD
    cd = CD_MIN + CD_K * (cl - CL_MIN_DRAG) ** 2 + CD_STALL * np.sin(beyond) ** 2
    return cl, cd


def _element_loads(v, V, omega_r, beta, chord, blades, r, radius):
    """Blade-element thrust and torque per unit span, momentum thrust, at induced v."""
    phi = np.arctan2(V + v, omega_r)
    w2 = (V + v) ** 2 + omega_r ** 2
    cl, cd = _section(beta - phi)
    q = 0.5 * w2 * blades * chord            # rho = 1
    dt = q * (cl * np.cos(phi) - cd * np.sin(phi))
    dq = q * (cl * np.sin(phi) + cd * np.cos(phi)) * r
    s = np.maximum(np.sin(phi), 1e-6)
    f = 2.0 / math.pi * np.arccos(np.clip(np.exp(-blades * (radius - r) / (2.0 * r * s)),
                                          0.0, 1.0))
    dt_mom = 4.0 * math.pi * r * (V + v) * v * np.maximum(f, 1e-3)
    return dt, dq, dt_mom


def bemt_coefficients(diameter_m: float, pitch_m: float, blade_count: int,
                      advance_ratio: float) -> tuple[float, float]:
    """(CT, CP) of the stated geometry at advance ratio J (module docstring)."""
    x, c_r = _planform()
    radius = 0.5                                   # D = 1, n = 1 rev/s, rho = 1
    r = x * radius
    chord = c_r * radius
    beta = np.arctan(pitch_m / diameter_m / (math.pi * x))
    omega_r = 2.0 * math.pi * r
    V = float(advance_ratio)
    lo = np.zeros_like(r)
    hi = np.full_like(r, 2.0 * math.pi * radius)
    dt0, _, _ = _element_loads(lo, V, omega_r, beta, chord, blade_count, r, radius)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        dt, _, dm = _element_loads(mid, V, omega_r, beta, chord, blade_count, r, radius)
        up = dt > dm
        lo = np.where(up, mid, lo)
        hi = np.where(up, hi, mid)
    v = np.where(dt0 > 0.0, 0.5 * (lo + hi), 0.0)
    dt, dq, _ = _element_loads(v, V, omega_r, beta, chord, blade_count, r, radius)
    thrust = float(np.trapezoid(dt, r))
    torque = float(np.trapezoid(dq, r))
    return thrust, 2.0 * math.pi * torque


class GenericPropeller(Propeller):
    """A :class:`.propeller.Propeller` whose table is the BEMT of the stated geometry."""

    @classmethod
    def from_geometry(cls, diameter_m: float, pitch_m: float, blade_count: int = 2,
                      rpm_min: float = 500.0, rpm_max: float = 0.0) -> "GenericPropeller":
        js, cts, cps = [], [], []
        j = 0.0
        while j < 3.0 * pitch_m / diameter_m + 0.5:
            ct, cp = bemt_coefficients(diameter_m, pitch_m, int(blade_count), j)
            js.append(round(j, 3)), cts.append(ct), cps.append(cp)
            if ct <= 0.0 and len(js) >= 4:
                break
            j += J_STEP_GENERIC
        if rpm_max <= 0.0:
            rpm_max = 150000.0 / (diameter_m / 0.0254)
        if not rpm_min < rpm_max:
            raise ConfigError(f"generic propeller: rpm_min {rpm_min:g} must be below "
                              f"rpm_max {rpm_max:g}")
        ja = np.asarray(js)
        name = f"generic_{diameter_m / 0.0254:.1f}x{pitch_m / 0.0254:.1f}in_bemt"
        prop = cls(name, diameter_m, rpm_min, rpm_max, [0.5 * (rpm_min + rpm_max)],
                   [(ja, np.asarray(cts))], [(ja, np.asarray(cps))], (rpm_min, rpm_max))
        prop.pitch_m = float(pitch_m)
        return prop

    def _point(self, rpm: float, v: float, rho: float, saturated: bool,
               regime: str | None) -> PropellerPoint:
        p = super()._point(rpm, v, rho, saturated, regime)
        if p.regime in ("measured", "rpm_extrapolated"):
            return replace(p, regime="generic_model", rpm_extrapolated=False)
        return p
