"""The autopilot's flight mode, and the plan it is flying in it (ROS-free).

A downloaded mission is the flight ahead only while the autopilot flies it. In its other
modes the flight ahead is another one:

=========  ==========================================  ==================================
kind       modes (ArduCopter / ArduPlane / PX4)        the plan published
=========  ==========================================  ==================================
mission    AUTO, AUTO_RTL / AUTO / Mission             the mission (from its current item)
return     RTL, SMART_RTL / RTL, QRTL / Return         a cruise home from here at the
                                                       cruise speed, and a landing there
                                                       (a fixed wing without VTOL landing
                                                       loiters at home: no landing leg,
                                                       the forecast holds level flight
                                                       there after the plan)
land       LAND / QLAND, LOITER_ALT_QLAND / Land,      a landing here
           Precision land
other      LOITER, POSHOLD, GUIDED, manual modes /     none (an empty plan where it
           LOITER, CIRCLE, FBWA, ... / Hold, Position  replaces one: the pilot, a companion
           ...                                         or a hold decides what comes; the
                                                       forecasts without a plan: the
                                                       learnt load)
unknown    no custom mode (a generic autopilot, or     the mission, as before this module
           MAV_MODE_FLAG_CUSTOM_MODE_ENABLED unset),   (nothing says it is not flown)
           an unknown number, a disarmed vehicle
=========  ==========================================  ==================================

A disarmed vehicle keeps the mission (the pre-flight view: "will this mission fit?"). Not
modelled: the climb to RTL_ALT / RTL_RETURN_ALT before a return (the way home is flown at the
present altitude) and a fixed wing's landing pattern.
Sources: MAVLink HEARTBEAT ``custom_mode`` (live bridge and ``.tlog``), ArduPilot DataFlash
``MODE`` records (``Mode``) with ``ARM`` records (``ArmState``), a PX4 ULog's
``vehicle_status`` (``nav_state``, ``arming_state``: PX4 does not log the mission, so a ULog
gives the plans of the return and the landing only); PX4's custom mode is
main mode << 16 | sub mode << 24 (``px4_custom_mode.h``). A plan published for a mode is
named ``autopilot <MODE>`` and its notes say why; :class:`ModePlans` sits between the mission
planner and what is published.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ..forecast.plan import KIND_CRUISE, KIND_LAND, Leg
from .bridge_plan import PlanOut, hovers
from .mission_legs import ground_distance_m

__all__ = ["FlightMode", "ModePlans", "UNKNOWN_MODE", "flight_mode", "from_heartbeat",
           "px4_nav_state"]

NAN = math.nan
MISSION, RETURN, LAND, OTHER, UNKNOWN = "mission", "return", "land", "other", "unknown"
VTOL_RETURNS = ("QRTL",)       # returns that land vertically whatever the vehicle type says

_COPTER = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: ("AUTO", MISSION), 4: "GUIDED",
           5: "LOITER", 6: ("RTL", RETURN), 7: "CIRCLE", 9: ("LAND", LAND), 11: "DRIFT",
           13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 16: "POSHOLD", 17: "BRAKE", 18: "THROW",
           19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: ("SMART_RTL", RETURN), 22: "FLOWHOLD",
           23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: ("AUTOROTATE", LAND),
           27: ("AUTO_RTL", MISSION), 28: "TURTLE"}
_PLANE = {0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA",
          6: "FBWB", 7: "CRUISE", 8: "AUTOTUNE", 10: ("AUTO", MISSION), 11: ("RTL", RETURN),
          12: "LOITER", 13: "TAKEOFF", 14: "AVOID_ADSB", 15: "GUIDED", 17: "QSTABILIZE",
          18: "QHOVER", 19: "QLOITER", 20: ("QLAND", LAND), 21: ("QRTL", RETURN),
          22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL", 25: ("LOITER_ALT_QLAND", LAND)}
_PX4_MAIN = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 5: "ACRO", 6: "OFFBOARD",
             7: "STABILIZED", 8: "RATTITUDE"}
# PX4 vehicle_status.nav_state (a ULog's): the navigator's state, not the custom mode
_PX4_NAV_STATE = {0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: ("AUTO_MISSION", MISSION),
                  4: "AUTO_LOITER", 5: ("AUTO_RTL", RETURN), 10: "ACRO", 12: "DESCEND",
                  13: "TERMINATION", 14: "OFFBOARD", 15: "STAB", 17: "AUTO_TAKEOFF",
                  18: ("AUTO_LAND", LAND), 19: "AUTO_FOLLOW_TARGET",
                  20: ("AUTO_PRECLAND", LAND), 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF"}
_PX4_AUTO = {1: "AUTO_READY", 2: "AUTO_TAKEOFF", 3: "AUTO_LOITER", 4: ("AUTO_MISSION", MISSION),
             5: ("AUTO_RTL", RETURN), 6: ("AUTO_LAND", LAND), 7: "AUTO_RTGS",
             8: "AUTO_FOLLOW_TARGET", 9: ("AUTO_PRECLAND", LAND), 10: "AUTO_VTOL_TAKEOFF"}


@dataclass(frozen=True)
class FlightMode:
    name: str           # the autopilot's name of the mode ("AUTO", "LOITER", "mode 42")
    kind: str           # mission / return / land / other / unknown (module docstring)


UNKNOWN_MODE = FlightMode("", UNKNOWN)


def _entry(table: dict, number: int) -> FlightMode:
    e = table.get(number)
    if e is None:
        return FlightMode(f"mode {number}", UNKNOWN)
    return FlightMode(*e) if isinstance(e, tuple) else FlightMode(e, OTHER)


def flight_mode(flavour: str, fixed_wing: bool, custom_mode: int) -> FlightMode:
    """The mode of an autopilot's custom mode number (``flavour``: px4 / ardupilot)."""
    cm = int(custom_mode)
    if flavour == "ardupilot":
        return _entry(_PLANE if fixed_wing else _COPTER, cm)
    if flavour == "px4":
        main, sub = (cm >> 16) & 0xFF, (cm >> 24) & 0xFF
        return _entry(_PX4_AUTO, sub) if main == 4 else _entry(_PX4_MAIN, main)
    return UNKNOWN_MODE


