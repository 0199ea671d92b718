"""Which battery power to predict endurance with -- without false alarms on climbs (ROS-free).

The problem (PX4 had it on fixed-wing climbs): endurance at the *instantaneous* power is
short during a climb (2 m/s at 14 m/s: ~230 W against ~73 W in level flight), so a climb
right after take-off predicts a third of the real remaining time and triggers a low-battery
return. A climb is a transient: the potential energy is largely spent again in the descent,
and the mission continues in level flight.

:class:`EndurancePower` therefore gives three powers:

* ``nominal_w``: the battery power of **level flight at the present airspeed and altitude**
  (the powertrain model solved at climb rate 0, with the estimated battery state), low-pass
  filtered with ``tau_s``. Without a flight condition (model stale) it falls back to the
  filtered actual power.
* ``high_w`` = max(nominal, filtered actual power) -> the **lower** endurance bound ("if
  the present climb went on"), ``low_w`` = min(nominal, filtered actual) -> the **upper**
  bound ("if the present descent went on"). So the bounds cover the transient both ways
  and converge to the nominal in level flight.

The actual power is the model's predicted battery power (or measured V x I), filtered with
the same ``tau_s``.
"""
from __future__ import annotations

import math

from ..propulsion.aerodynamics import FlightCondition

__all__ = ["EndurancePower", "level_flight_power_w"]


def level_flight_power_w(powertrain, airspeed_mps: float, altitude_m: float, battery_state
                         ) -> float:
    """Battery power [W] for steady level flight at this airspeed/altitude (NaN on failure)."""
    try:
        op = powertrain.solve(FlightCondition(float(airspeed_mps), 0.0, float(altitude_m)),
                              battery_state)
    except (ValueError, ArithmeticError):
        return math.nan
    p = op.battery_power_w
    return float(p) if math.isfinite(p) and p > 0.0 else math.nan


class _LowPass:
    def __init__(self, tau_s: float):
        self.tau_s = float(tau_s)
        self.value = math.nan
        self.t_s = math.nan

    def update(self, x: float, t_s: float) -> float:
        if not math.isfinite(x):
            return self.value
        if not math.isfinite(self.value) or self.tau_s <= 0.0 or not math.isfinite(self.t_s) \
                or t_s < self.t_s:
            self.value = float(x)
        else:
            a = min(1.0, (t_s - self.t_s) / self.tau_s)
            self.value += a * (float(x) - self.value)
        self.t_s = float(t_s)
        return self.value

    def reset(self) -> None:
        self.value = self.t_s = math.nan


class EndurancePower:
    """Filtered level-flight and actual powers -> (nominal, low, high) for endurance."""

    def __init__(self, powertrain=None, tau_s: float = 30.0):
        self.powertrain = powertrain
        self._level = _LowPass(tau_s)
        self._actual = _LowPass(tau_s)

    def set_tau(self, tau_s: float) -> None:
        self._level.tau_s = self._actual.tau_s = float(tau_s)

    def update_actual(self, power_w: float, t_s: float) -> None:
        """Battery power actually drawn now (model prediction or measured V x I) [W]."""
        self._actual.update(power_w, t_s)

    def update_flight(self, airspeed_mps: float, altitude_m: float, battery_state,
                      t_s: float) -> None:
        """Present airspeed/altitude: solve level flight (when a powertrain is given)."""
        if self.powertrain is None:
            return
        self._level.update(level_flight_power_w(self.powertrain, airspeed_mps, altitude_m,
                                                battery_state), t_s)

    def powers(self, fresh_flight: bool = True, level_offset_w: float = 0.0
               ) -> tuple[float, float, float, str]:
        """(nominal, low, high, source) [W]; NaN when nothing is known yet.
        ``level_offset_w``: added to the level-flight power (a learnt unmodelled load the
        actual power already holds)."""
        act = self._actual.value
        lev = self._level.value + level_offset_w if fresh_flight else math.nan
        if math.isfinite(lev):
            nom, src = lev, "level_flight"
        elif math.isfinite(act):
            nom, src = act, "filtered"
        else:
            return math.nan, math.nan, math.nan, ""
        if math.isfinite(act):
            return nom, min(nom, act), max(nom, act), src
        return nom, nom, nom, src

    def reset(self) -> None:
        self._level.reset()
        self._actual.reset()

    def state(self) -> dict:
        return {"level_w": self._level.value, "actual_w": self._actual.value}

    def restore(self, d: dict, t_s: float) -> None:
        for key, f in (("level_w", self._level), ("actual_w", self._actual)):
            v = d.get(key, math.nan)
            if isinstance(v, (int, float)) and math.isfinite(v):
                f.value, f.t_s = float(v), float(t_s)
