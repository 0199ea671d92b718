"""Point-mass aerodynamic model of the notional UAV (Gong & Verstraete 2015, Table 1, eq. 1).

Drag polar (eq. 1):          CD = 0.02142 + 0.0459 (CL - 0.1536)^2
Flight-path angle:           gamma = asin(climb_rate / V)
Equilibrium along/normal to the path (thrust along the path, bank angle phi for turns):
                             L = W cos(gamma) / cos(phi)
                             T = D + W sin(gamma) + m dV/dt
with q = 0.5 rho V^2, CL = L / (q S), D = q S CD, W = m g0.

Mass flown (assumption, also in config/aircraft.yaml): the Table 1 "empty weight" of 3.05 kg
is taken to *include* the battery, so the flying mass is 3.05 + 0.5 (payload) = 3.55 kg
(W = 34.81 N). Reasons: (a) nothing burns off in an electric aircraft and the paper's sizing
tool gives empty weight + payload only, never a separate battery mass; (b) a 2.3 m span,
0.5 m^2 airframe with motor, ESC and 6600 mAh 3S pack (~0.55 kg) at 3.05 kg is realistic,
whereas 3.05 kg *without* battery would be heavy for the Kahu-class airframe it is compared
with. Flying 4.10 kg instead (battery on top) raises cruise drag at 14 m/s by 14 %
(1.77 N -> 2.02 N); set ``battery_mass_extra_kg`` in aircraft.yaml to try it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from . import atmosphere
from ..config import config_dir
from ..params import Param, REQUIRED, load_params

G0_MPS2 = atmosphere.G0_MPS2

AIRCRAFT_PARAMS = {
    "wingspan_m": Param(REQUIRED, "wingspan", "m", 0.1, 50.0),
    "wing_area_m2": Param(REQUIRED, "reference wing area S", "m^2", 0.01, 100.0),
    "aspect_ratio": Param(REQUIRED, "aspect ratio b^2/S (informational)", "-", 1.0, 50.0),
    "empty_mass_kg": Param(REQUIRED, "empty mass (battery included, see docs)", "kg", 0.05, 500.0),
    "battery_mass_extra_kg": Param(0.0, "battery mass added on top of empty mass",
                                   "kg", 0.0, 100.0),
    "payload_mass_kg": Param(REQUIRED, "payload mass", "kg", 0.0, 100.0),
    "payload_power_w": Param(REQUIRED, "payload electrical power from the battery",
                             "W", 0.0, 5000.0),
    "cd0": Param(REQUIRED, "minimum drag coefficient of the polar (eq. 1)", "-", 0.001, 0.5),
    "k_induced": Param(REQUIRED, "drag-due-to-lift factor of the polar (eq. 1)", "-", 0.0, 1.0),
    "cl_min_drag": Param(REQUIRED, "lift coefficient of minimum drag (eq. 1)", "-", -1.0, 1.5),
    "cl_max": Param(1.3, "maximum lift coefficient (stall flag only)", "-", 0.3, 3.0),
}


@dataclass(frozen=True)
class FlightCondition:
    """Commanded flight state. SI units; climb rate positive up."""

    airspeed_mps: float
    climb_rate_mps: float = 0.0
    altitude_m: float = 0.0
    accel_mps2: float = 0.0          # dV/dt along the path
    bank_angle_rad: float = 0.0      # steady coordinated turn


def coordinated_turn_bank_rad(speed_mps: float, radius_m: float) -> float:
    """Bank angle of a steady coordinated turn (circle): tan(phi) = V^2 / (g0 R); the load
    factor is then 1/cos(phi) (the lift above, the rotor thrust in rotorcraft)."""
    if not (radius_m > 0.0 and math.isfinite(speed_mps)):
        return 0.0
    return math.atan(speed_mps * speed_mps / (G0_MPS2 * radius_m))


@dataclass(frozen=True)
class AeroPoint:
    cl: float
    cd: float
    drag_n: float
    thrust_required_n: float
    lift_n: float
    weight_n: float
    gamma_rad: float
    airspeed_mps: float
    density_kgpm3: float
    dynamic_pressure_pa: float
    thrust_power_w: float            # T_required * V
    stall: bool                      # CL > cl_max


@dataclass(frozen=True)
class Aircraft:
    wingspan_m: float
    wing_area_m2: float
    aspect_ratio: float
    empty_mass_kg: float
    battery_mass_extra_kg: float
    payload_mass_kg: float
    payload_power_w: float
    cd0: float
    k_induced: float
    cl_min_drag: float
    cl_max: float = 1.3

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "Aircraft":
        path = Path(path) if path is not None else config_dir() / "aircraft.yaml"
        return cls(**load_params(path, AIRCRAFT_PARAMS))

    @property
    def mass_kg(self) -> float:
        """Flying mass = empty (incl. battery) + extra battery + payload [kg]."""
        return self.empty_mass_kg + self.battery_mass_extra_kg + self.payload_mass_kg

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G0_MPS2

    def stall_speed_mps(self, density_kgpm3: float) -> float:
        """Level-flight stall speed sqrt(2 W / (rho S CL_max)) [m/s]."""
        return math.sqrt(2.0 * self.weight_n / (density_kgpm3 * self.wing_area_m2 * self.cl_max))

    def drag_coefficient(self, cl: float) -> float:
        """Eq. 1: CD = cd0 + k (CL - CL_mindrag)^2."""
        d = cl - self.cl_min_drag
        return self.cd0 + self.k_induced * d * d

    def evaluate(self, airspeed_mps: float, climb_rate_mps: float = 0.0,
                 density_kgpm3: float = atmosphere.RHO0_KGPM3, accel_mps2: float = 0.0,
                 bank_angle_rad: float = 0.0) -> AeroPoint:
        """Thrust required for steady (or accelerating) climb/descent; see module docstring."""
        if not airspeed_mps > 0.0:
            raise ValueError(f"airspeed must be > 0 m/s, got {airspeed_mps!r}")
        if abs(climb_rate_mps) > airspeed_mps:
            raise ValueError(f"|climb rate| {climb_rate_mps!r} m/s exceeds airspeed "
                             f"{airspeed_mps!r} m/s")
        sin_g = climb_rate_mps / airspeed_mps
        cos_g = math.sqrt(1.0 - sin_g * sin_g)
        m = self.mass_kg
        w = m * G0_MPS2
        q = 0.5 * density_kgpm3 * airspeed_mps * airspeed_mps
        qs = q * self.wing_area_m2
        lift = w * cos_g / math.cos(bank_angle_rad)
        cl = lift / qs
        cd = self.drag_coefficient(cl)
        drag = qs * cd
        thrust = drag + w * sin_g + m * accel_mps2
        return AeroPoint(cl, cd, drag, thrust, lift, w, math.asin(sin_g), airspeed_mps,
                         density_kgpm3, q, thrust * airspeed_mps, cl > self.cl_max)
