"""The standard DC model of a brushless motor from its datasheet: Kv, winding resistance and
no-load current (an owner's description; the paper's Orbit 10-18 has its measured fit,
:mod:`.motor`).

Equations (e.g. Drela, "First-order DC electric motor model", MIT 2007; the "3-constant"
model), n in rpm, Q in N*m, omega = 2 pi n / 60:

    Kt = 60 / (2 pi Kv)                torque constant [N*m/A] from Kv [rpm/V]
    I  = I0 + Q / Kt                   motor current: no-load current + torque current
    V  = I R + omega / Kv_rad          terminal voltage, Kv_rad = 2 pi Kv / 60 [rad/s/V]
                                       (omega / Kv_rad = n / Kv: the back EMF)
    P_in = V I,  P_out = omega Q,  eta = P_out / P_in

I0 is held constant (the datasheet's figure, usually given at 10 V; real no-load current
grows roughly as sqrt(n)): expect the efficiency to be a few points off at very low or very
high speed. It answers :meth:`operating_point` like :class:`.motor.MotorFit`, so every chain
takes either.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import Param, REQUIRED
from .motor import RPM_TO_RADPS, MotorPoint

__all__ = ["KvMotor", "KV_MOTOR_PARAMS"]

KV_MOTOR_PARAMS = {
    "kv_rpm_per_v": Param(REQUIRED, "speed constant Kv (no-load rpm per volt)", "rpm/V",
                          10.0, 10000.0),
    "resistance_ohm": Param(REQUIRED, "winding (phase-to-phase) resistance R", "ohm",
                            0.0, 10.0),
    "no_load_current_a": Param(REQUIRED, "no-load current I0", "A", 0.0, 50.0),
}


@dataclass(frozen=True)
class KvMotor:
    kv_rpm_per_v: float
    resistance_ohm: float
    no_load_current_a: float

    @property
    def kt_nm_per_a(self) -> float:
        """Kt = 60 / (2 pi Kv)."""
        return 60.0 / (2.0 * math.pi * self.kv_rpm_per_v)

    def operating_point(self, rpm: float, torque_nm: float) -> MotorPoint:
        """Voltage, current, powers and efficiency for shaft speed (rpm) and torque (N*m)."""
        i = self.no_load_current_a + torque_nm / self.kt_nm_per_a
        v = i * self.resistance_ohm + rpm / self.kv_rpm_per_v
        p_in = v * i
        p_out = rpm * RPM_TO_RADPS * torque_nm
        eff = p_out / p_in if p_in > 0.0 else 0.0
        return MotorPoint(v, i, p_in, p_out, eff)
