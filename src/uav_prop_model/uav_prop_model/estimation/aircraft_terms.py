"""The aircraft's uncertain power-model terms, refined in flight (issue 23, item 3).

``uav_prop calibrate`` fits an aircraft file's uncertain terms on logs (batch,
:mod:`uav_prop_model.identification.fit`); :class:`InFlightTerms` refines **the same terms
through the same power function** one observation at a time
(:class:`~uav_prop_model.identification.recursive.RecursiveTerms`, an EKF on the term
vector) from the comparisons the model trust accepts (a measured current that passed the
checks, a fresh model, :class:`.model_trust.ModelTrust`): every ``update_period_s`` of
stamps, the measured V x I at the propulsion sample's flight condition (airspeed, climb,
altitude; ISA density), measurement sigma = the model's stated sigma there.

* the prior: the aircraft file's terms (its ``identified`` values with their sigma when
  calibrated, else the described values with the file's ``uncertainty``), or the state of a
  previous flight of **this aircraft** (the state file's ``aircraft_terms`` section, kept
  per aircraft name and read whatever the age of the SOC snapshot: a second flight starts
  where the first ended);
* published in the ``model`` diagnostic (terms +/- sigma, updates) and saved with the state.

What it does not do: the propulsion node's model power stays the aircraft file's (the node
has no state file); a refined model reaches the node through ``uav_prop calibrate`` writing
the file. Aircraft whose chain the identification does not cover (the paper's propeller /
motor / ESC chain) have no in-flight terms (said in the diagnostic).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..aircraft_file import load_aircraft
from ..params import Param, Settings

NAN = math.nan

AIRCRAFT_TERMS_PARAMS: dict[str, Param] = {
    "aircraft_terms_period_s": Param(1.0, "in-flight refinement of the aircraft's power "
                                     "terms: one update per this much of stamps (0 = off)",
                                     "s", 0.0, 3600.0),
}


@dataclass(frozen=True)
class FlightPoint:
    """A flight point of the identification's power functions (ISA density), with the
    battery's voltage and current (a multirotor's chain takes its SOC from them)."""
    airspeed_mps: float
    climb_rate_mps: float
    altitude_m: float
    air_density_kgpm3: float
    voltage_v: float
    current_a: float
    accel_mps2: float = 0.0


def _model_of(af):
    """(power function, prior) of the aircraft's identifiable terms, or (None, why): the
    identification's model of its vehicle type on the file's chain (identified terms
    applied), the prior its values with the identified sigma (else the described one)."""
    from ..identification import fixed_wing as fw, identification_of, multirotor as mr
    ident_mod = identification_of(af)
    try:
        ident_mod.check_aircraft(af)
    except fw.DescriptionError as exc:
        return None, str(exc)
    if ident_mod is mr:
        power = mr.MultirotorPower(mr.file_chain(af))
    else:
        from ..propulsion.efficiency_chain import EfficiencyChain
        power = fw.FixedWingPower(EfficiencyChain.from_aircraft(af))
    prior = ident_mod.prior_from_aircraft(af)
    ident = (af.data.get("identified") or {}).get("terms") or {}
    now = ident_mod.term_values(af, identified=True)
    for k, t in list(prior.items()):
        sigma = float(ident[k]["sigma"]) if k in ident and "sigma" in ident[k] else t.sigma
        prior[k] = type(t)(now[k], sigma, t.lower, t.upper)
    return power, prior


class InFlightTerms:
    """The aircraft's terms refined in flight (see the module docstring)."""

    def __init__(self, p: Settings):
        from ..identification.recursive import RecursiveTerms
        from ..propulsion import atmosphere
        self.p = p
        self._rho = atmosphere.density_kgpm3
        self.name = "" if p.config_dir else str(p.aircraft)
        self.filter = None
        self.why = "an aircraft configuration directory (config_dir) has no terms"
        self._min_v = 1.0                  # a fixed-wing's terms need it flying
        if self.name:
            af = load_aircraft(self.name)
            self._min_v = 0.0 if af.vehicle_type == "multirotor" else 1.0
            power, prior = _model_of(af)
            if power is None:
                self.why = prior
            else:
                self.filter = RecursiveTerms(power, prior, measurement_sigma_w=10.0)
                self._prior_state = self.filter.get_state()
        self.resumed = False
        self.resume_note = ""
        self._others: dict = {}     # other aircraft's terms in the state file (kept)
        self._t = NAN

    def reset(self) -> None:
        """The terms are the aircraft's, not the flight's: kept over a filter restart."""
        self._t = NAN

    def observe(self, t: float, voltage_v: float, current_a: float, flight,
                sigma_w: float) -> None:
        """One accepted comparison: the measured voltage and current at the propulsion
        sample's flight condition (``flight``: its FlightSample)."""
        measured_power_w = voltage_v * current_a
        f, period = self.filter, self.p.aircraft_terms_period_s
        if f is None or not period or flight is None:
            return
        if math.isfinite(self._t) and t - self._t < period and t >= self._t:
            return
        v, climb, alt = flight.airspeed_mps, flight.climb_rate_mps, flight.altitude_m
        if not (math.isfinite(v) and math.isfinite(alt) and v >= self._min_v and
                math.isfinite(measured_power_w)):
            return
        climb = climb if math.isfinite(climb) else 0.0
        try:
            point = FlightPoint(v, climb, alt, self._rho(alt), voltage_v, current_a)
            dt = t - self._t if math.isfinite(self._t) and t > self._t else 0.0
            f.update(point, measured_power_w, dt_s=dt, sigma_w=max(sigma_w, 1e-3))
        except (ValueError, ArithmeticError):
            return        # a point outside the model's range is not an observation
        self._t = t

    # ---- the state file ---------------------------------------------------------------------
    def state(self) -> dict:
        """``{aircraft name: filter state}`` for the state file (empty without terms)."""
        own = {self.name: self.filter.get_state()} if self.filter is not None else {}
        return {**self._others, **own}

    def resume(self, saved: dict) -> None:
        """Start from a previous flight's terms of this aircraft (the others' are kept for
        the next save); a bad entry is not used, and said (:meth:`text`)."""
        self._others = {k: v for k, v in saved.items() if k != self.name}
        if self.filter is None or self.name not in saved:
            return
        try:
            self.filter.set_state(saved[self.name])
            self.resumed = True
        except (KeyError, TypeError, ValueError) as exc:
            self.filter.set_state(self._prior_state)
            self.resume_note = f"; the state file's terms not used ({exc})"

    def text(self) -> str:
        f = self.filter
        if f is None:
            return f"no in-flight terms ({self.why})"
        sig = f.sigma
        terms = ", ".join(f"{k} {v:.4g} +/- {sig[k]:.2g}" for k, v in f.terms.items())
        start = "from the last flight" if self.resumed else "from the aircraft file"
        return f"in flight ({f.n_updates} updates, {start}{self.resume_note}): {terms}"

    def values(self) -> dict:
        f = self.filter
        if f is None:
            return {"in_flight_terms": ""}
        return {"in_flight_terms": self.text(), "in_flight_updates": f.n_updates,
                **{f"term_{k}": v for k, v in f.terms.items()},
                **{f"term_{k}_std": v for k, v in f.sigma.items()}}
