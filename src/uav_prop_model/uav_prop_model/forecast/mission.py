"""Missions as data: a list of flight segments loaded from YAML (config/missions/*.yaml).

File format (all SI unless the key says ``_ft``)::

    name: docile                      # optional
    initial_altitude_m: 0.0           # altitude above MSL at t = 0 (or initial_altitude_ft)
    segments:
      - name: climb-1                 # optional label
        airspeed_mps: 14.0            # required, > 0
        climb_rate_mps: 2.0           # default 0; negative = descent; |climb| < airspeed
        until_altitude_ft: 400        # exactly ONE end condition:
                                      #   duration_s | until_altitude_m | until_altitude_ft
                                      #   | until_time_s (absolute mission time)
        bank_angle_deg: 0.0           # optional steady turn (load factor 1/cos(phi))
        track_deg: 90                 # optional ground track (from north, clockwise): the
                                      #   aircraft moves (position, distance home)
        length_m: 3000                # end condition: ground distance (needs track_deg if
                                      #   there is wind; ground speed from the wind triangle)
        payload_power_w: 40           # optional planned payload power beyond the configured
      - repeat: 3                     # a group repeated N times
        segments: [ ... ]
    wind_north_mps: 0.0               # optional steady wind (blowing towards north / east)
    wind_east_mps: 0.0

Altitude follows h(t) = h0 + climb_rate (t - t0) within a segment; an ``until_altitude``
segment must move toward its target (climb rate sign checked) and lasts
(h_target - h0) / climb_rate. Airspeed changes between segments are instantaneous
(acceleration 0). Loading raises :class:`~uav_prop_model.config.ConfigError` naming the file,
the segment and the key.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..propulsion.aerodynamics import FlightCondition
from ..propulsion.atmosphere import FT_TO_M
from ..config import ConfigError, config_dir, read_yaml
from ..params import Param, REQUIRED, validate_params
from .wind import ground_speed_mps

_NAN = math.nan
SEGMENT_PARAMS = {
    "airspeed_mps": Param(REQUIRED, "true airspeed", "m/s", 1.0, 150.0),
    "climb_rate_mps": Param(0.0, "rate of climb (negative = descent)", "m/s", -50.0, 50.0),
    "duration_s": Param(_NAN, "segment duration", "s", 0.0, 1e6),
    "until_altitude_m": Param(_NAN, "end altitude above MSL", "m", -500.0, 11000.0),
    "until_altitude_ft": Param(_NAN, "end altitude above MSL", "ft", -1640.0, 36089.0),
    "until_time_s": Param(_NAN, "absolute mission time at segment end", "s", 0.0, 1e6),
    "bank_angle_deg": Param(0.0, "bank angle of a steady turn", "deg", -80.0, 80.0),
    "track_deg": Param(_NAN, "ground track from north, clockwise", "deg", -360.0, 360.0),
    "length_m": Param(_NAN, "ground distance of the segment", "m", 0.0, 1e8),
    "payload_power_w": Param(0.0, "planned payload power beyond the "
                                 "configured one", "W", -1e4, 1e4),
}
_END_KEYS = ("duration_s", "until_altitude_m", "until_altitude_ft", "until_time_s", "length_m")
_WIND_KEYS = ("wind_north_mps", "wind_east_mps")


@dataclass(frozen=True)
class Segment:
    name: str
    airspeed_mps: float
    climb_rate_mps: float
    start_time_s: float
    duration_s: float
    start_altitude_m: float
    bank_angle_rad: float = 0.0
    track_rad: float = _NAN           # NaN: no ground track (the aircraft does not move)
    ground_speed_mps: float = _NAN    # along track_rad (wind triangle); NaN without a track
    payload_power_w: float = 0.0      # planned payload power beyond the configured one [W]
    start_north_m: float = 0.0        # position at the segment start, from the start point
    start_east_m: float = 0.0

    @property
    def end_time_s(self) -> float:
        return self.start_time_s + self.duration_s

    @property
    def end_altitude_m(self) -> float:
        return self.start_altitude_m + self.climb_rate_mps * self.duration_s


class Mission:
    """Piecewise-constant airspeed / climb-rate mission; ``sample(t)`` gives the flight state."""

    def __init__(self, segments: list[Segment], name: str = "mission",
                 wind_north_mps: float = 0.0, wind_east_mps: float = 0.0):
        if not segments:
            raise ValueError("a mission needs at least one segment")
        self.name = name
        self.wind_north_mps = float(wind_north_mps)
        self.wind_east_mps = float(wind_east_mps)
        self.segments = list(segments)
        self._starts = [s.start_time_s for s in self.segments]

    @property
    def duration_s(self) -> float:
        return self.segments[-1].end_time_s

    @classmethod
    def from_yaml(cls, path: str | Path) -> "Mission":
        path = Path(path)
        if not path.exists() and not path.suffix:
            path = config_dir() / "missions" / f"{path}.yaml"
        data = read_yaml(path)
        return cls.from_dict(data, source=str(path))

    @classmethod
    def builtin(cls, name: str) -> "Mission":
        """Load ``config/missions/<name>.yaml`` (``docile`` or ``dynamic``)."""
        return cls.from_yaml(config_dir() / "missions" / f"{name}.yaml")

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "<mission>") -> "Mission":
        allowed = {"name", "description", "initial_altitude_m", "initial_altitude_ft", "segments",
                   *_WIND_KEYS}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"{source}: unknown top-level key(s) {unknown}; "
                              f"allowed: {sorted(allowed)}")
        h0 = 0.0
        if "initial_altitude_m" in data and "initial_altitude_ft" in data:
            raise ConfigError(f"{source}: give initial_altitude_m or initial_altitude_ft, not both")
        for key, scale in (("initial_altitude_m", 1.0), ("initial_altitude_ft", FT_TO_M)):
            if key in data:
                v = data[key]
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError(f"{source}: key '{key}' must be a finite number, got {v!r}")
                h0 = float(v) * scale
        raw = data.get("segments")
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"{source}: 'segments' must be a non-empty list of segments")
        wind = []
        for key in _WIND_KEYS:
            v = data.get(key, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or abs(v) > 100.0:
                raise ConfigError(f"{source}: key '{key}' must be a number in [-100, 100] m/s, "
                                  f"got {v!r}")
            wind.append(float(v))
        flat = _flatten(raw, source, "segments")
        segs: list[Segment] = []
        t, h, pn, pe = 0.0, h0, 0.0, 0.0
        for where, entry in flat:
            seg = _build_segment(entry, where, source, t, h, wind, (pn, pe))
            segs.append(seg)
            t, h = seg.end_time_s, seg.end_altitude_m
            pn, pe = _position(seg, seg.duration_s)
        return cls(segs, name=str(data.get("name", Path(source).stem)),
                   wind_north_mps=wind[0], wind_east_mps=wind[1])

    def segment_index(self, t_s: float) -> int:
        i = bisect.bisect_right(self._starts, t_s) - 1
        return min(max(i, 0), len(self.segments) - 1)

    def segment_at(self, t_s: float) -> Segment:
        return self.segments[self.segment_index(t_s)]

    def sample(self, t_s: float) -> FlightCondition:
        """Flight condition at mission time ``t_s`` (0 <= t <= duration_s)."""
        if not (-1e-9 <= t_s <= self.duration_s + 1e-9):
            raise ValueError(f"t = {t_s!r} s outside mission [0, {self.duration_s:.1f}] s")
        s = self.segments[self.segment_index(t_s)]
        dt = min(max(t_s - s.start_time_s, 0.0), s.duration_s)
        return FlightCondition(s.airspeed_mps, s.climb_rate_mps,
                               s.start_altitude_m + s.climb_rate_mps * dt, 0.0, s.bank_angle_rad)


    def position_m(self, t_s: float) -> tuple[float, float]:
        """(north_m, east_m) from the start point at mission time ``t_s`` (clamped to the
        mission); segments without a track do not move the aircraft."""
        t = min(max(t_s, 0.0), self.duration_s)
        s = self.segments[self.segment_index(t)]
        return _position(s, min(max(t - s.start_time_s, 0.0), s.duration_s))


def _position(seg: Segment, dt_s: float) -> tuple[float, float]:
    if not math.isfinite(seg.track_rad):
        return seg.start_north_m, seg.start_east_m
    d = seg.ground_speed_mps * dt_s
    return (seg.start_north_m + d * math.cos(seg.track_rad),
            seg.start_east_m + d * math.sin(seg.track_rad))


def _flatten(raw: list, source: str, where: str) -> list[tuple[str, dict]]:
    out: list[tuple[str, dict]] = []
    for i, entry in enumerate(raw):
        loc = f"{where}[{i}]"
        if not isinstance(entry, dict):
            raise ConfigError(f"{source}: {loc} must be a mapping, got {entry!r}")
        if "repeat" in entry:
            n = entry["repeat"]
            extra = sorted(set(entry) - {"repeat", "segments", "name"})
            if extra:
                raise ConfigError(f"{source}: {loc}: a repeat group takes only 'repeat', "
                                  f"'segments', 'name'; got {extra}")
            if isinstance(n, bool) or not isinstance(n, int) or not (1 <= n <= 1000):
                raise ConfigError(f"{source}: {loc}: 'repeat' must be an integer in [1, 1000], "
                                  f"got {n!r}")
            sub = entry.get("segments")
            if not isinstance(sub, list) or not sub:
                raise ConfigError(f"{source}: {loc}: repeat group needs a non-empty 'segments'")
            inner = _flatten(sub, source, f"{loc}.segments")
            for k in range(n):
                out.extend((f"{w} (repeat {k + 1}/{n})", e) for w, e in inner)
        else:
            out.append((loc, entry))
    return out


def _build_segment(entry: dict, where: str, source: str, t0: float, h0: float,
                   wind=(0.0, 0.0), start=(0.0, 0.0)) -> Segment:
    entry = dict(entry)
    name = entry.pop("name", where)
    label = f"{source}: {where} ('{name}')"
    vals = validate_params(entry, SEGMENT_PARAMS, label)
    ends = [k for k in _END_KEYS if not math.isnan(vals[k])]
    if len(ends) != 1:
        raise ConfigError(f"{label}: exactly one end condition of {list(_END_KEYS)} is "
                          f"required, got {ends or 'none'}")
    v, rate = vals["airspeed_mps"], vals["climb_rate_mps"]
    if abs(rate) >= v:
        raise ConfigError(f"{label}: |climb_rate_mps| = {abs(rate):g} must be below "
                          f"airspeed_mps = {v:g}")
    end = ends[0]
    track = math.radians(vals["track_deg"]) % (2.0 * math.pi) \
        if math.isfinite(vals["track_deg"]) else _NAN
    gs = _NAN
    if math.isfinite(track):
        # ground speed along the track: the horizontal air speed through the wind triangle
        gs = ground_speed_mps(math.sqrt(v * v - rate * rate), track, wind[0], wind[1])
        if not math.isfinite(gs):
            raise ConfigError(f"{label}: airspeed_mps = {v:g} cannot hold track_deg = "
                              f"{vals['track_deg']:g} in the wind {tuple(wind)} m/s")
    if end == "length_m":
        if not math.isfinite(gs):
            if wind[0] or wind[1]:
                raise ConfigError(f"{label}: length_m with wind needs track_deg")
            gs = math.sqrt(v * v - rate * rate)
        dur = vals[end] / gs
    elif end == "duration_s":
        dur = vals[end]
    elif end == "until_time_s":
        dur = vals[end] - t0
        if dur < 0.0:
            raise ConfigError(f"{label}: until_time_s = {vals[end]:g} s is before the segment "
                              f"start at {t0:.1f} s")
    else:
        target = vals[end] * (FT_TO_M if end.endswith("_ft") else 1.0)
        dh = target - h0
        if abs(dh) < 1e-9:
            dur = 0.0
        elif rate == 0.0 or (dh > 0) != (rate > 0):
            raise ConfigError(f"{label}: cannot reach {end} = {vals[end]:g} from "
                              f"{h0:.1f} m with climb_rate_mps = {rate:g} (sign/zero)")
        else:
            dur = dh / rate
    return Segment(str(name), v, rate, t0, dur, h0, math.radians(vals["bank_angle_deg"]),
                   track, gs, vals["payload_power_w"], start[0], start[1])
