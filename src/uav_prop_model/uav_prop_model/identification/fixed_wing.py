"""The fixed-wing power model the identification fits, and the small description file it reads.

Model (any fixed-wing, the paper chain's physics with the aircraft's own mass and wing):

    battery power = payload_power_w + max(T V, 0) / propulsive_efficiency - solar_power_w

with T V the thrust power of :meth:`~uav_prop_model.propulsion.aerodynamics.Aircraft.evaluate`
(drag polar CD = cd0 + k_induced (CL - cl_min_drag)^2, weight component of the climb, m dV/dt)
at the point's airspeed, climb rate, density and acceleration. ``propulsive_efficiency`` is
battery-to-thrust power (propeller x motor x ESC, one number); a negative thrust power (a
descent steeper than the glide) draws no propulsion power (the ESC does not regenerate).
``solar_power_w`` (default 0) is power reaching the loads without passing the battery's
current sensor (a solar aircraft's panels: the sensor sees the load less the panels' share).

Description (a YAML mapping; :func:`check_description` states what is required):

    vehicle_type: fixed_wing
    mass_kg: 9.4                  # flying mass
    payload_power_w: 5.0          # avionics and payload, from the battery
    solar_power_w: 100.0          # optional, default 0: unmeasured source (solar panels)
    propulsive_efficiency: 0.5    # battery power -> thrust power
    fixed_wing: {wing_area_m2: 1.5, wingspan_m: 4.3, cd0: 0.04, k_induced: 0.035,
                 cl_min_drag: 0.3}
    uncertainty: {cd0: 0.02, ...} # optional: the prior sigma of a term (default SIGMA_DEFAULT)
    identified: {...}             # written by `uav_prop calibrate` (fit.FitResult.as_dict)

The terms that can be fitted are :data:`TERMS`; their values come from the description's
``fixed_wing`` block or top level.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

from ..propulsion.aerodynamics import Aircraft
from .fit import Term

AERO_TERMS = ("cd0", "k_induced", "cl_min_drag")
TERMS = AERO_TERMS + ("propulsive_efficiency", "payload_power_w", "solar_power_w")
DEFAULT_FIT = ("cd0", "k_induced", "propulsive_efficiency")
# hard bounds of each term (physical range)
BOUNDS = {"cd0": (1e-4, 0.5), "k_induced": (1e-4, 1.0), "cl_min_drag": (-1.0, 1.5),
          "propulsive_efficiency": (0.05, 1.0), "payload_power_w": (0.0, 5000.0),
          "solar_power_w": (0.0, 5000.0)}
# prior sigma when the description gives none: a loose owner's guess, relative to the value
# (absolute for cl_min_drag and the efficiency)
SIGMA_DEFAULT = {"cd0": ("rel", 0.5), "k_induced": ("rel", 0.5), "cl_min_drag": ("abs", 0.2),
                 "propulsive_efficiency": ("abs", 0.15), "payload_power_w": ("rel", 0.5),
                 "solar_power_w": ("abs", 50.0)}
FIXED_WING_KEYS = ("wing_area_m2", "wingspan_m", "cd0", "k_induced", "cl_min_drag")


class DescriptionError(ValueError):
    """A description file that is not usable (the message names the key)."""


def check_description(desc: Mapping) -> None:
    if desc.get("vehicle_type", "fixed_wing") != "fixed_wing":
        raise DescriptionError(f"vehicle_type {desc.get('vehicle_type')!r}: only fixed_wing "
                               "has a power model here")
    fw = desc.get("fixed_wing")
    if not isinstance(fw, Mapping):
        raise DescriptionError("missing the fixed_wing: block (" + ", ".join(FIXED_WING_KEYS)
                               + ")")
    missing = [k for k in FIXED_WING_KEYS if k not in fw]
    missing += [k for k in ("mass_kg", "payload_power_w", "propulsive_efficiency")
                if k not in desc]
    if missing:
        raise DescriptionError(f"missing key(s): {', '.join(missing)}")


def term_values(desc: Mapping, identified: bool = False) -> dict[str, float]:
    """Every term's value in the description (``identified=True``: the identified block's
    values replace the described ones)."""
    check_description(desc)
    fw = desc["fixed_wing"]
    out = {k: float(fw[k]) for k in AERO_TERMS}
    out["propulsive_efficiency"] = float(desc["propulsive_efficiency"])
    out["payload_power_w"] = float(desc["payload_power_w"])
    out["solar_power_w"] = float(desc.get("solar_power_w", 0.0))
    if identified and desc.get("identified"):
        for k, t in desc["identified"].get("terms", {}).items():
            out[k] = float(t["value"])
    return out


def aircraft_from_description(desc: Mapping, base: Aircraft | None = None) -> Aircraft:
    """The paper chain's :class:`Aircraft` (``base``, default config/aircraft.yaml's) with the
    description's mass and wing; mass as flown = ``mass_kg`` (no extra battery or payload)."""
    check_description(desc)
    fw = desc["fixed_wing"]
    base = base if base is not None else Aircraft.from_yaml()
    s, b = float(fw["wing_area_m2"]), float(fw["wingspan_m"])
    return dataclasses.replace(
        base, wingspan_m=b, wing_area_m2=s, aspect_ratio=b * b / s,
        empty_mass_kg=float(desc["mass_kg"]), battery_mass_extra_kg=0.0, payload_mass_kg=0.0,
        payload_power_w=float(desc["payload_power_w"]), cd0=float(fw["cd0"]),
        k_induced=float(fw["k_induced"]), cl_min_drag=float(fw["cl_min_drag"]))


