"""The wind triangle (ROS-free; SI units, REP-103 ENU-style north/east components).

An aircraft flying a ground track of bearing ``track_rad`` (from north, clockwise) at true
airspeed V_a through a wind vector w = (w_n, w_e) (the direction the air *moves towards*)
must crab so that its air velocity cancels the cross-track wind::

    w_along = w_n cos(track) + w_e sin(track)        (tailwind > 0)
    w_cross = -w_n sin(track) + w_e cos(track)
    V_g     = w_along + sqrt(V_a^2 - w_cross^2)       (needs |w_cross| < V_a and V_g > 0)
    heading = track - asin(w_cross / V_a)

With no way to hold the track (|w_cross| >= V_a, or V_g <= 0) the ground speed is NaN.
"""
from __future__ import annotations

import functools
import math

__all__ = ["ground_speed_mps", "wind_components", "heading_rad", "bearing_rad",
           "distance_m", "EARTH_RADIUS_M"]

EARTH_RADIUS_M = 6371008.8


def wind_components(track_rad: float, wind_north_mps: float, wind_east_mps: float
                    ) -> tuple[float, float]:
    """(along-track tailwind, cross-track wind to the right) [m/s]."""
    c, s = math.cos(track_rad), math.sin(track_rad)
    return wind_north_mps * c + wind_east_mps * s, -wind_north_mps * s + wind_east_mps * c


def ground_speed_mps(airspeed_mps: float, track_rad: float, wind_north_mps: float = 0.0,
                     wind_east_mps: float = 0.0) -> float:
    """Ground speed [m/s] along ``track_rad`` at ``airspeed_mps`` (NaN: track not holdable)."""
    if not (airspeed_mps > 0.0) or not math.isfinite(track_rad):
        return math.nan
    along, cross = wind_components(track_rad, wind_north_mps, wind_east_mps)
    d = airspeed_mps * airspeed_mps - cross * cross
    if d <= 0.0:
        return math.nan
    gs = along + math.sqrt(d)
    return gs if gs > 0.0 else math.nan


def mean_ground_speed_mps(airspeed_mps: float, wind_north_mps: float = 0.0,
                          wind_east_mps: float = 0.0, n_tracks: int = 72) -> float:
    """Ground speed [m/s] at ``airspeed_mps`` averaged over all tracks (uniform in bearing)
    in this wind: the ground speed to expect when the track ahead is unknown (no plan). Less
    than the airspeed in any wind (a tailwind gains less than a headwind costs); NaN if some
    track cannot be held (wind >= airspeed)."""
    if not (airspeed_mps > 0.0) or not (math.isfinite(wind_north_mps)
                                        and math.isfinite(wind_east_mps)):
        return math.nan
    return _mean_ground_speed(airspeed_mps, wind_north_mps, wind_east_mps, n_tracks)


@functools.lru_cache(maxsize=16)     # the 1 Hz forecast asks again in the same wind
def _mean_ground_speed(airspeed_mps: float, wind_north_mps: float, wind_east_mps: float,
                       n_tracks: int) -> float:
    total = 0.0
    for k in range(n_tracks):
        gs = ground_speed_mps(airspeed_mps, 2.0 * math.pi * (k + 0.5) / n_tracks,
                              wind_north_mps, wind_east_mps)
        if not math.isfinite(gs):
            return math.nan
        total += gs
    return total / n_tracks


def heading_rad(airspeed_mps: float, track_rad: float, wind_north_mps: float = 0.0,
                wind_east_mps: float = 0.0) -> float:
    """Heading [rad] that holds ``track_rad`` (crab into the cross wind); NaN if impossible."""
    _, cross = wind_components(track_rad, wind_north_mps, wind_east_mps)
    if not (airspeed_mps > abs(cross)):
        return math.nan
    return (track_rad - math.asin(cross / airspeed_mps)) % (2.0 * math.pi)


def bearing_rad(north_m: float, east_m: float) -> float:
    """Bearing [rad, 0 = north, clockwise] of the vector (north_m, east_m)."""
    return math.atan2(east_m, north_m) % (2.0 * math.pi)


def distance_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float
               ) -> tuple[float, float]:
    """(north_m, east_m) from point 1 to point 2, local flat-earth (good to ~0.1 % at 50 km)."""
    lat_m = math.radians(0.5 * (lat1_deg + lat2_deg))
    north = math.radians(lat2_deg - lat1_deg) * EARTH_RADIUS_M
    dlon = (lon2_deg - lon1_deg + 180.0) % 360.0 - 180.0
    east = math.radians(dlon) * EARTH_RADIUS_M * math.cos(lat_m)
    return north, east
