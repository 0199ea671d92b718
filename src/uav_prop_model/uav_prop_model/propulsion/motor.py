"""Empirical BLDC motor model: Plettenberg Orbit 10-18 fit (Gong & Verstraete 2015, Table 3).

Equations (paper eqs. 6-10):

    Vm   = v1 n + v2 Q + v3          (6)   motor terminal voltage
    Im   = i1 n + i2 Q + i3          (7)   motor current
    Pin  = Vm Im                     (8)
    Pout = n Q 2 pi / 60             (9)   (n in rpm, Q in N*m here)
    eta  = Pout / Pin                (10)

Table 3: v1 = 7.656e-4, v2 = 0.0789, v3 = -0.854, i1 = -4.801e-5, i2 = 1.440, i3 = 2.931.

Units of the fit (the paper says "n ... (RPM), Q ... (Nm)" but that does not reproduce its own
results). Evaluating Table 3 at representative propeller points (shaft power from eq. 9):

    units of (n, Q)    5000 rpm, 35 W out     5500 rpm, 60 W     6500 rpm, 145 W
    rpm, N*m           Pin 8.3 W, eta 4.22    Pin 9.5 W, 6.33    Pin 12.1 W, 11.97
    rpm, N*cm          Pin 43.1 W, eta 0.812  Pin 73.8 W, 0.813  Pin 193 W, 0.750
    rad/s, N*m         Vm < 0 (nonsense)
    krpm, N*m or N*cm  Vm < 0 or eta > 1 (nonsense)

Only **n in rpm and Q in N*cm** gives the paper's Fig. 11 behaviour: efficiency in the high
70s / low 80s, highest at medium power (0.81 at 35-60 W out, falling to 0.75 at 145 W and to
0.64 at 12 W). It is also physically self-consistent: 1/v1 = 1306 rpm/V (back-EMF constant)
and 1/i2 = 0.694 N*cm/A -> Kt = 0.00694 N*m/A -> Kv = 60/(2 pi Kt) = 1375 rpm/V agree within
5 %, and v2/i2 = 0.0548 ohm is a plausible winding resistance; with Q in N*m Kt would be
0.69 N*m/A (Kv 14 rpm/V), 100x off from the voltage constant. So this module takes torque in
N*m (SI, like the rest of the code) and converts to N*cm before applying eqs. 6-7.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..config import config_dir
from ..params import Param, REQUIRED, load_params

NCM_PER_NM = 100.0
RPM_TO_RADPS = 2.0 * math.pi / 60.0

MOTOR_PARAMS = {
    "v1_v_per_rpm": Param(REQUIRED, "voltage per speed, eq. 6", "V/rpm", 0.0, 1.0),
    "v2_v_per_ncm": Param(REQUIRED, "voltage per torque, eq. 6", "V/(N*cm)", 0.0, 10.0),
    "v3_v": Param(REQUIRED, "voltage offset, eq. 6", "V", -50.0, 50.0),
    "i1_a_per_rpm": Param(REQUIRED, "current per speed, eq. 7", "A/rpm", -1.0, 1.0),
    "i2_a_per_ncm": Param(REQUIRED, "current per torque, eq. 7", "A/(N*cm)", 0.0, 100.0),
    "i3_a": Param(REQUIRED, "current offset, eq. 7", "A", -100.0, 100.0),
}


@dataclass(frozen=True)
class MotorPoint:
    voltage_v: float
    current_a: float
    power_in_w: float
    power_out_w: float
    efficiency: float     # Pout / Pin, 0 when Pin <= 0 (no meaningful efficiency)


@dataclass(frozen=True)
class MotorFit:
    v1_v_per_rpm: float
    v2_v_per_ncm: float
    v3_v: float
    i1_a_per_rpm: float
    i2_a_per_ncm: float
    i3_a: float

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "MotorFit":
        path = Path(path) if path is not None else config_dir() / "motor.yaml"
        return cls(**load_params(path, MOTOR_PARAMS))

    def voltage_v(self, rpm: float, torque_nm: float) -> float:
        """Eq. 6 with n in rpm and Q in N*cm (= 100 torque_nm)."""
        return self.v1_v_per_rpm * rpm + self.v2_v_per_ncm * torque_nm * NCM_PER_NM + self.v3_v

    def current_a(self, rpm: float, torque_nm: float) -> float:
        """Eq. 7 with n in rpm and Q in N*cm (= 100 torque_nm)."""
        return self.i1_a_per_rpm * rpm + self.i2_a_per_ncm * torque_nm * NCM_PER_NM + self.i3_a

    def operating_point(self, rpm: float, torque_nm: float) -> MotorPoint:
        """Voltage, current, powers and efficiency for shaft speed (rpm) and torque (N*m)."""
        q_ncm = torque_nm * NCM_PER_NM
        v = self.v1_v_per_rpm * rpm + self.v2_v_per_ncm * q_ncm + self.v3_v
        i = self.i1_a_per_rpm * rpm + self.i2_a_per_ncm * q_ncm + self.i3_a
        p_in = v * i
        p_out = rpm * RPM_TO_RADPS * torque_nm
        eff = p_out / p_in if p_in > 0.0 else 0.0
        return MotorPoint(v, i, p_in, p_out, eff)
