"""Downloaded mission items -> plan legs (the fields of ``uav_prop_msgs/MissionLeg``).

Navigation commands read (MAV_CMD): NAV_WAYPOINT (16; a hold time param1 adds a loiter),
NAV_LOITER_UNLIM (17, duration inf), NAV_LOITER_TURNS (18; turns x 2 pi radius / airspeed),
NAV_LOITER_TIME (19), NAV_RETURN_TO_LAUNCH (20; a cruise home and a landing),
NAV_LAND (21), NAV_TAKEOFF (22), NAV_LOITER_TO_ALT (31), VTOL_TAKEOFF (84), VTOL_LAND (85);
DO_CHANGE_SPEED (178, airspeed type) sets the airspeed of the following legs. Other DO_/
CONDITION_ items do not move the aircraft and are skipped; DO_JUMP is not unrolled (both go
into ``notes``).

Altitudes: frames GLOBAL(_INT) are AMSL; RELATIVE_ALT(_INT) are above home (home AMSL added;
NaN while home is unknown); TERRAIN_ALT(_INT) are taken as relative to home (no terrain
model; a note says so). Latitude/longitude 0/0 means "here" (ArduPilot) -> no horizontal
motion. ArduPilot's item 0 is the home position, not a waypoint: it is skipped (and used as
home when no HOME_POSITION came). Airspeed of a leg = the last DO_CHANGE_SPEED airspeed, else
``cruise_airspeed_mps`` (the autopilot's cruise parameter; NaN if it is not known).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..forecast.plan import KIND_CLIMB, KIND_CRUISE, KIND_LAND, KIND_LOITER, Leg
from .decode import Home
from .mission_sync import MissionItem

NAN = math.nan
EARTH_RADIUS_M = 6_371_008.8

CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME = 16, 17, 18, 19
CMD_RTL, CMD_LAND, CMD_TAKEOFF, CMD_LOITER_TO_ALT = 20, 21, 22, 31
CMD_VTOL_TAKEOFF, CMD_VTOL_LAND = 84, 85
CMD_DO_JUMP, CMD_DO_CHANGE_SPEED = 177, 178
FRAMES_AMSL = (0, 5)
FRAMES_RELATIVE = (3, 6)
FRAMES_TERRAIN = (10, 11)


@dataclass
class Plan:
    legs: list[Leg]
    notes: list[str]
    home: Home | None


def ground_distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    """Great-circle distance (haversine, spherical Earth) [m]; NaN if a point is unknown."""
    if not all(math.isfinite(v) for v in (lat1, lon1, lat2, lon2)):
        return NAN
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2.0 * EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(a)))


def legs_from_items(items: list[MissionItem], flavour: str, home: Home | None,
                    cruise_airspeed_mps: float = NAN,
                    default_loiter_radius_m: float = 80.0) -> Plan:
    """See the module docstring."""
    notes: list[str] = []
    items, home = _without_ardupilot_home(sorted(items, key=lambda it: it.seq), flavour, home)
    home_alt = home.altitude_m if home is not None else NAN
    lat, lon = (home.latitude_deg, home.longitude_deg) if home is not None else (NAN, NAN)
    alt = home_alt
    speed = cruise_airspeed_mps
    legs: list[Leg] = []
    terrain_noted = False

    def target(it: MissionItem) -> float:
        nonlocal terrain_noted
        if it.frame in FRAMES_AMSL:
            return it.z
        if it.frame in FRAMES_TERRAIN and not terrain_noted:
            notes.append("terrain-relative altitudes taken as relative to home")
            terrain_noted = True
        return home_alt + it.z

    def move(it: MissionItem) -> tuple[float, float, float]:
        """Ground length to the item's position (0 for 'here'), and its lat/lon."""
        if it.latitude_deg == 0.0 and it.longitude_deg == 0.0:
            return 0.0, lat, lon
        return ground_distance_m(lat, lon, it.latitude_deg, it.longitude_deg), \
            it.latitude_deg, it.longitude_deg

    def loiter_s(turns: float, radius_m: float) -> float:
        r = abs(radius_m) if radius_m else default_loiter_radius_m
        return 2.0 * math.pi * r * max(turns, 0.0) / speed if speed > 0 else NAN

    for it in items:
        c, seq = it.command, it.seq
        if c == CMD_DO_CHANGE_SPEED:
            speed = _changed_speed(it, speed, notes)
            continue
        if c in (CMD_TAKEOFF, CMD_VTOL_TAKEOFF):
            alt = target(it)
            legs.append(Leg(KIND_CLIMB, speed, alt, autopilot_item_index=seq,
                            latitude_deg=lat, longitude_deg=lon))
        elif c in (CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME,
                   CMD_LOITER_TO_ALT):
            length, lat, lon = move(it)
            alt = target(it)
            kind = KIND_CLIMB if c == CMD_LOITER_TO_ALT else KIND_CRUISE
            legs.append(Leg(kind, speed, alt, length_m=length, latitude_deg=lat,
                            longitude_deg=lon, autopilot_item_index=seq))
            dur = {CMD_WAYPOINT: it.param1 if it.param1 > 0 else 0.0,
                   CMD_LOITER_UNLIM: math.inf, CMD_LOITER_TIME: max(it.param1, 0.0),
                   CMD_LOITER_TURNS: loiter_s(it.param1, it.param3)}.get(c, 0.0)
            if dur != 0.0:
                legs.append(Leg(KIND_LOITER, speed, alt, duration_s=dur, latitude_deg=lat,
                                longitude_deg=lon, autopilot_item_index=seq))
            if c == CMD_LOITER_UNLIM:
                notes.append(f"item {seq}: unlimited loiter (duration inf)")
        elif c == CMD_RTL:
            legs += _return_legs(seq, home, lat, lon, alt, speed, notes)
            lat, lon = (home.latitude_deg, home.longitude_deg) if home else (NAN, NAN)
        elif c in (CMD_LAND, CMD_VTOL_LAND):
            length, lat, lon = move(it)
            alt = target(it) if it.frame in FRAMES_AMSL or it.z else home_alt
            legs.append(Leg(KIND_LAND, speed, alt, length_m=length, latitude_deg=lat,
                            longitude_deg=lon, autopilot_item_index=seq))
        elif c == CMD_DO_JUMP:
            notes.append(f"item {seq}: DO_JUMP to {int(it.param1)} x{int(it.param2)} not "
                         f"unrolled")
        else:
            continue
        if legs and legs[-1].kind == KIND_LAND:
            if any(i.seq > seq and i.command in _NAV for i in items):
                notes.append(f"item {seq}: items after the landing ignored")
            break
    if not math.isfinite(cruise_airspeed_mps) and any(
            not math.isfinite(leg.airspeed_mps) for leg in legs):
        notes.append("cruise airspeed unknown: legs without a speed item have airspeed NaN")
    return Plan(legs, notes, home)


