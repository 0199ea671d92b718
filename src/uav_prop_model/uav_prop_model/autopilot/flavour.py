"""PX4 vs ArduPilot: the cruise-speed parameter and its fetch (PARAM_REQUEST_READ).

Cruise airspeed parameters, tried in order until one answers (``PARAM_VALUE``):

============  =============  =================================================  ======
autopilot     vehicle        parameter                                          unit
============  =============  =================================================  ======
PX4           fixed wing     ``FW_AIRSPD_TRIM`` (trim = cruise airspeed)        m/s
PX4           multicopter    ``MPC_XY_CRUISE``                                  m/s
ArduPilot     plane          ``AIRSPEED_CRUISE`` (4.5+), ``TRIM_ARSPD_CM`` (<4.5) m/s, cm/s
ArduPilot     copter         ``WPNAV_SPEED``                                    cm/s
============  =============  =================================================  ======

A multicopter's value is a horizontal cruise speed, used the same way (the plan's speed).
Other differences the bridge handles: ArduPilot's mission item 0 is home
(:mod:`.mission_legs`); ArduPilot sends ``WIND`` (direction/speed), PX4 ``WIND_COV``
(components); both send ``BATTERY_STATUS`` and ``SYS_STATUS`` (:mod:`.decode`).
:func:`rate_requests`: the bridge's SET_MESSAGE_INTERVAL requests (with the wind message of
the flavour).
"""
from __future__ import annotations

import math

from .mission_sync import Request

NAN = math.nan

# (parameter name, factor to m/s)
CRUISE_PARAMS = {
    ("px4", True): (("FW_AIRSPD_TRIM", 1.0),),
    ("px4", False): (("MPC_XY_CRUISE", 1.0),),
    ("ardupilot", True): (("AIRSPEED_CRUISE", 1.0), ("TRIM_ARSPD_CM", 0.01)),
    ("ardupilot", False): (("WPNAV_SPEED", 0.01),),
}


def cruise_params(flavour: str, fixed_wing: bool) -> tuple[tuple[str, float], ...]:
    """The (name, scale to m/s) candidates for an autopilot; () for an unknown one."""
    return CRUISE_PARAMS.get((flavour, bool(fixed_wing)), ())


class CruiseSpeedFetch:
    """Ask for the cruise parameter(s) one by one; ``value_mps`` once one is answered.

    ``start`` -> PARAM_REQUEST_READ of the first candidate; no answer within ``timeout_s``
    -> resend once, then the next candidate; all silent -> ``failed`` (value NaN)."""

    def __init__(self, candidates, target_system: int, target_component: int,
                 timeout_s: float = 1.0, tries_per_name: int = 2):
        self.candidates = tuple(candidates)
        self.target_system, self.target_component = int(target_system), int(target_component)
        self.timeout_s = float(timeout_s)
        self.tries_per_name = int(tries_per_name)
        self.value_mps = NAN
        self.name = ""
        self._i = 0
        self._tries = 0
        self._deadline = math.inf
        self.failed = not self.candidates

    @property
    def done(self) -> bool:
        return math.isfinite(self.value_mps) or self.failed

    def start(self, now_s: float) -> list[Request]:
        self._i, self._tries = 0, 0
        self.failed = not self.candidates
        return [] if self.failed else self._request(now_s)

    def tick(self, now_s: float) -> list[Request]:
        if self.done or now_s < self._deadline:
            return []
        if self._tries >= self.tries_per_name:
            self._i, self._tries = self._i + 1, 0
            if self._i >= len(self.candidates):
                self.failed = True
                self._deadline = math.inf
                return []
        return self._request(now_s)

    def on_param(self, name: str, value: float) -> bool:
        """A PARAM_VALUE; True if it answered one of the candidates."""
        for cand, scale in self.candidates:
            if name == cand and math.isfinite(value) and value > 0:
                self.value_mps, self.name = value * scale, cand
                self._deadline = math.inf
                return True
        return False

    def _request(self, now_s: float) -> list[Request]:
        self._tries += 1
        self._deadline = now_s + self.timeout_s
        name = self.candidates[self._i][0]
        return [Request("param_request_read_send", {
            "target_system": self.target_system, "target_component": self.target_component,
            "param_id": name.encode("ascii"), "param_index": -1})]


MAV_CMD_SET_MESSAGE_INTERVAL = 511
MSG_IDS = {"SYS_STATUS": 1, "SCALED_PRESSURE": 29, "GLOBAL_POSITION_INT": 33,
           "MISSION_CURRENT": 42, "VFR_HUD": 74, "BATTERY_STATUS": 147, "WIND": 168,
           "WIND_COV": 231, "HOME_POSITION": 242, "EXTENDED_SYS_STATE": 245}


def rate_requests(c, hb) -> list[Request]:
    """SET_MESSAGE_INTERVAL requests of the bridge's message rates (``c``: its
    BridgeConfig) to the autopilot of heartbeat ``hb`` (WIND_COV on PX4, WIND on ArduPilot)."""
    wind = "WIND_COV" if hb.flavour == "px4" else "WIND"
    want = {"VFR_HUD": c.flight_rate_hz, "BATTERY_STATUS": c.battery_rate_hz,
            "GLOBAL_POSITION_INT": c.position_rate_hz, "SCALED_PRESSURE": 2.0,
            "HOME_POSITION": 0.5, wind: 1.0, "EXTENDED_SYS_STATE": 1.0,
            "MISSION_CURRENT": 1.0}
    if c.battery_source != "battery_status":
        want["SYS_STATUS"] = c.battery_rate_hz
    return [Request("command_long_send", {
        "target_system": hb.system_id, "target_component": hb.component_id,
        "command": MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0,
        "param1": float(MSG_IDS[name]), "param2": 1e6 / hz, "param3": 0.0, "param4": 0.0,
        "param5": 0.0, "param6": 0.0, "param7": 0.0}) for name, hz in want.items()]