def px4_nav_state(nav_state: int) -> FlightMode:
    """The mode of a PX4 ``vehicle_status.nav_state`` (ULog)."""
    return _entry(_PX4_NAV_STATE, int(nav_state))


def from_heartbeat(hb) -> FlightMode:
    """A decoded HEARTBEAT's mode (unknown without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)."""
    if hb is None or not hb.custom_mode_enabled:
        return UNKNOWN_MODE
    return flight_mode(hb.flavour, hb.fixed_wing, hb.custom_mode)


class ModePlans:
    """Between the mission planner and the plans published: ``mission(plan)`` for every
    mission plan the planner makes (returns what to publish now), ``on_mode(...)`` for every
    mode / arming report (returns the plan of a new mode, or the mission again). A plan
    without legs is published only when there is something to say it replaces (a mission
    known, or a plan published before): a log without a mission flown in manual modes gets
    none."""

    def __init__(self):
        self.mode = UNKNOWN_MODE
        self.armed: bool | None = None
        self.mission_plan = None        # the planner's latest PlanOut
        self.published = None           # the last PlanOut published
        self._where = (NAN, (NAN, NAN, NAN), None, NAN, False)   # the last on_mode's context

    @property
    def flying_mission(self) -> bool:
        return self.armed is False or self.mode.kind in (MISSION, UNKNOWN)

    def mission(self, plan) -> list:
        first = self.mission_plan is None
        self.mission_plan = plan
        if self.flying_mission:
            return self._publish(plan)
        if first and self.published is None:    # known now, not flown: say so
            t_s, here, home, speed, hov = self._where
            return self._publish(mode_plan(self.mode, max(t_s, plan.t_s), here, home, speed,
                                           hov))
        return []

    def on_heartbeat(self, hb, t_s: float, here, home, speed_mps: float) -> list:
        """:meth:`on_mode` of a decoded HEARTBEAT (its mode, arming and vehicle type)."""
        return self.on_mode(from_heartbeat(hb), hb.armed, t_s, here, home, speed_mps, hovers(hb))

    def on_mode(self, mode: FlightMode, armed: bool | None, t_s: float, here, home,
                speed_mps: float, hovers: bool) -> list:
        """``here``: (latitude, longitude, altitude AMSL) of the vehicle (NaNs: unknown),
        ``home``: decode.Home or None; ``speed_mps``: the cruise speed; ``hovers``: a
        multirotor (or a VTOL landing)."""
        self._where = (t_s, here, home, speed_mps, hovers)
        if mode == self.mode and armed == self.armed:
            return []
        was = self.flying_mission
        self.mode, self.armed = mode, armed
        if self.flying_mission:
            if was or (self.mission_plan is None and self.published is None):
                return []
            if self.mission_plan is None:       # a mode's plan was sent: cleared
                return self._publish(PlanOut(t_s, f"autopilot {mode.name}".rstrip(), [], -1, [
                    "no mission known (not downloaded, or not in the log)"]))
            return self._publish(replace(self.mission_plan, t_s=t_s,
                                         active_leg_elapsed_s=NAN))
        plan = mode_plan(mode, t_s, here, home, speed_mps, hovers)
        if not plan.legs and self.mission_plan is None and self.published is None:
            return []                           # nothing to replace
        return self._publish(plan)

    def _publish(self, plan) -> list:
        self.published = plan
        return [plan]