def _without_ardupilot_home(items: list[MissionItem], flavour: str, home: Home | None
                            ) -> tuple[list[MissionItem], Home | None]:
    """ArduPilot's item 0 is home, not a waypoint: dropped, and used as home if none came."""
    if flavour == "ardupilot" and items and items[0].seq == 0:
        h = items[0]
        if home is None and (h.latitude_deg or h.longitude_deg):
            home = Home(h.latitude_deg, h.longitude_deg, h.z)
        items = items[1:]
    return items, home


def _changed_speed(it: MissionItem, speed: float, notes: list[str]) -> float:
    """The airspeed after a DO_CHANGE_SPEED item (other speed types: noted, ignored)."""
    if int(it.param1) == 0 and it.param2 > 0:
        return it.param2
    if it.param2 > 0:
        notes.append(f"item {it.seq}: DO_CHANGE_SPEED of speed type {int(it.param1)} "
                     f"(not airspeed) ignored")
    return speed


def _return_legs(seq: int, home: Home | None, lat: float, lon: float, alt: float,
                 speed: float, notes: list[str]) -> list[Leg]:
    """RTL: a cruise home (length NaN while home is unknown) and a landing there."""
    if home is None:
        notes.append(f"item {seq}: RTL with home unknown: no length")
    length = ground_distance_m(lat, lon, home.latitude_deg, home.longitude_deg) \
        if home is not None else NAN
    home_alt = home.altitude_m if home is not None else NAN
    lat, lon = (home.latitude_deg, home.longitude_deg) if home else (NAN, NAN)
    return [Leg(KIND_CRUISE, speed, alt, length_m=length, latitude_deg=lat,
                longitude_deg=lon, autopilot_item_index=seq),
            Leg(KIND_LAND, speed, home_alt, length_m=0.0, latitude_deg=lat,
                longitude_deg=lon, autopilot_item_index=seq)]


_NAV = frozenset({CMD_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TURNS, CMD_LOITER_TIME, CMD_RTL,
                  CMD_LAND, CMD_TAKEOFF, CMD_LOITER_TO_ALT, CMD_VTOL_TAKEOFF, CMD_VTOL_LAND})


def active_leg(legs: list[Leg], current_item: int) -> int:
    """Index of the first leg that ends at or after the autopilot's current item; -1 if
    none (not started, or past the plan)."""
    if current_item < 0:
        return -1
    for i, leg in enumerate(legs):
        if leg.autopilot_item_index >= current_item:
            return i
    return -1