def prior_from_description(desc: Mapping, terms=DEFAULT_FIT) -> dict[str, Term]:
    """The prior of the ``terms`` to fit: the described value, the ``uncertainty`` sigma (or
    :data:`SIGMA_DEFAULT`), :data:`BOUNDS`."""
    values = term_values(desc)
    unc = desc.get("uncertainty") or {}
    out = {}
    for k in terms:
        if k not in TERMS:
            raise DescriptionError(f"unknown term {k!r} (terms: {', '.join(TERMS)})")
        kind, s = SIGMA_DEFAULT[k]
        sigma = float(unc[k]) if k in unc else (s * abs(values[k]) if kind == "rel" else s)
        lo, hi = BOUNDS[k]
        out[k] = Term(values[k], sigma, lo, hi)
    return out


class FixedWingPower:
    """``power_w(terms, point)`` of the module docstring; terms not given take the
    description's values."""

    def __init__(self, aircraft: Aircraft, propulsive_efficiency: float,
                 solar_power_w: float = 0.0):
        self.aircraft = aircraft
        self.defaults = {k: getattr(aircraft, k) for k in AERO_TERMS}
        self.defaults["propulsive_efficiency"] = float(propulsive_efficiency)
        self.defaults["payload_power_w"] = aircraft.payload_power_w
        self.defaults["solar_power_w"] = float(solar_power_w)

    @classmethod
    def from_description(cls, desc: Mapping, base: Aircraft | None = None) -> "FixedWingPower":
        return cls(aircraft_from_description(desc, base), float(desc["propulsive_efficiency"]),
                   float(desc.get("solar_power_w", 0.0)))

    def thrust_power_w(self, terms: Mapping[str, float], point: Any) -> float:
        aero = {k: float(terms[k]) for k in AERO_TERMS if k in terms}
        ac = dataclasses.replace(self.aircraft, **aero) if aero else self.aircraft
        v = float(point.airspeed_mps)
        climb = min(max(float(point.climb_rate_mps), -0.9 * v), 0.9 * v)
        ap = ac.evaluate(v, climb, float(point.air_density_kgpm3),
                         float(getattr(point, "accel_mps2", 0.0)))
        return ap.thrust_power_w

    def __call__(self, terms: Mapping[str, float], point: Any) -> float:
        t = {**self.defaults, **terms}
        tv = self.thrust_power_w(t, point)
        return (t["payload_power_w"] + max(tv, 0.0) / t["propulsive_efficiency"]
                - t["solar_power_w"])


def relative_errors(model, terms: Mapping[str, float], points) -> list[float]:
    """(model - measured) / measured power of each point (``point.power_w``)."""
    return [(model(terms, p) - p.power_w) / p.power_w if p.power_w else math.nan
            for p in points]
