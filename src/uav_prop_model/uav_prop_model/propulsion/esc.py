"""Electronic speed controller (ESC) loss model (Gong & Verstraete 2015, eq. 11, ref. [7]).

Paper, eq. 11 as printed:  eta_esc = [V - Ri,ESC - PTF (1 - PWS)] / V
with V the ESC input (= battery) voltage, Ri,ESC = 0.0035 ohm, PTF = 2.1 and PWS the power
setting "ratio of actual power to full power".

Reading used here:

    eta_esc = [V - Ri,ESC * I_m - PTF (1 - PWS)] / V,     PWS = P_m / (V * I_max)

1. "V - Ri,ESC" subtracts ohms from volts, so the resistive term must be a voltage drop
   Ri,ESC * I. The current through the switches is the motor (phase) current I_m, which is
   known explicitly (using the input current instead would make eq. 11 implicit). The term is
   tiny either way: 0.0035 ohm x 33 A = 0.12 V at full climb, 0.04 V in cruise.
   PTF then has units of volts (a fixed switching-loss voltage equivalent at zero throttle).
2. "Full power" is taken as the ESC's rated power at the present input voltage, V * I_max with
   I_max = 80 A (the Kontronik Jive 80 A the parameters come from), and "actual power" as the
   motor electrical power P_m = Vm Im. Candidate readings, evaluated at the motor points of
   this model (start V = 12.0-12.3 V, end V = 11.2 V; cruise P_m = 43 W, Vm 3.5 V, Im 12.3 A;
   climb P_m = 193 W, Vm 5.8 V, Im 33 A):

      PWS reading             start climb  start cruise  end cruise  climb @ 32 min (11.3 V)
      P_m / (V * 80 A)           0.850        0.833        0.818         0.844
      Vm / V (duty)              0.900        0.874        0.867         0.899
      Im / 80 A                  0.888        0.852        0.837         0.881
      P_m / 888 W (fixed)        0.853        0.834        0.818         0.844

   The paper's Fig. 12: "> 84 %" at start, "just above 81 %" at the end, "slightly higher"
   in the high-power phase at 32 min. Only the power-ratio readings give that (duty and current
   ratios stay above 83.7 %, never approaching 81 %). Of the two power ratios, V * I_max is
   chosen because it needs no extra invented constant (880 W would be our choice of nominal
   voltage) and makes "full power" what the ESC can actually deliver at the present voltage.
   The decline of eta over the mission then comes almost entirely from PTF/V as V falls.

When all the owner knows is one efficiency figure, :class:`ConstantEfficiencyEsc` takes
eta_esc constant (an aircraft file's ``esc: {efficiency: 0.95}``; typical hobby ESCs are
0.92-0.97 at mid to full throttle, less at low throttle, which it does not model).

Input side: P_in = P_m / eta_esc, I_in = P_in / V. The point is flagged ``saturated`` when the
required motor voltage exceeds max_duty * V, or the motor current exceeds I_max (PWS > 1).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import config_dir
from ..params import Param, REQUIRED, load_params

ESC_PARAMS = {
    "ri_esc_ohm": Param(REQUIRED, "ESC internal resistance Ri,ESC (eq. 11)", "ohm", 0.0, 1.0),
    "ptf_v": Param(REQUIRED, "part-throttle factor PTF (eq. 11)", "V", 0.0, 20.0),
    "max_current_a": Param(REQUIRED, "rated current; full power = V * max_current_a",
                           "A", 1.0, 1000.0),
    "max_duty": Param(1.0, "max motor/battery voltage ratio", "-", 0.1, 1.0),
}

MIN_EFFICIENCY = 1e-3  # floor so P_in stays finite if V approaches PTF


@dataclass(frozen=True)
class EscPoint:
    power_setting: float     # PWS = P_motor / (V * I_max)
    efficiency: float        # eta_esc, eq. 11
    input_power_w: float     # P_motor / eta_esc
    input_current_a: float   # P_in / V
    duty: float              # Vm / V (output/input voltage ratio)
    saturated: bool          # Vm > max_duty V or Im > I_max


@dataclass(frozen=True)
class Esc:
    ri_esc_ohm: float
    ptf_v: float
    max_current_a: float
    max_duty: float = 1.0

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "Esc":
        path = Path(path) if path is not None else config_dir() / "esc.yaml"
        return cls(**load_params(path, ESC_PARAMS))

    def efficiency(self, battery_voltage_v: float, motor_power_w: float,
                   motor_current_a: float) -> float:
        """Eq. 11 (reading above): [V - Ri I_m - PTF (1 - P_m/(V I_max))] / V."""
        v = battery_voltage_v
        pws = motor_power_w / (v * self.max_current_a)
        eta = (v - self.ri_esc_ohm * motor_current_a - self.ptf_v * (1.0 - pws)) / v
        return eta if eta > MIN_EFFICIENCY else MIN_EFFICIENCY

    def operating_point(self, battery_voltage_v: float, motor_power_w: float,
                        motor_voltage_v: float, motor_current_a: float) -> EscPoint:
        v = battery_voltage_v
        if not v > 0.0:
            raise ValueError(f"ESC input voltage must be > 0 V, got {v!r}")
        pws = motor_power_w / (v * self.max_current_a)
        eta = (v - self.ri_esc_ohm * motor_current_a - self.ptf_v * (1.0 - pws)) / v
        if eta < MIN_EFFICIENCY:
            eta = MIN_EFFICIENCY
        p_in = motor_power_w / eta
        duty = motor_voltage_v / v
        sat = duty > self.max_duty or motor_current_a > self.max_current_a
        return EscPoint(pws, eta, p_in, p_in / v, duty, sat)


CONSTANT_ESC_PARAMS = {
    "efficiency": Param(REQUIRED, "constant ESC efficiency eta_esc", "-", 0.3, 1.0),
    "max_current_a": Param(1000.0, "rated current (above it the point is flagged "
                           "saturated)", "A", 1.0, 1000.0),
    "max_duty": Param(1.0, "max motor/battery voltage ratio", "-", 0.1, 1.0),
}


@dataclass(frozen=True)
class ConstantEfficiencyEsc:
    """An ESC known by one efficiency figure (module docstring); answers like :class:`Esc`."""

    efficiency: float
    max_current_a: float = 1000.0
    max_duty: float = 1.0

    def operating_point(self, battery_voltage_v: float, motor_power_w: float,
                        motor_voltage_v: float, motor_current_a: float) -> EscPoint:
        v = battery_voltage_v
        if not v > 0.0:
            raise ValueError(f"ESC input voltage must be > 0 V, got {v!r}")
        p_in = motor_power_w / self.efficiency
        duty = motor_voltage_v / v
        sat = duty > self.max_duty or motor_current_a > self.max_current_a
        return EscPoint(motor_power_w / (v * self.max_current_a), self.efficiency, p_in,
                        p_in / v, duty, sat)
