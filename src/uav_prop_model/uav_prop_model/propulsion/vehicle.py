"""The power chain of an aircraft file, by its vehicle type (issue 23).

:func:`power_chain` is what the propulsion processor and the estimator's level-flight power
build from an :class:`~uav_prop_model.aircraft_file.AircraftFile`; every chain answers
``solve(flight, battery_state, density_kgpm3) -> OperatingPoint``, has ``battery`` (its
:class:`~uav_prop_model.battery.circuit.BatteryCircuit`), ``payload_power_w``,
``min_flying_airspeed_mps(rho)`` and ``initial_state(soc)``:

* ``fixed_wing`` with ``propeller``/``motor``/``esc``: the paper's chain
  (:class:`.powertrain.Powertrain`), unchanged for the paper's UAV; components from
  :mod:`.components` (Kv motor, generic propeller, constant ESC when the file says so);
* ``fixed_wing`` with a ``propulsion:`` section (an overall efficiency) and no propeller or
  motor: :class:`.efficiency_chain.EfficiencyChain`;
* ``multirotor``: :class:`.rotorcraft.RotorcraftChain` (``airframe``: mass, rotor count,
  figure of merit, drag area; ``propeller``/``motor``/``esc``: one rotor's);
* ``vtol``: :class:`.vtol.VtolChain` (``multirotor`` section: the lift rotors with their
  nested ``propeller``/``motor``/``esc``; the rest: the fixed wing; ``vtol``:
  ``transition_airspeed_mps``); ``solve`` takes an optional ``phase``.
"""
from __future__ import annotations

from ..aircraft_file import AircraftFile
from ..battery.chemistry import BatteryParams
from ..battery.circuit import BatteryCircuit
from ..config import ConfigError
from ..params import Param, validate_params
from .components import esc_from_section, motor_from_section, propeller_from_section
from .efficiency_chain import EfficiencyChain
from .powertrain import Powertrain, aircraft_battery
from .rotorcraft import ROTORCRAFT_PARAMS, RotorcraftChain
from .vtol import VtolChain

__all__ = ["power_chain", "VTOL_PARAMS"]

VTOL_PARAMS = {
    "transition_airspeed_mps": Param(0.0, "airspeed above which the wing flies (cruise "
                                     "phase); 0 = 1.3 x stall speed", "m/s", 0.0, 100.0),
}
_ROTOR_PARTS = ("propeller", "motor", "esc")


def _rotorcraft(aircraft: AircraftFile, circuit: BatteryCircuit, section: str,
                extra: dict | None = None) -> RotorcraftChain:
    """The rotor chain of ``section`` (``airframe`` of a multirotor, ``multirotor`` of a VTOL,
    whose nested component sections and ``extra`` (mass, payload power) it takes)."""
    src = f"{aircraft.path} [{section}]"
    values = dict(aircraft.section(section))
    nested = {k: values.pop(k) for k in _ROTOR_PARTS if k in values} \
        if section != "airframe" else {}
    if extra:
        clash = sorted(set(extra) & set(values))
        if clash:
            raise ConfigError(f"{src}: key(s) {clash} belong to the airframe section "
                              "(one home per value)")
        values.update(extra)
    params = validate_params(values, ROTORCRAFT_PARAMS, src)

    def part(name, build):
        if name in nested:
            return build(dict(nested[name] or {}), f"{src} {name}")
        return build(aircraft.section(name), f"{aircraft.path} [{name}]")
    return RotorcraftChain(params, part("propeller", propeller_from_section),
                           part("motor", motor_from_section),
                           part("esc", esc_from_section), circuit)


def power_chain(aircraft: AircraftFile, battery: BatteryParams | None = None):
    """The chain of ``aircraft`` on ``battery`` (default: the aircraft's battery file)."""
    vt = aircraft.vehicle_type
    if vt == "fixed_wing" and aircraft.has("propulsion"):
        if aircraft.has("propeller") or aircraft.has("motor"):
            raise ConfigError(f"{aircraft.path}: give either propulsion: (an overall "
                              "efficiency) or propeller:/motor:/esc:, not both")
        return EfficiencyChain.from_aircraft(aircraft, battery)
    if vt == "fixed_wing":
        return Powertrain.from_aircraft(aircraft, battery)
    if vt == "multirotor":
        return _rotorcraft(aircraft, BatteryCircuit(aircraft_battery(aircraft, battery)), "airframe")
    if vt == "vtol":
        cruise = Powertrain.from_aircraft(aircraft, battery)
        circuit = cruise.battery
        if not aircraft.has("multirotor"):
            raise ConfigError(f"{aircraft.path}: a vtol needs a 'multirotor' section (its "
                              "lift rotors)")
        a = cruise.aircraft
        hover = _rotorcraft(aircraft, circuit, "multirotor",
                            {"mass_kg": a.mass_kg, "payload_power_w": a.payload_power_w})
        v = validate_params(aircraft.section("vtol"), VTOL_PARAMS, f"{aircraft.path} [vtol]")
        return VtolChain(hover, cruise, v["transition_airspeed_mps"])
    raise ConfigError(f"{aircraft.path}: vehicle_type {vt!r} has no power chain")
