"""Downloaded mission items -> plan legs (the fields of ``uav_prop_msgs/MissionLeg``), in
the order the autopilot flies them.

Navigation commands read (MAV_CMD): NAV_WAYPOINT (16) and SPLINE_WAYPOINT (82) (an
acceptance radius param2 shortens the leg; a hold time param1 adds a loiter),
NAV_LOITER_UNLIM (17, duration inf), NAV_LOITER_TURNS (18; turns x 2 pi radius / airspeed),
NAV_LOITER_TIME (19), NAV_RETURN_TO_LAUNCH (20; a cruise home and a landing), NAV_LAND (21),
NAV_TAKEOFF (22), NAV_LOITER_TO_ALT (31), NAV_DELAY (93; a hold of param1 seconds; a time of
day, param1 -1, is said and taken as 0), VTOL_TAKEOFF (84), VTOL_LAND (85). DO_CHANGE_SPEED
(178, airspeed type) sets the airspeed of the following legs; DO_VTOL_TRANSITION (3000) is
named in ``notes``. DO_JUMP (177: to item param1, param2 more times) is expanded the way
AP_Mission/PX4 do it: the jump is taken param2 times, then passed; -1 = forever, unrolled up
to ``max_legs`` legs (said: the plan's end is then that limit, not the mission's). Every other
item is named in ``notes`` (does not move the aircraft / not modelled), never dropped silently.

Loiters carry their circle as ``turn_radius_m`` (param3, else ``default_loiter_radius_m``):
the forecast flies it at the coordinated-turn bank (load factor 1/cos(phi)). A multirotor
(``hovers``) holds position on a timed/unlimited loiter, a NAV_DELAY or a waypoint hold (no
circle, airspeed 0: a hover, which the forecast flies at 0 m/s); LOITER_TURNS circles for
every vehicle.

A landing (LAND, VTOL_LAND, RTL) ends the mission, as ArduPilot does it (AP_Mission
``continue_after_land_check_for_takeoff``, ModeAuto ``verify_land``): when the landing is
complete the vehicle disarms and the mission stays at that item, unless MIS_OPTIONS bit 2
(``continue_after_land``) is set and the next navigation item (NAV_DELAY skipped, DO_JUMP
followed) is a TAKEOFF/VTOL_TAKEOFF. The items after a stop are named in ``notes`` (flown
only after a re-arm in AUTO). ``current_item``: the mission's current item (MISSION_CURRENT);
the plan starts there (the jumps before it are taken as not yet used).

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
CMD_SPLINE_WAYPOINT, CMD_VTOL_TAKEOFF, CMD_VTOL_LAND, CMD_DELAY = 82, 84, 85, 93
CMD_DO_JUMP, CMD_DO_CHANGE_SPEED, CMD_DO_VTOL_TRANSITION = 177, 178, 3000
NAV_LAST = 95                       # AP_Mission: navigation commands are ids <= 95
FRAMES_AMSL = (0, 5)
FRAMES_RELATIVE = (3, 6)
FRAMES_TERRAIN = (10, 11)
_TAKEOFFS = (CMD_TAKEOFF, CMD_VTOL_TAKEOFF)
_LANDINGS = (CMD_LAND, CMD_VTOL_LAND, CMD_RTL)
_PASSIVE = {80: "NAV_ROI", 112: "CONDITION_DELAY", 113: "CONDITION_CHANGE_ALT",
            114: "CONDITION_DISTANCE", 115: "CONDITION_YAW", 176: "DO_SET_MODE",
            179: "DO_SET_HOME", 181: "DO_SET_RELAY", 183: "DO_SET_SERVO",
            184: "DO_REPEAT_SERVO", 189: "DO_LAND_START", 201: "DO_SET_ROI",
            202: "DO_DIGICAM_CONFIGURE", 203: "DO_DIGICAM_CONTROL", 205: "DO_MOUNT_CONTROL",
            206: "DO_SET_CAM_TRIGG_DIST", 211: "DO_GRIPPER", 218: "DO_AUX_FUNCTION",
            530: "SET_CAMERA_MODE", 1000: "DO_GIMBAL_MANAGER_PITCHYAW",
            2000: "IMAGE_START_CAPTURE", 2001: "IMAGE_STOP_CAPTURE",
            2500: "VIDEO_START_CAPTURE", 2501: "VIDEO_STOP_CAPTURE"}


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
                    cruise_airspeed_mps: float = NAN, default_loiter_radius_m: float = 80.0,
                    *, hovers: bool = False, continue_after_land: bool = False,
                    current_item: int = -1, max_legs: int = 500) -> Plan:
    """See the module docstring."""
    notes: list[str] = []
    items, home = _without_ardupilot_home(sorted(items, key=lambda it: it.seq), flavour, home)
    w = _Walker(home, cruise_airspeed_mps, default_loiter_radius_m, hovers, notes)
    start = next((k for k, it in enumerate(items) if it.seq == current_item), 0)
    if current_item > 0 and start > 0:
        notes.append(f"plan from the current item {current_item} (jumps before it taken as "
                     f"not yet used)")
    for k, it in _flown(items, start, notes, max_legs):
        if not w.item(it):
            continue
        if continue_after_land and it.command != CMD_RTL and _takeoff_next(items, k + 1):
            notes.append(f"item {it.seq}: the mission continues after the landing "
                         f"(MIS_OPTIONS bit 2, a takeoff next)")
            continue
        after = [i.seq for i in items if i.seq > it.seq]
        if after:
            rng = f"s {after[0]}-{after[-1]}" if len(after) > 1 else f" {after[0]}"
            why = "" if it.command == CMD_RTL else \
                " (MIS_OPTIONS bit 2 unset or no takeoff next)"
            notes.append(f"item {it.seq}: the mission ends when this landing is complete"
                         f"{why}: item{rng} flown only after a re-arm")
        break
    legs = w.legs
    if len(legs) >= max_legs:
        legs = legs[:max_legs]
        notes.append(f"plan cut at {max_legs} legs (the mission's end lies beyond)")
    if not math.isfinite(cruise_airspeed_mps) and any(
            not math.isfinite(leg.airspeed_mps) for leg in legs):
        notes.append("cruise airspeed unknown: legs without a speed item have airspeed NaN")
    return Plan(legs, notes, home)


def _flown(items: list[MissionItem], start: int, notes: list[str], max_legs: int):
    """(index, item) in the order the autopilot executes them, DO_JUMPs taken (see module);
    stops after ``max_legs`` x 4 items (a jump loop that never ends)."""
    index = {it.seq: k for k, it in enumerate(items)}
    taken: dict[int, int] = {}
    k, steps = start, 0
    while k < len(items):
        steps += 1
        if steps > 4 * max_legs:
            notes.append(f"mission walk stopped after {4 * max_legs} items (a DO_JUMP loop)")
            return
        it = items[k]
        if it.command != CMD_DO_JUMP:
            yield k, it
            k += 1
            continue
        target, repeat = int(it.param1), int(it.param2)
        n = taken.get(it.seq, 0)
        if target not in index:
            if n == 0:
                notes.append(f"item {it.seq}: DO_JUMP to item {target}, not in the mission: "
                             f"passed")
            taken[it.seq] = 1
            k += 1
        elif repeat < 0 or n < repeat:
            if repeat < 0 and n == 0:
                notes.append(f"item {it.seq}: DO_JUMP to {target} repeats forever: unrolled "
                             f"up to the plan's {max_legs}-leg limit")
            taken[it.seq] = n + 1
            k = index[target]
        else:
            k += 1


def _takeoff_next(items: list[MissionItem], k: int) -> bool:
    """AP_Mission ``is_takeoff_next``: the next navigation items (NAV_DELAY skipped, DO_JUMP
    followed, at most 16) reach a takeoff before any other navigation item."""
    index = {it.seq: i for i, it in enumerate(items)}
    for _ in range(16):
        while k < len(items) and items[k].command > NAV_LAST:
            k = index.get(int(items[k].param1), k + 1) \
                if items[k].command == CMD_DO_JUMP and int(items[k].param2) != 0 else k + 1
        if k >= len(items):
            return False
        if items[k].command in _TAKEOFFS:
            return True
        if items[k].command != CMD_DELAY:
            return False
        k += 1
    return False


class _Walker:
    """Where the aircraft is along the mission, and the legs so far."""

    def __init__(self, home: Home | None, cruise: float, radius: float, hovers: bool,
                 notes: list[str]):
        self.home, self.notes, self.hovers = home, notes, hovers
        self.radius = radius
        self.home_alt = home.altitude_m if home is not None else NAN
        self.lat, self.lon = (home.latitude_deg, home.longitude_deg) if home else (NAN, NAN)
        self.alt, self.speed = self.home_alt, cruise
        self.legs: list[Leg] = []
        self.terrain_noted = False

    def target(self, it: MissionItem) -> float:
        if it.frame in FRAMES_AMSL:
            return it.z
        if it.frame in FRAMES_TERRAIN and not self.terrain_noted:
            self.notes.append("terrain-relative altitudes taken as relative to home")
            self.terrain_noted = True
        return self.home_alt + it.z

    def move(self, it: MissionItem) -> float:
        """Ground length to the item's position (0 for 'here'); the position is updated."""
        if it.latitude_deg == 0.0 and it.longitude_deg == 0.0:
            return 0.0
        d = ground_distance_m(self.lat, self.lon, it.latitude_deg, it.longitude_deg)
        self.lat, self.lon = it.latitude_deg, it.longitude_deg
        return d

    def leg(self, kind: int, seq: int, speed: float | None = None, **kw) -> None:
        self.legs.append(Leg(kind, self.speed if speed is None else speed, self.alt, latitude_deg=self.lat,
                             longitude_deg=self.lon, autopilot_item_index=seq, **kw))

    def hold(self, seq: int, duration_s: float, radius_m: float = 0.0, circles: bool = False
             ) -> None:
        """A loiter here: a circle (fixed wing, or ``circles``) or a hover (multirotor)."""
        r = abs(radius_m) if radius_m else self.radius
        if circles or not self.hovers:
            self.leg(KIND_LOITER, seq, duration_s=duration_s, turn_radius_m=r)
        else:
            self.leg(KIND_LOITER, seq, 0.0, duration_s=duration_s)

    def item(self, it: MissionItem) -> bool:
        """Add the legs of one item; True when it lands (the mission may end there)."""
        c, seq = it.command, it.seq
        if c == CMD_DO_CHANGE_SPEED:
            self.speed = _changed_speed(it, self.speed, self.notes)
        elif c == CMD_DO_VTOL_TRANSITION:
            mode = {3: "multicopter", 4: "fixed-wing"}.get(int(it.param1),
                                                             f"state {int(it.param1)}")
            self.notes.append(f"item {seq}: VTOL transition to {mode}")
        elif c in _TAKEOFFS:
            self.alt = self.target(it)
            self.leg(KIND_CLIMB, seq)
        elif c in (CMD_WAYPOINT, CMD_SPLINE_WAYPOINT, CMD_LOITER_UNLIM, CMD_LOITER_TURNS,
                   CMD_LOITER_TIME, CMD_LOITER_TO_ALT):
            self._fly_to(it)
        elif c == CMD_DELAY:
            if it.param1 < 0:
                self.notes.append(f"item {seq}: NAV_DELAY until a time of day: duration "
                                  f"unknown, taken as 0")
            self.hold(seq, max(it.param1, 0.0))
        elif c == CMD_RTL:
            self.legs += _return_legs(seq, self.home, self.lat, self.lon, self.alt,
                                      self.speed, self.notes)
            self.lat, self.lon = (self.home.latitude_deg, self.home.longitude_deg) \
                if self.home else (NAN, NAN)
            return True
        elif c in (CMD_LAND, CMD_VTOL_LAND):
            length = self.move(it)
            self.alt = self.target(it) if it.frame in FRAMES_AMSL or it.z else self.home_alt
            self.leg(KIND_LAND, seq, length_m=length)
            return True
        elif c in _PASSIVE:
            self.notes.append(f"item {seq}: {_PASSIVE[c]} does not move the aircraft")
        else:
            self.notes.append(f"item {seq}: command {c} not modelled: skipped")
        return False

    def _fly_to(self, it: MissionItem) -> None:
        c, seq = it.command, it.seq
        length = self.move(it)
        if c in (CMD_WAYPOINT, CMD_SPLINE_WAYPOINT) and it.param2 > 0 and length > 0:
            length = max(length - it.param2, 0.0)     # reached at the acceptance radius
        self.alt = self.target(it)
        self.leg(KIND_CLIMB if c == CMD_LOITER_TO_ALT else KIND_CRUISE, seq, length_m=length)
        if c == CMD_LOITER_TURNS:
            r = abs(it.param3) if it.param3 else self.radius
            turns = max(it.param1, 0.0)
            dur = 2.0 * math.pi * r * turns / self.speed if self.speed > 0 else NAN
            self.hold(seq, dur, r, circles=True)
        elif c == CMD_LOITER_TIME:
            self.hold(seq, max(it.param1, 0.0), it.param3)
        elif c == CMD_LOITER_UNLIM:
            self.hold(seq, math.inf, it.param3)
            self.notes.append(f"item {seq}: unlimited loiter (duration inf)")
        elif c in (CMD_WAYPOINT, CMD_SPLINE_WAYPOINT) and it.param1 > 0:
            self.hold(seq, it.param1)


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


def active_leg(legs: list[Leg], current_item: int) -> int:
    """Index of the first leg of the autopilot's current item, else of the first that ends
    after it; -1 if none (not started, or past the plan)."""
    if current_item < 0:
        return -1
    for i, leg in enumerate(legs):
        if leg.autopilot_item_index == current_item:
            return i
    for i, leg in enumerate(legs):
        if leg.autopilot_item_index > current_item:
            return i
    return -1

