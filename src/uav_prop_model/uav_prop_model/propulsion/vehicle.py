"""The power chain of an aircraft file, by its vehicle type (issue 23).

:func:`power_chain` is what the propulsion processor and the estimator's level-flight power
build from an :class:`~uav_prop_model.aircraft_file.AircraftFile`; every chain answers
``solve(flight, battery_state, density_kgpm3) -> OperatingPoint`` and has ``battery``
(its :class:`~uav_prop_model.battery.circuit.BatteryCircuit`) and ``aircraft``.

* ``fixed_wing`` with ``propeller``/``motor``/``esc``: the paper's chain
  (:class:`.powertrain.Powertrain`), unchanged for the paper's UAV;
* ``fixed_wing`` with a ``propulsion:`` section (an overall efficiency) and no propeller or
  motor: :class:`.efficiency_chain.EfficiencyChain`.
"""
from __future__ import annotations

from ..aircraft_file import AircraftFile
from ..battery.chemistry import BatteryParams
from ..config import ConfigError
from .efficiency_chain import EfficiencyChain
from .powertrain import Powertrain

__all__ = ["power_chain"]


def power_chain(aircraft: AircraftFile, battery: BatteryParams | None = None):
    """The chain of ``aircraft`` on ``battery`` (default: the aircraft's battery file)."""
    if aircraft.vehicle_type == "fixed_wing" and aircraft.has("propulsion"):
        if aircraft.has("propeller") or aircraft.has("motor"):
            raise ConfigError(f"{aircraft.path}: give either propulsion: (an overall "
                              "efficiency) or propeller:/motor:/esc:, not both")
        return EfficiencyChain.from_aircraft(aircraft, battery)
    if aircraft.vehicle_type == "fixed_wing":
        return Powertrain.from_aircraft(aircraft, battery)
    raise ConfigError(f"{aircraft.path}: vehicle_type {aircraft.vehicle_type!r} has no power "
                      "chain yet")
