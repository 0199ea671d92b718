"""The endurance estimate as MAVLink a ground station already shows (opt-in, rate-limited).

* ``BATTERY_STATUS`` with a battery id of its own (``send_battery_id``, default 9, never the
  measured pack's): ``battery_remaining`` = estimated SOC [%], ``time_remaining`` =
  remaining endurance to the reserve [s] (MAVLink: 0 = not provided, so at least 1 s while
  valid), ``charge_state`` from the SOC above the reserve (OK / LOW below 2x the reserve /
  CRITICAL at the reserve / EMERGENCY below half of it), ``voltages[0]`` the last measured pack
  voltage [mV] (QGroundControl hides a battery without a voltage), all else "unknown".
  An invalid estimate is sent with remaining -1, time 0 and charge state UNDEFINED, so a
  ground station never shows a number that should not be used.
* ``NAMED_VALUE_FLOAT`` (names at most 10 characters): ``UP_SOC`` [%], ``UP_END_S``
  endurance [s], ``UP_RANGE_M`` range [m], and from a PlanForecast: ``UP_PNR_S`` time to the
  point of no return [s], ``UP_LANDSOC`` predicted SOC at the end of the plan [%],
  ``UP_RTL_S`` time to fly home [s]. Sent only for finite values.

What each ground station shows: docs/autopilot.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .decode import INT16_MAX, UINT16_MAX
from .mission_sync import Request

MAV_BATTERY_FUNCTION_ALL = 1
MAV_BATTERY_TYPE_LIPO = 1
CHARGE_UNDEFINED, CHARGE_OK, CHARGE_LOW, CHARGE_CRITICAL, CHARGE_EMERGENCY = 0, 1, 2, 3, 4
INT32_MAX = 2**31 - 1


@dataclass(frozen=True)
class Estimate:
    """The fields of an EnduranceEstimate the report needs (SI, SOC in [0, 1])."""

    valid: bool
    soc: float
    endurance_s: float
    range_m: float
    reserve_soc: float


@dataclass(frozen=True)
class Forecast:
    """The fields of a PlanForecast the report needs."""

    valid: bool
    point_of_no_return_s: float
    landing_soc: float
    return_time_s: float


def _finite(v: float) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def charge_state(soc: float, reserve_soc: float) -> int:
    if not _finite(soc):
        return CHARGE_UNDEFINED
    r = reserve_soc if _finite(reserve_soc) else 0.0
    if soc < 0.5 * r:
        return CHARGE_EMERGENCY
    if soc <= r:
        return CHARGE_CRITICAL
    if soc < 2.0 * r:
        return CHARGE_LOW
    return CHARGE_OK


def battery_status(est: Estimate, battery_id: int, voltage_v: float) -> Request:
    ok = est.valid and _finite(est.soc)
    mv = int(round(voltage_v * 1000.0)) if _finite(voltage_v) and 0 < voltage_v < 65.5 \
        else UINT16_MAX
    remaining = int(round(min(max(est.soc, 0.0), 1.0) * 100.0)) if ok else -1
    t_rem = 0
    if ok and _finite(est.endurance_s):
        t_rem = int(min(max(round(est.endurance_s), 1), INT32_MAX))
    return Request("battery_status_send", {
        "id": int(battery_id), "battery_function": MAV_BATTERY_FUNCTION_ALL,
        "type": MAV_BATTERY_TYPE_LIPO, "temperature": INT16_MAX,
        "voltages": [mv] + [UINT16_MAX] * 9, "current_battery": -1, "current_consumed": -1,
        "energy_consumed": -1, "battery_remaining": remaining, "time_remaining": t_rem,
        "charge_state": charge_state(est.soc, est.reserve_soc) if ok else CHARGE_UNDEFINED,
        "voltages_ext": [0, 0, 0, 0], "mode": 0, "fault_bitmask": 0})


def named_values(est: Estimate | None, fc: Forecast | None, time_boot_ms: int
                 ) -> list[Request]:
    vals: list[tuple[str, float]] = []
    if est is not None and est.valid:
        vals += [("UP_SOC", est.soc * 100.0), ("UP_END_S", est.endurance_s),
                 ("UP_RANGE_M", est.range_m)]
    if fc is not None and fc.valid:
        vals += [("UP_PNR_S", fc.point_of_no_return_s), ("UP_LANDSOC", fc.landing_soc * 100.0),
                 ("UP_RTL_S", fc.return_time_s)]
    t = int(time_boot_ms) & 0xFFFFFFFF
    return [Request("named_value_float_send", {"time_boot_ms": t, "name": n.encode("ascii"),
                                                "value": float(v)})
            for n, v in vals if _finite(v)]


class RateLimiter:
    """At most one send per ``period_s`` (time passed in)."""

    def __init__(self, period_s: float):
        self.period_s = float(period_s)
        self._next = -math.inf

    def ready(self, now_s: float) -> bool:
        if now_s < self._next:
            return False
        self._next = now_s + self.period_s
        return True
