"""The battery power of a flight condition from the powertrain, cached on a grid
(ROS-free): what the forecasts along a plan (:mod:`.plan_forecast`), the way home
(:mod:`.way_home`), the best speeds (:mod:`.best_speeds`) and the learnt load's climb power
(:mod:`.load_forecast`) ask of the aircraft model."""
from __future__ import annotations

import math

from ..propulsion.aerodynamics import FlightCondition

__all__ = ["PowerModel"]

NAN = math.nan
CLIMB_GRID_AIRSPEED_MPS = 0.5   # climb_power_w's grid: airspeed step [m/s] (bilinear)
CLIMB_GRID_RATE_MPS = 0.1       # climb rate step [m/s] (linear between the nodes)


class PowerModel:
    """Battery power [W] of a flight condition from the powertrain, cached.

    The powertrain's battery state enters only through the ESC's input voltage, so the solve
    is made at a rested nominal pack of the (bucketed) SOC; the cache key is (airspeed,
    climb rate, altitude / ``altitude_step_m``, SOC / ``soc_step``).
    """

    def __init__(self, powertrain, altitude_step_m: float = 10.0, soc_step: float = 0.005,
                 max_entries: int = 20000):
        self.powertrain = powertrain
        self.h_step = float(altitude_step_m)
        self.s_step = float(soc_step)
        self.max_entries = int(max_entries)
        self._cache: dict = {}
        self.solves = 0

    def battery_power_w(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
                        soc: float, bank_angle_rad: float = 0.0) -> float:
        """Battery power incl. the configured payload (NaN if the chain cannot be solved);
        ``bank_angle_rad``: a steady turn (load factor 1/cos)."""
        return self.point(airspeed_mps, climb_rate_mps, altitude_m, soc, bank_angle_rad)[0]

    def climb_power_w(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
                      soc: float) -> float:
        """Battery power [W] a climb (descent: negative) costs above level flight at the same
        airspeed and altitude (NaN if it cannot be solved). Asked once per battery sample
        with a measured flight condition, whose noise made every (airspeed, climb rate) a new
        cache key (2 solves per battery sample on bags/docile): bilinear on a grid instead
        (``CLIMB_GRID_AIRSPEED_MPS`` x ``CLIMB_GRID_RATE_MPS``, the power being smooth in
        both; within 1 W at cruise, test_forecast), so noisy samples around one condition
        share its nodes."""
        fv, fc = airspeed_mps / CLIMB_GRID_AIRSPEED_MPS, climb_rate_mps / CLIMB_GRID_RATE_MPS
        iv, ic = math.floor(fv), math.floor(fc)
        wv, wc = fv - iv, fc - ic
        c0, c1 = ic * CLIMB_GRID_RATE_MPS, (ic + 1) * CLIMB_GRID_RATE_MPS
        out = 0.0
        for v, w in (((iv + 0.0) * CLIMB_GRID_AIRSPEED_MPS, 1.0 - wv),
                     ((iv + 1.0) * CLIMB_GRID_AIRSPEED_MPS, wv)):
            p0 = self.battery_power_w(v, c0, altitude_m, soc)
            p1 = self.battery_power_w(v, c1, altitude_m, soc)
            out += w * (p0 + wc * (p1 - p0) - self.battery_power_w(v, 0.0, altitude_m, soc))
        return out

    def point(self, airspeed_mps: float, climb_rate_mps: float, altitude_m: float,
              soc: float, bank_angle_rad: float = 0.0) -> tuple[float, bool]:
        """(battery power [W], usable: the chain gives it without stall or saturation)."""
        kh = round(altitude_m / self.h_step)
        ks = round(min(max(soc, 0.0), 1.0) / self.s_step)
        key = (round(airspeed_mps, 2), round(climb_rate_mps, 3), kh, ks, round(bank_angle_rad, 3))
        hit = self._cache.get(key)
        if hit is None:
            pt = self.powertrain
            try:
                op = pt.solve(FlightCondition(key[0], key[1], kh * self.h_step, 0.0, key[4]),
                              pt.battery.initial_state(ks * self.s_step))
                p = float(op.battery_power_w)
                hit = (p, not (op.saturated or op.aero.stall)) if math.isfinite(p) \
                    else (NAN, False)
            except (ValueError, ArithmeticError):
                hit = (NAN, False)
            self.solves += 1
            if len(self._cache) >= self.max_entries:
                self._cache.clear()
            self._cache[key] = hit
        return hit
