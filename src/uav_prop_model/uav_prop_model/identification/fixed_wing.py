"""The fixed-wing power the identification fits: the efficiency chain of an aircraft file.

The model is :meth:`uav_prop_model.propulsion.efficiency_chain.EfficiencyChain.battery_power_w`
of the aircraft's thrust power (one home of the equation; this module only maps the fit's
term names onto the chain and a segment onto a flight condition):

    battery power = max(T V, 0) / efficiency + payload_power_w - solar_power_w

An aircraft file (:mod:`uav_prop_model.aircraft_file`) with ``vehicle_type: fixed_wing``, an
``airframe`` and a ``propulsion: {efficiency}`` section is what it reads; the terms that can
be fitted are :data:`TERMS` (the names of ``identified.terms``, mapped onto the sections by
:data:`uav_prop_model.aircraft_file.IDENTIFIED_KEYS`), their prior the **described** values
(identified terms not applied) with the file's ``uncertainty`` sigma (default
:data:`SIGMA_DEFAULT`) and :data:`BOUNDS`.

A segment's climb rate is clamped to +/-0.9 V (a 10 s mean steeper than that is a manoeuvre,
not a flight condition the point-mass polar describes).
"""
from __future__ import annotations

from typing import Any, Mapping

from ..aircraft_file import IDENTIFIED_KEYS, AircraftFile
from ..propulsion.efficiency_chain import EfficiencyChain
from .fit import Term, prior_terms

# hard bounds of each term (physical range)
BOUNDS = {"cd0": (1e-4, 0.5), "k_induced": (1e-4, 1.0), "cl_min_drag": (-1.0, 1.5),
          "propulsive_efficiency": (0.05, 1.0), "payload_power_w": (0.0, 5000.0),
          "solar_power_w": (0.0, 5000.0)}
TERMS = tuple(BOUNDS)           # a fixed-wing's of IDENTIFIED_KEYS
AERO_TERMS = tuple(k for k in TERMS if IDENTIFIED_KEYS[k][0] == "airframe")
DEFAULT_FIT = ("cd0", "k_induced", "propulsive_efficiency")
# prior sigma when the file gives none: a loose owner's guess, relative to the value
# (absolute for cl_min_drag, the efficiency and the solar power)
SIGMA_DEFAULT = {"cd0": ("rel", 0.5), "k_induced": ("rel", 0.5), "cl_min_drag": ("abs", 0.2),
                 "propulsive_efficiency": ("abs", 0.15), "payload_power_w": ("rel", 0.5),
                 "solar_power_w": ("abs", 50.0)}


class DescriptionError(ValueError):
    """An aircraft file the fixed-wing identification cannot use (the message says why)."""


def check_aircraft(af: AircraftFile) -> None:
    if af.vehicle_type != "fixed_wing":
        raise DescriptionError(f"{af.path}: vehicle_type {af.vehicle_type!r}: the "
                               "fixed-wing identification needs a fixed-wing")
    if not af.has("propulsion") or not af.has("airframe"):
        raise DescriptionError(f"{af.path}: calibrating a fixed-wing needs its airframe: and "
                               "propulsion: {efficiency} sections (a propeller/motor/ESC "
                               "chain is not calibrated yet)")


def term_values(af: AircraftFile, identified: bool = False) -> dict[str, float]:
    """Every term's value in the file (``identified``: the identified terms applied)."""
    check_aircraft(af)
    chain = EfficiencyChain.from_aircraft(af) if identified else described_chain(af)
    return chain_terms(chain)


def chain_terms(chain: EfficiencyChain) -> dict[str, float]:
    out = {k: float(getattr(chain.aircraft, IDENTIFIED_KEYS[k][1])) for k in AERO_TERMS}
    out["propulsive_efficiency"] = chain.efficiency
    out["solar_power_w"] = chain.solar_power_w
    return out


def described_chain(af: AircraftFile) -> EfficiencyChain:
    """The chain of the file's described values (its identified terms not applied)."""
    chain = EfficiencyChain.from_aircraft(af)
    described = {**af.section("airframe", identified=False),
                 **af.section("propulsion", identified=False)}
    back = {IDENTIFIED_KEYS[k][1]: described[IDENTIFIED_KEYS[k][1]]
            for k in TERMS if IDENTIFIED_KEYS[k][1] in described}
    return chain.with_terms(**{k: float(v) for k, v in back.items()})


def prior_from_aircraft(af: AircraftFile, terms=DEFAULT_FIT) -> dict[str, Term]:
    """The prior of the ``terms`` to fit: the described value, the ``uncertainty`` sigma (or
    :data:`SIGMA_DEFAULT`), :data:`BOUNDS`."""
    bad = [k for k in terms if k not in TERMS]
    if bad:
        raise DescriptionError(f"unknown term {bad[0]!r} (terms: {', '.join(TERMS)})")
    return prior_terms(term_values(af), af.data.get("uncertainty") or {}, terms,
                       SIGMA_DEFAULT, BOUNDS)


class FixedWingPower:
    """``power_w(terms, point)``: the chain's battery power at the point with the fitted
    ``terms`` (the others: the chain's)."""

    def __init__(self, chain: EfficiencyChain):
        self.chain = chain
        self.defaults = chain_terms(chain)

    @classmethod
    def from_aircraft(cls, af: AircraftFile) -> "FixedWingPower":
        """The model on the file's described values (the fit's starting chain)."""
        check_aircraft(af)
        return cls(described_chain(af))

    def chain_with(self, terms: Mapping[str, float]) -> EfficiencyChain:
        changed = {IDENTIFIED_KEYS[k][1]: float(v) for k, v in terms.items()
                   if v != self.defaults[k]}
        return self.chain.with_terms(**changed) if changed else self.chain

    def __call__(self, terms: Mapping[str, float], point: Any) -> float:
        chain = self.chain_with(terms)
        v = float(point.airspeed_mps)
        climb = min(max(float(point.climb_rate_mps), -0.9 * v), 0.9 * v)
        aero = chain.aircraft.evaluate(v, climb, float(point.air_density_kgpm3),
                                       float(getattr(point, "accel_mps2", 0.0)))
        return chain.battery_power_w(aero.thrust_power_w)