def mode_plan(mode: FlightMode, t_s: float, here, home, speed_mps: float, hovers: bool):
    """The PlanOut of a mode that is not the mission (module docstring)."""
    lat, lon, alt = here
    name = f"autopilot {mode.name}"
    if mode.kind == RETURN:
        legs, notes = _return_from_here(lat, lon, alt, home, speed_mps,
                                        hovers or mode.name in VTOL_RETURNS)
        notes.insert(0, f"{mode.name}: returning home, the mission is not being flown")
    elif mode.kind == LAND:
        legs = [Leg(KIND_LAND, speed_mps, home.altitude_m if home is not None else NAN,
                    length_m=0.0, latitude_deg=lat, longitude_deg=lon)]
        notes = [f"{mode.name}: landing here, the mission is not being flown"]
    else:
        legs, notes = [], [f"{mode.name}: the mission is not being flown (no plan: the "
                           "forecasts without one)"]
    return PlanOut(t_s, name, legs, 0 if legs else -1, notes, 0.0 if legs else NAN)


def _return_from_here(lat: float, lon: float, alt: float, home, speed_mps: float,
                      hovers: bool) -> tuple[list, list]:
    if home is None:
        return [], ["home unknown: the way home has no length"]
    length = ground_distance_m(lat, lon, home.latitude_deg, home.longitude_deg) \
        if math.isfinite(lat) and math.isfinite(lon) else NAN
    notes = [] if math.isfinite(length) else ["position unknown: the way home has no length"]
    legs = [Leg(KIND_CRUISE, speed_mps, alt if math.isfinite(alt) else home.altitude_m,
                length_m=length, latitude_deg=home.latitude_deg,
                longitude_deg=home.longitude_deg)]
    if hovers:
        legs.append(Leg(KIND_LAND, speed_mps, home.altitude_m, length_m=0.0,
                        latitude_deg=home.latitude_deg, longitude_deg=home.longitude_deg))
    else:
        notes.append("a fixed wing loiters at home after its return (no landing leg)")
    return legs, notes
