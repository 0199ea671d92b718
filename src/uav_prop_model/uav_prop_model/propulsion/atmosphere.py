"""International Standard Atmosphere (ISA), troposphere only.

Altitude convention: ``altitude_m`` is the *geopotential* altitude above mean sea level in
metres, which for the ISA troposphere is identical to the *pressure altitude* (the altitude at
which the ISA pressure equals the actual pressure). For the altitudes flown here (< 11 km,
in practice < 400 m) geometric and geopotential altitude differ by less than 0.01 %
(h_geopotential = R_E h / (R_E + h), 400 m -> 399.97 m), so the difference is ignored and a
geometric altitude can be passed directly.

Troposphere (0 <= h <= 11 000 m), ISA sea-level values T0 = 288.15 K, p0 = 101 325 Pa,
rho0 = 1.225 kg/m^3, lapse rate L = 0.0065 K/m, g0 = 9.80665 m/s^2, R = 287.05287 J/(kg K):

    T(h)   = T0 - L h                                   [K]
    p(h)   = p0 (T / T0) ^ (g0 / (R L))                 [Pa]
    rho(h) = p / (R T) = rho0 (T / T0) ^ (g0/(R L) - 1) [kg/m^3]

An optional ISA temperature offset ``delta_t_k`` (ISA+dT day) shifts temperature at constant
pressure (pressure-altitude convention), so density = p(h) / (R (T(h)+dT)).

Altitudes below -500 m or above 11 000 m raise ValueError (the troposphere model does not
apply there; the UAV of this project flies up to ~1000 ft).
"""
from __future__ import annotations

from dataclasses import dataclass

T0_K = 288.15
P0_PA = 101_325.0
RHO0_KGPM3 = 1.225
LAPSE_KPM = 0.0065
G0_MPS2 = 9.80665
R_AIR_JPKGK = 287.05287
_EXP = G0_MPS2 / (R_AIR_JPKGK * LAPSE_KPM)  # 5.25588
H_MIN_M = -500.0
H_MAX_M = 11_000.0
FT_TO_M = 0.3048


@dataclass(frozen=True)
class AtmospherePoint:
    altitude_m: float
    temperature_k: float
    pressure_pa: float
    density_kgpm3: float


def _check(altitude_m: float) -> None:
    if not (H_MIN_M <= altitude_m <= H_MAX_M):
        raise ValueError(f"altitude {altitude_m!r} m outside ISA troposphere "
                         f"[{H_MIN_M:g}, {H_MAX_M:g}] m")


def temperature_k(altitude_m: float, delta_t_k: float = 0.0) -> float:
    """ISA temperature T = T0 - L h (+ dT) in K at altitude (m, above MSL)."""
    _check(altitude_m)
    return T0_K - LAPSE_KPM * altitude_m + delta_t_k


def pressure_pa(altitude_m: float) -> float:
    """ISA static pressure p = p0 (T/T0)^(g0/(R L)) in Pa at (pressure) altitude in m."""
    _check(altitude_m)
    return P0_PA * ((T0_K - LAPSE_KPM * altitude_m) / T0_K) ** _EXP


def gas_density_kgpm3(pressure_pa: float, temperature_k: float) -> float:
    """Dry-air density rho = p / (R T) [kg/m^3] of a pressure [Pa] and a temperature [K]
    (the ideal gas law; the ISA's and a barometer's)."""
    return pressure_pa / (R_AIR_JPKGK * temperature_k)


def density_kgpm3(altitude_m: float, delta_t_k: float = 0.0) -> float:
    """ISA air density [kg/m^3] at altitude (m, above MSL): :func:`gas_density_kgpm3` of the
    ISA pressure and temperature (+ dT)."""
    _check(altitude_m)
    t_isa = T0_K - LAPSE_KPM * altitude_m
    p = P0_PA * (t_isa / T0_K) ** _EXP
    return gas_density_kgpm3(p, t_isa + delta_t_k)


def state(altitude_m: float, delta_t_k: float = 0.0) -> AtmospherePoint:
    """Temperature, pressure and density at altitude (m above MSL, ISA troposphere)."""
    t = temperature_k(altitude_m, delta_t_k)
    p = pressure_pa(altitude_m)
    return AtmospherePoint(altitude_m, t, p, gas_density_kgpm3(p, t))
