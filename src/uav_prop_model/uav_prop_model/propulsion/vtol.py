"""A VTOL aircraft: lift rotors in hover, a fixed wing in cruise, one battery (issue 23).

Two chains on the same battery circuit: the hover phase is the multirotor chain
(:mod:`.rotorcraft`) of the file's ``multirotor`` section (its rotors' ``propeller``,
``motor``, ``esc`` nested there; the mass and payload power are the airframe's, one home),
the cruise phase the fixed-wing chain (:mod:`.powertrain`) of the ``airframe``,
``propeller``, ``motor``, ``esc`` sections.

Phase: ``solve(..., phase='hover'|'cruise')`` when the autopilot says so (e.g. MAVLink's
EXTENDED_SYS_STATE.vtol_state: MC -> hover, FW -> cruise); without it (None, what the
propulsion node passes today: FlightCondition has no phase field) the airspeed decides:
below ``vtol.transition_airspeed_mps`` hover, else cruise. ASSUMPTIONS: below the transition
speed the rotors carry the whole weight (no wing lift is credited: the power in transition
is over-estimated), above it the lift rotors are stopped and their drag is in the polar;
the transition's own power peak is not modelled. Default transition speed: 1.3 x the wing's
stall speed at ISA sea level (a usual PX4/ArduPilot transition airspeed margin).
"""
from __future__ import annotations

import math

import numpy as np

from . import atmosphere
from .aerodynamics import FlightCondition
from .powertrain import OperatingPoint, Powertrain
from .rotorcraft import RotorcraftChain

__all__ = ["VtolChain", "PHASES", "TRANSITION_STALL_MARGIN"]

PHASES = ("hover", "cruise")
TRANSITION_STALL_MARGIN = 1.3


class VtolChain:
    """Hover and cruise chains on one battery (module docstring)."""

    hovers = True

    def __init__(self, hover: RotorcraftChain, cruise: Powertrain,
                 transition_airspeed_mps: float = 0.0):
        if hover.battery is not cruise.battery:
            raise ValueError("VtolChain: the hover and cruise chains must share one battery")
        self.hover, self.cruise = hover, cruise
        self.battery = cruise.battery
        self.aircraft = cruise.aircraft
        self.payload_power_w = cruise.payload_power_w
        self.transition_airspeed_mps = transition_airspeed_mps or \
            TRANSITION_STALL_MARGIN * cruise.aircraft.stall_speed_mps(atmosphere.RHO0_KGPM3)

    def min_flying_airspeed_mps(self, density_kgpm3: float) -> float:
        return 0.0

    def initial_state(self, soc: float = 1.0):
        return self.battery.initial_state(soc)

    def phase_of(self, flight: FlightCondition, phase: str | None = None) -> str:
        if phase is not None:
            if phase not in PHASES:
                raise ValueError(f"VTOL phase {phase!r} must be one of {', '.join(PHASES)}")
            return phase
        return "cruise" if flight.airspeed_mps >= self.transition_airspeed_mps else "hover"

    def solve(self, flight: FlightCondition, battery_state, density_kgpm3: float = math.nan,
              phase: str | None = None) -> OperatingPoint:
        ph = self.phase_of(flight, phase)
        chain = self.cruise if ph == "cruise" else self.hover
        op = chain.solve(flight, battery_state, density_kgpm3)
        return OperatingPoint(**{**op.__dict__, "flags": op.flags + (f"vtol_{ph}",)})

    def step(self, state, flight: FlightCondition, dt_s: float):
        """Solve at the start-of-step state, hold the battery current over ``dt_s``."""
        op = self.solve(flight, state)
        new = self.battery.step_scalar(float(state[0]), float(state[1]), float(state[2]),
                                       op.battery_current_a, dt_s)
        return np.array(new), op
