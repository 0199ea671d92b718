"""The flight plan ahead as legs, and progress along it (ROS-free).

A :class:`Leg` mirrors ``uav_prop_msgs/MissionLeg`` field for field (SI units, NaN = not
given). :func:`plan_from_mission` turns a mission YAML (:class:`~.mission.Mission`) into a
:class:`Plan`; :func:`resolve` turns the legs still ahead into :class:`TimedLeg` s
(duration, airspeed, climb rate, start altitude, position, ground speed), which is what the
forecast integrates.

How a leg's duration is found (first that applies):

* ``KIND_CLIMB`` (or any leg with a finite ``target_altitude_m`` and ``climb_rate_mps``
  pointing towards it): (target - altitude) / climb rate; climb rate NaN = the plan's
  default (``PlanDefaults``);
* ``length_m`` (or, when the leg has an end waypoint and the start position is known, the
  distance to it): ground distance / ground speed through the wind triangle
  (:mod:`.wind`) along the track to the waypoint; without a track the still-air speed;
* ``duration_s``;
* ``KIND_LAND`` without either: descent from the altitude to the home altitude at the
  default descent rate;
* ``KIND_LOITER`` without a length, or with an infinite duration: loiter **until the
  reserve** (duration inf). The legs after it are never reached and are not resolved; the
  forecast ends the plan where the reserve is reached (:mod:`.plan_forecast`).

Progress: the active leg is shortened by what has been flown -- for a climb from the present
altitude, for a leg with a waypoint from the present position, else by the elapsed time
(duration legs) or elapsed time x ground speed (length legs).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..params import setting
from ..propulsion.aerodynamics import coordinated_turn_bank_rad
from .wind import bearing_rad, ground_speed_mps

__all__ = ["Leg", "Plan", "PlanDefaults", "TimedLeg", "plan_from_mission", "resolve",
           "KIND_CRUISE", "KIND_CLIMB", "KIND_LOITER", "KIND_LAND"]

NAN = math.nan
KIND_CRUISE, KIND_CLIMB, KIND_LOITER, KIND_LAND = 0, 1, 2, 3


@dataclass(frozen=True)
class Leg:
    """One leg (uav_prop_msgs/MissionLeg); ``north_m``/``east_m``: end waypoint in the local
    frame of home (filled from latitude/longitude by the node, or from a mission's tracks)."""

    kind: int = KIND_CRUISE
    airspeed_mps: float = NAN
    target_altitude_m: float = NAN
    climb_rate_mps: float = NAN
    length_m: float = NAN
    duration_s: float = NAN
    wind_north_mps: float = NAN
    wind_east_mps: float = NAN
    payload_power_w: float = 0.0
    latitude_deg: float = NAN
    longitude_deg: float = NAN
    autopilot_item_index: int = -1
    north_m: float = NAN
    east_m: float = NAN
    turn_radius_m: float = NAN        # a loiter's circle radius [m]; NaN or 0 = no turn


@dataclass(frozen=True)
class Plan:
    name: str
    legs: tuple[Leg, ...]
    reserve_soc: float = NAN
    start_altitude_m: float = 0.0     # altitude at the start of leg 0 (for a mission file)


@dataclass(frozen=True)
class PlanDefaults:
    cruise_airspeed_mps: float = setting(14.0, "airspeed of a plan leg that gives none", "m/s",
                                         1.0, 150.0)
    climb_rate_mps: float = 1.0
    descent_rate_mps: float = 0.5
    home_altitude_m: float = 0.0
    hovers: bool = False              # the vehicle hovers (multirotor, VTOL): see _airspeed


@dataclass(frozen=True)
class TimedLeg:
    """A leg resolved to what the forecast integrates (all finite except the track)."""

    index: int
    duration_s: float
    airspeed_mps: float
    climb_rate_mps: float
    start_altitude_m: float
    payload_power_w: float
    track_rad: float = NAN            # NaN: no horizontal motion known (loiter / no waypoint)
    ground_speed_mps: float = NAN
    start_north_m: float = NAN
    start_east_m: float = NAN
    bank_angle_rad: float = 0.0       # coordinated turn of a loiter circle (load factor)

    def altitude_m(self, dt_s: float) -> float:
        return self.start_altitude_m + self.climb_rate_mps * dt_s

    def position_m(self, dt_s: float) -> tuple[float, float]:
        if not (math.isfinite(self.track_rad) and math.isfinite(self.start_north_m)):
            return self.start_north_m, self.start_east_m
        d = self.ground_speed_mps * dt_s
        return (self.start_north_m + d * math.cos(self.track_rad),
                self.start_east_m + d * math.sin(self.track_rad))


def plan_from_mission(mission, reserve_soc: float = NAN, end_time_s: float = NAN) -> Plan:
    """One leg per mission segment: a climb/descent ends at its altitude, a leg with a track
    has its ground length and end waypoint (so the wind changes its duration), others their
    duration. The mission's wind is written on every leg. ``end_time_s``: the mission is
    flown only until then (the player's ``end_time_s``): the plan ends there too."""
    legs = []
    t_stop = mission.duration_s if not math.isfinite(end_time_s) else \
        min(max(end_time_s, 0.0), mission.duration_s)
    for s in mission.segments:
        if s.start_time_s >= t_stop and legs:
            break
        dur = min(s.duration_s, t_stop - s.start_time_s)
        moving = math.isfinite(s.track_rad)
        t_end = s.start_time_s + dur
        end_n, end_e = mission.position_m(t_end) if moving else (NAN, NAN)
        climbing = s.climb_rate_mps != 0.0 and dur > 0.0
        legs.append(Leg(
            kind=KIND_CLIMB if climbing else KIND_CRUISE,
            airspeed_mps=s.airspeed_mps,
            target_altitude_m=s.start_altitude_m + s.climb_rate_mps * dur if climbing else NAN,
            climb_rate_mps=s.climb_rate_mps,
            length_m=s.ground_speed_mps * dur if moving and not climbing else NAN,
            duration_s=NAN if (climbing or moving) else dur,
            wind_north_mps=mission.wind_north_mps, wind_east_mps=mission.wind_east_mps,
            payload_power_w=s.payload_power_w, north_m=end_n, east_m=end_e))
    return Plan(mission.name, tuple(legs), reserve_soc,
                mission.segments[0].start_altitude_m)


def _finite(*v: float) -> bool:
    return all(math.isfinite(x) for x in v)


def resolve(plan: Plan, active_leg: int, elapsed_s: float, altitude_m: float,
            position_m: tuple[float, float] = (NAN, NAN), wind: tuple[float, float] = (0.0, 0.0),
            defaults: PlanDefaults = PlanDefaults()) -> list[TimedLeg]:
    """The legs from ``active_leg`` on, the active one shortened by the progress made.

    ``altitude_m``/``position_m`` (north, east from home; NaN = unknown): where the aircraft
    is now; ``wind`` = present wind estimate (north, east) [m/s], used for legs that give
    none. Raises ValueError for an unusable plan (no legs, index out of range).
    """
    if not plan.legs:
        raise ValueError("the plan has no legs")
    if not 0 <= active_leg < len(plan.legs):
        raise ValueError(f"active leg {active_leg} outside the plan's {len(plan.legs)} legs")
    out: list[TimedLeg] = []
    h = float(altitude_m)
    pos = position_m
    present = _finite(*pos)          # the active leg is shortened from the present position
    if not present and active_leg > 0:           # unknown position: from the last waypoint
        prev = plan.legs[active_leg - 1]
        if _finite(prev.north_m, prev.east_m):
            pos = (prev.north_m, prev.east_m)
    elapsed = max(float(elapsed_s), 0.0) if math.isfinite(elapsed_s) else 0.0
    for i in range(active_leg, len(plan.legs)):
        leg = plan.legs[i]
        first = i == active_leg
        tl = _resolve_leg(leg, i, h, pos, wind, defaults, elapsed if first else 0.0,
                          first and present, first)
        out.append(tl)
        if math.isinf(tl.duration_s):          # loiter until the reserve: nothing after it
            break
        h = tl.altitude_m(tl.duration_s)
        if _finite(leg.north_m, leg.east_m):
            pos = (leg.north_m, leg.east_m)
        elif _finite(*pos):
            pos = tl.position_m(tl.duration_s)
    return out


def _airspeed(leg: Leg, d: PlanDefaults) -> float:
    """The leg's airspeed; NaN or 0 = the default cruise airspeed, except a loiter without a
    circle at airspeed 0 on a vehicle that hovers (``d.hovers``): a hover, 0 m/s."""
    if leg.airspeed_mps > 0.0:
        return leg.airspeed_mps
    if d.hovers and leg.airspeed_mps == 0.0 and leg.kind == KIND_LOITER and \
            not leg.turn_radius_m > 0.0:
        return 0.0
    return d.cruise_airspeed_mps


def _resolve_leg(leg: Leg, i: int, h: float, pos, wind, d: PlanDefaults, elapsed: float,
                 from_here: bool, active: bool) -> TimedLeg:
    va = _airspeed(leg, d)
    wn = leg.wind_north_mps if math.isfinite(leg.wind_north_mps) else wind[0]
    we = leg.wind_east_mps if math.isfinite(leg.wind_east_mps) else wind[1]
    payload = leg.payload_power_w if math.isfinite(leg.payload_power_w) else 0.0
    target = leg.target_altitude_m
    if leg.kind == KIND_LAND and not math.isfinite(target):
        target = d.home_altitude_m
    rate = leg.climb_rate_mps
    if math.isfinite(target) and abs(target - h) > 0.5 and (
            leg.kind in (KIND_CLIMB, KIND_LAND) or math.isfinite(rate)):
        if not math.isfinite(rate) or rate == 0.0 or (rate > 0.0) != (target > h):
            rate = d.climb_rate_mps if target > h else -d.descent_rate_mps
        rate = min(abs(rate), 0.9 * va if va > 0.0 else abs(rate)) * (
            1.0 if target > h else -1.0)
        climb_s = (target - h) / rate
    else:
        rate, climb_s = 0.0, NAN
    v_h = math.sqrt(max(va * va - rate * rate, 0.0))
    # horizontal motion: towards the end waypoint when both ends are known
    track = gs = NAN
    dist = NAN
    if _finite(leg.north_m, leg.east_m, *pos):
        dn, de = leg.north_m - pos[0], leg.east_m - pos[1]
        dist = math.hypot(dn, de)
        if dist > 1.0:
            track = bearing_rad(dn, de)
            gs = ground_speed_mps(v_h, track, wn, we)
            if not math.isfinite(gs):
                raise ValueError(f"leg {i}: airspeed {va:g} m/s cannot hold the track to its "
                                 f"waypoint in the wind ({wn:g}, {we:g}) m/s")
    if math.isfinite(climb_s):
        dur = climb_s                          # present altitude: progress already counted
    elif math.isfinite(dist) and (from_here or not math.isfinite(leg.length_m)):
        dur = dist / gs if math.isfinite(gs) else 0.0   # from here to the waypoint
    elif math.isfinite(leg.length_m):
        speed = gs if math.isfinite(gs) else v_h
        dur = max(leg.length_m / speed - (elapsed if active else 0.0), 0.0)
    elif math.isfinite(leg.duration_s):
        dur = max(leg.duration_s - (elapsed if active else 0.0), 0.0)
    elif leg.kind == KIND_LOITER and not leg.duration_s < 0.0:
        dur = math.inf                         # an open loiter: until the reserve
    else:
        dur = 0.0
    r = leg.turn_radius_m
    bank = coordinated_turn_bank_rad(v_h, r) if math.isfinite(r) and r > 0.0 else 0.0
    return TimedLeg(i, float(dur), float(va), float(rate), float(h), float(payload), track, gs,
                    float(pos[0]), float(pos[1]), bank)


class PlanProgress:
    """Which leg is flown now, and for how long, between plan messages.

    A plan message says (active leg, time flown on it at its stamp). At that moment the rest
    of the plan is resolved once (:func:`resolve` at the altitude/position then) into a
    schedule of absolute leg start times; later times are placed on that schedule (the leg
    whose interval holds them, elapsed since its scheduled start) until the next message.
    The mission player and the autopilot bridge send a new message whenever the active leg
    changes, so the schedule only bridges the seconds in between. A finite autopilot
    current-item index that some leg carries (NavigationState) wins over the schedule.
    """

    def __init__(self):
        self.plan: Plan | None = None
        self.source = ""
        self._starts: list[tuple[int, float]] = []     # (leg index, absolute start time)
        self._leg_by_item: dict[int, list[int]] = {}   # autopilot item -> its legs

    def set_plan(self, plan: Plan, active_leg: int, elapsed_s: float, t_s: float,
                 altitude_m: float, position_m=(NAN, NAN), wind=(0.0, 0.0),
                 defaults: PlanDefaults = PlanDefaults()) -> None:
        """Raises ValueError for an unusable plan (the caller keeps the previous one)."""
        leg0 = min(max(active_leg, 0), len(plan.legs) - 1) if plan.legs else 0
        el = elapsed_s if math.isfinite(elapsed_s) else 0.0
        h = altitude_m if math.isfinite(altitude_m) else plan.start_altitude_m
        timed = resolve(plan, leg0, el, h, position_m, wind, defaults)
        starts, t = [], t_s - el
        for k, tl in enumerate(timed):
            starts.append((tl.index, t))
            t = (t_s if k == 0 else t) + tl.duration_s
        self.plan, self._starts, self.source = plan, starts, "plan"
        self._leg_by_item = {}
        for i, leg in enumerate(plan.legs):
            if leg.autopilot_item_index >= 0:
                self._leg_by_item.setdefault(leg.autopilot_item_index, []).append(i)

    def clear(self) -> None:
        self.plan, self._starts, self.source = None, [], ""
        self._leg_by_item = {}

    def _scheduled(self, t_s: float) -> tuple[int, float]:
        leg, start = self._starts[0]
        for j, t0 in self._starts:
            if t0 <= t_s:
                leg, start = j, t0
        return leg, start

    def at(self, t_s: float, autopilot_item: int = -1) -> tuple[int, float]:
        """(active leg, seconds flown on it) at ``t_s``."""
        if autopilot_item >= 0 and autopilot_item in self._leg_by_item:
            # an item flown several times (DO_JUMP): its first leg at or after the schedule's
            sched = self._scheduled(t_s)[0]
            legs = self._leg_by_item[autopilot_item]
            i = next((k for k in legs if k >= sched), legs[-1])
            for j, t0 in self._starts:
                if j == i:
                    self.source = "autopilot_item"
                    return i, max(0.0, t_s - t0)
            self.source = "autopilot_item"
            return i, 0.0
        self.source = "time"
        leg, start = self._scheduled(t_s)
        return leg, max(0.0, t_s - start)
