"""A log's steady airborne segments, each averaged to one flight point with its measured power.

Input: the flight-condition series (time, true airspeed, climb rate, altitude, density) and the
battery series (time, voltage, current positive discharging) of one log, on their own time
bases. The log is scanned with a window of ``window_s`` moved by ``step_s``; a window is
accepted (and the scan jumps past it, so segments never overlap) when, over its samples:

* it is **covered**: at least ``min_samples`` flight and battery samples each, no gap longer
  than ``max_gap_s`` in either;
* the aircraft is **airborne and powered**: every airspeed >= ``min_airspeed_mps`` and every
  battery current >= ``min_current_a`` (a window with the throttle closed is a glide: the
  power model's thrust >= 0 does not hold in it); and, in every window (steady or not),
  every current >= ``airborne_current_a`` (default 0: no test). A multirotor hovers at
  airspeed 0, so for it ``min_airspeed_mps`` = 0 and airborne = the current above a floor
  (:func:`uav_prop_model.identification.multirotor.segment_criteria`);
* it is **steady**: the standard deviation of the airspeed <= ``max_airspeed_std_mps`` and of
  the climb rate <= ``max_climb_std_mps``.

Each accepted window gives a :class:`Segment`: mean airspeed, climb rate, altitude, density
(NaN samples -> the ISA density of the mean altitude), battery voltage, measured power
mean(V x I) and its standard error std / sqrt(n_eff), n_eff = n (1 - r1) / (1 + r1) with r1
the lag-1 autocorrelation of the power samples (the 5 Hz samples are not independent). The
along-path acceleration ``accel_mps2`` = slope of V^2/2 over the window / mean V, so that
m V a is the window's mean rate of kinetic energy (the total-energy correction of a segment
that is not perfectly steady).

:func:`window_means` gives the same averages over every covered airborne window without the
steadiness and throttle tests (for measuring a model's error on the whole flight).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..propulsion import atmosphere


@dataclass(frozen=True)
class SegmentCriteria:
    """What makes a window a steady airborne segment (see module docstring)."""

    window_s: float = 10.0
    step_s: float = 2.0
    min_airspeed_mps: float = 6.0
    min_current_a: float = 1.0
    airborne_current_a: float = 0.0       # every window (steady or not): current >= this
    max_airspeed_std_mps: float = 1.5
    max_climb_std_mps: float = 1.0
    max_gap_s: float = 1.0
    min_samples: int = 20


@dataclass(frozen=True)
class Segment:
    """One averaged window: a flight point with its measured battery power (SI units)."""

    t_start_s: float
    t_end_s: float
    airspeed_mps: float
    climb_rate_mps: float
    altitude_m: float
    air_density_kgpm3: float
    accel_mps2: float
    voltage_v: float
    current_a: float
    power_w: float
    power_sem_w: float
    n_samples: int
    log: str = ""

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass
class FlightLog:
    """The series :func:`steady_segments` reads (battery current positive discharging)."""

    flight_t_s: np.ndarray
    airspeed_mps: np.ndarray
    climb_rate_mps: np.ndarray
    altitude_m: np.ndarray
    air_density_kgpm3: np.ndarray
    battery_t_s: np.ndarray
    voltage_v: np.ndarray
    current_a: np.ndarray
    name: str = ""
    extra: dict = field(default_factory=dict)

    @classmethod
    def from_series(cls, s, name: str | None = None) -> "FlightLog":
        """From anything with the same attribute names (e.g. bags.flight_csv.FlightSeries)."""
        a = lambda k: np.asarray(getattr(s, k), dtype=float)   # noqa: E731
        return cls(a("flight_t_s"), a("airspeed_mps"), a("climb_rate_mps"), a("altitude_m"),
                   a("air_density_kgpm3"), a("battery_t_s"), a("voltage_v"), a("current_a"),
                   name if name is not None else str(getattr(s, "source", "")))


def _sem(x: np.ndarray) -> float:
    n = len(x)
    sd = float(np.std(x, ddof=1)) if n > 1 else math.inf
    if n < 3 or sd == 0.0:
        return sd / math.sqrt(max(n, 1))
    d = x - x.mean()
    r1 = float(np.dot(d[:-1], d[1:]) / np.dot(d, d))
    r1 = min(max(r1, 0.0), 0.99)
    n_eff = max(1.0, n * (1.0 - r1) / (1.0 + r1))
    return sd / math.sqrt(n_eff)


def _covered(t: np.ndarray, a: float, b: float, c: SegmentCriteria) -> bool:
    if len(t) < c.min_samples:
        return False
    edges = np.diff(np.r_[a, t, b])
    return bool(edges.max() <= c.max_gap_s)


def _average(log: FlightLog, fm: np.ndarray, bm: np.ndarray, a: float, b: float) -> Segment:
    t, v = log.flight_t_s[fm], log.airspeed_mps[fm]
    alt = log.altitude_m[fm]
    rho = log.air_density_kgpm3[fm]
    rho = float(np.nanmean(rho)) if np.isfinite(rho).any() else math.nan
    alt_mean = float(np.nanmean(alt)) if np.isfinite(alt).any() else 0.0
    if not math.isfinite(rho):
        rho = atmosphere.density_kgpm3(min(max(alt_mean, -500.0), 20000.0))
    v_mean = float(v.mean())
    slope = float(np.polyfit(t - t[0], 0.5 * v * v, 1)[0]) if len(t) > 2 else 0.0
    volt, cur = log.voltage_v[bm], log.current_a[bm]
    p = volt * cur
    return Segment(a, b, v_mean, float(np.nanmean(log.climb_rate_mps[fm])), alt_mean, rho,
                   slope / v_mean if v_mean > 0 else 0.0, float(volt.mean()),
                   float(cur.mean()), float(p.mean()), _sem(p), int(len(p)), log.name)


def _masks(log: FlightLog, a: float, b: float):
    fm = (log.flight_t_s >= a) & (log.flight_t_s < b)
    bm = (log.battery_t_s >= a) & (log.battery_t_s < b)
    bm &= np.isfinite(log.voltage_v) & np.isfinite(log.current_a)
    fm &= np.isfinite(log.airspeed_mps)
    return fm, bm


def _accept(log: FlightLog, fm, bm, a: float, b: float, c: SegmentCriteria,
            steady: bool) -> bool:
    if not (_covered(log.flight_t_s[fm], a, b, c) and _covered(log.battery_t_s[bm], a, b, c)):
        return False
    v = log.airspeed_mps[fm]
    if v.min() < c.min_airspeed_mps or (c.airborne_current_a > 0.0
                                        and log.current_a[bm].min() < c.airborne_current_a):
        return False
    if not steady:
        return True
    climb = log.climb_rate_mps[fm]
    return bool(log.current_a[bm].min() >= c.min_current_a
                and v.std() <= c.max_airspeed_std_mps
                and np.isfinite(climb).all() and climb.std() <= c.max_climb_std_mps)


def _scan(log: FlightLog, c: SegmentCriteria, steady: bool, t_from_s: float,
          t_to_s: float) -> list[Segment]:
    if len(log.flight_t_s) == 0 or len(log.battery_t_s) == 0:
        return []
    a = max(float(log.flight_t_s[0]), float(log.battery_t_s[0]), t_from_s)
    end = min(float(log.flight_t_s[-1]), float(log.battery_t_s[-1]), t_to_s)
    out = []
    while a + c.window_s <= end:
        b = a + c.window_s
        fm, bm = _masks(log, a, b)
        if _accept(log, fm, bm, a, b, c, steady):
            out.append(_average(log, fm, bm, a, b))
            a = b
        else:
            a += c.step_s
    return out


def steady_segments(log: FlightLog, criteria: SegmentCriteria = SegmentCriteria(),
                    t_from_s: float = -math.inf, t_to_s: float = math.inf) -> list[Segment]:
    """The steady airborne powered segments of ``log`` between the two times [s]."""
    return _scan(log, criteria, True, t_from_s, t_to_s)


def window_means(log: FlightLog, criteria: SegmentCriteria = SegmentCriteria(),
                 t_from_s: float = -math.inf, t_to_s: float = math.inf) -> list[Segment]:
    """Every covered airborne window (airspeed >= the minimum throughout), averaged; no
    steadiness or throttle test."""
    return _scan(log, criteria, False, t_from_s, t_to_s)
