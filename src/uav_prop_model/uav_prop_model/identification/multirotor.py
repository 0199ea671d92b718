"""The multirotor power the identification fits: the rotorcraft chain of an aircraft file.

The model is :meth:`uav_prop_model.propulsion.rotorcraft.RotorcraftChain.solve`'s battery
power (one home of the equations: momentum theory with the figure of merit, parasite drag
on the drag area, propeller, motor, ESC, payload power); this module only maps the fit's
term names onto the chain's ``airframe`` values and a segment onto a flight condition:

* airspeed = the segment's mean air-relative horizontal speed (0 in hover), climb rate and
  altitude its means, density its density; the acceleration is taken as 0 (a steady
  segment; the kinetic-energy slope over a mean speed near 0 is not an acceleration);
* battery: the nameplate's pack (:func:`file_chain`); state: the SOC whose rest voltage is the segment's loaded voltage plus I R_dc
  (R_dc of the pack at SOC 0.5); the battery power depends on it only through the ESC's
  and motor's voltage.

Terms (:data:`TERMS`, the names of ``identified.terms``, mapped onto ``airframe`` by
:data:`uav_prop_model.aircraft_file.IDENTIFIED_KEYS`): ``figure_of_merit`` (its described
value 0 = the propeller's static FM: the prior mean is then that FM), ``drag_area_m2``,
``payload_power_w``; prior = the **described** values (identified terms not applied), sigma
= the file's ``uncertainty`` (default :data:`SIGMA_DEFAULT`), bounds :data:`BOUNDS` (the
chain's parameter ranges; FM > 0 since 0 means "static").

:func:`segment_criteria`: a multirotor's segments: any airspeed >= 0, airborne and
powered = battery current >= :data:`AIRBORNE_HOVER_FRACTION` x the described hover current
(at the described mass, ISA sea level): on the ground, motors idle or off, it draws far less.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping

from ..aircraft_file import AircraftFile
from ..battery.pack import PackNameplate, pack_params
from ..battery.pack_params import base_params
from ..propulsion import atmosphere
from ..propulsion.aerodynamics import FlightCondition
from ..propulsion.rotorcraft import ROTORCRAFT_PARAMS, RotorcraftChain
from ..propulsion.vehicle import power_chain
from .fit import Term, prior_terms
from .fixed_wing import DescriptionError
from .segments import SegmentCriteria

TERMS = ("figure_of_merit", "drag_area_m2", "payload_power_w")
DEFAULT_FIT = ("figure_of_merit", "drag_area_m2")
_FM_MIN = 0.05                   # 0 is the "static FM" sentinel, not a figure of merit
BOUNDS = {k: (_FM_MIN if k == "figure_of_merit" else ROTORCRAFT_PARAMS[k].min,
              ROTORCRAFT_PARAMS[k].max) for k in TERMS}
# prior sigma when the file gives none: a loose owner's guess (abs for the FM)
SIGMA_DEFAULT = {"figure_of_merit": ("abs", 0.15), "drag_area_m2": ("rel", 0.5),
                 "payload_power_w": ("rel", 0.5)}
AIRBORNE_HOVER_FRACTION = 0.5


def check_aircraft(af: AircraftFile) -> None:
    if af.vehicle_type != "multirotor":
        raise DescriptionError(f"{af.path}: vehicle_type {af.vehicle_type!r}: the multirotor "
                               "identification needs a multirotor")


def file_chain(af: AircraftFile) -> RotorcraftChain:
    """The file's chain on its nameplate pack (the battery file scaled to ``pack``, as the
    nodes build it)."""
    check_aircraft(af)
    pack = pack_params(base_params(af.battery_file()), PackNameplate(**af.nameplate_values()))
    return power_chain(af, pack)


def described_chain(af: AircraftFile) -> RotorcraftChain:
    """The chain of the file's described values (its identified terms not applied)."""
    return file_chain(replace(af, data={k: v for k, v in af.data.items() if k != "identified"}))


def chain_terms(chain: RotorcraftChain) -> dict[str, float]:
    """The chain's terms (the figure of merit as resolved: never the 0 sentinel)."""
    return {k: float(getattr(chain, k)) for k in TERMS}


def term_values(af: AircraftFile, identified: bool = False) -> dict[str, float]:
    """Every term's value in the file (``identified``: the identified terms applied)."""
    check_aircraft(af)
    return chain_terms(file_chain(af) if identified else described_chain(af))


def prior_from_aircraft(af: AircraftFile, terms=DEFAULT_FIT) -> dict[str, Term]:
    """The prior of the ``terms`` to fit (see the module docstring)."""
    bad = [k for k in terms if k not in TERMS]
    if bad:
        raise DescriptionError(f"unknown multirotor term {bad[0]!r} (terms: "
                               f"{', '.join(TERMS)})")
    return prior_terms(term_values(af), af.data.get("uncertainty") or {}, terms,
                       SIGMA_DEFAULT, BOUNDS, clamp=True)


def hover_current_a(chain: RotorcraftChain) -> float:
    """The chain's battery current in hover at ISA sea level, pack at SOC 0.5."""
    op = chain.solve(FlightCondition(0.0), chain.initial_state(0.5), atmosphere.RHO0_KGPM3)
    return float(op.battery_current_a)


def segment_criteria(af: AircraftFile, base: SegmentCriteria = SegmentCriteria()
                     ) -> SegmentCriteria:
    """``base`` with a multirotor's airborne test (module docstring)."""
    floor = AIRBORNE_HOVER_FRACTION * hover_current_a(described_chain(af))
    return replace(base, min_airspeed_mps=0.0, min_current_a=floor, airborne_current_a=floor)


class MultirotorPower:
    """``power_w(terms, point)``: the chain's battery power at the point with the fitted
    ``terms`` (the others: the chain's)."""

    def __init__(self, chain: RotorcraftChain):
        self.chain = chain
        self.defaults = chain_terms(chain)
        self._cache: dict[tuple, RotorcraftChain] = {}

    @classmethod
    def from_aircraft(cls, af: AircraftFile) -> "MultirotorPower":
        """The model on the file's described values (the fit's starting chain)."""
        return cls(described_chain(af))

    def chain_with(self, terms: Mapping[str, float]) -> RotorcraftChain:
        vals = {**self.defaults, **{k: float(v) for k, v in terms.items()}}
        key = tuple(vals[k] for k in TERMS)
        if key == tuple(self.defaults[k] for k in TERMS):
            return self.chain
        if key not in self._cache:
            c = self.chain
            values = {"mass_kg": c.mass_kg, "rotor_count": c.rotor_count,
                      "induced_power_factor": c.kappa, **vals}
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[key] = RotorcraftChain(values, c.propeller, c.motor, c.esc, c.battery)
        return self._cache[key]

    def __call__(self, terms: Mapping[str, float], point: Any) -> float:
        chain = self.chain_with(terms)
        bat = chain.battery
        rest_v = float(point.voltage_v) + float(point.current_a) * bat.dc_resistance_ohm(0.5)
        state = chain.initial_state(bat.soc_from_rest_voltage(rest_v))
        fc = FlightCondition(max(float(point.airspeed_mps), 0.0), float(point.climb_rate_mps),
                             float(point.altitude_m))
        return float(chain.solve(fc, state, float(point.air_density_kgpm3)).battery_power_w)
