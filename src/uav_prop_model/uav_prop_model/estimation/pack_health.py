"""A pack's health across flights (ROS-free): each flight's learnt usable capacity and
resistance with their sigma, keyed by pack, into a history with a trend and a replace rule.

Per flight (:func:`learnt_from`): the adaptive filter's posterior of the capacity scale k_c
and the resistance scale k_r at the end of the flight (``filters.adaptive``: x[3], x[4] and
their variances), in Ah and in ohm-scale of the configured pack, with the prior the flight
started from, and the capacity between the flight's rests (:mod:`.rest_capacity`). What the
flight's data said of the capacity (:meth:`FlightPackEstimate.capacity_likelihood`) is the
rest-to-rest capacity where the flight has a rest before its first load and one after its
last: no prior enters it. Else it is the posterior with the prior divided out. Every flight
starts from the same prior (k_c = 1 +/- 0.15, k_r = 1 +/- 1), so the posteriors are not
independent estimates: averaging them would count the prior once per flight and pull every
pack towards its nameplate. :func:`flight_likelihood` divides the prior back out
(information form, Gaussian: precision_lik = 1/s_post^2 - 1/s_prior^2, mean_lik = (m_post/
s_post^2 - m_prior/s_prior^2) / precision_lik). That is exact for a linear Gaussian filter only,
and the capacity's is not: under load the voltage says little of it, and the posterior's
information depends on the prior (13x more from one flight with a 0.6 prior than with 0.15).
So the division is biased low on high-resistance packs (docs/fleet.md), and is the fallback.
A flight that added less than :data:`MIN_INFORMATION` of the prior's information says
nothing and is left out of the trend (kept in the history, marked). The resistance is always
the division (k_r's prior is wide: the division changes it little).

Across flights (:func:`trend`): a weighted least-squares line through the flights'
likelihoods against the flight number (the pack's own flights in time order), its covariance
scaled up by the scatter when the points disagree more than their sigmas say (chi^2/dof > 1),
so the trend's sigma is never smaller than the data support. The value "now" is the line at
the last flight; its sigma also holds the rest-to-rest capacity's systematic part (the OCV
curve's error, the median over the flights relative to the capacity), which no number of
flights averages out.

Replace rule (:data:`REPLACE_RULE`): replace soon when the usable capacity now is below
``REPLACE_CAPACITY_FRACTION`` (0.80, the usual end of life) of the nameplate by more than 2
sigma, or the trend reaches it within ``REPLACE_HORIZON_FLIGHTS`` (10) flights while fading by
more than 2 sigma, or the resistance now is above ``REPLACE_RESISTANCE_SCALE`` (2.0) times the
configured pack's by more than 2 sigma.

Caveat (:data:`CAPACITY_CAVEAT`): on a pack whose resistance now is above
``CAPACITY_CAVEAT_RESISTANCE_SCALE`` (1.5) x the configured pack's, a flight's capacity by the
prior division is biased low, by more than the trend's sigma covers. When such flights are
counted, the pack's figures say so. A pack seen charged above the configured chemistry's full
(:data:`OCV_CAVEAT`: the fault detector subtracted a voltage offset on one of its flights) is
not read on the configured OCV curve: none of its flights' rests count.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

NAN = math.nan
MIN_INFORMATION = 0.05        # a flight must add >= 5 % of the prior's information to count
REPLACE_CAPACITY_FRACTION = 0.80
REPLACE_HORIZON_FLIGHTS = 10
REPLACE_RESISTANCE_SCALE = 2.0
CAPACITY_CAVEAT_RESISTANCE_SCALE = 1.5    # above it the capacity is said to be biased low
CAPACITY_CAVEAT = ("{n} of {m} flights' capacity from the prior division, without rests "
                   "before and after: biased low on a pack of this resistance (docs/fleet.md)")
OCV_CAVEAT = ("charged above the configured chemistry's full on {n} flights: the OCV curve is "
              "not this pack's, so no flight's capacity from its rests counts")
REPLACE_RULE = (f"replace soon: usable capacity now < {REPLACE_CAPACITY_FRACTION:.0%} of the "
                f"nameplate by > 2 sigma, or fading by > 2 sigma and reaching it within "
                f"{REPLACE_HORIZON_FLIGHTS} flights, or resistance now > "
                f"{REPLACE_RESISTANCE_SCALE:g} x the configured pack's by > 2 sigma")


@dataclass(frozen=True)
class FlightPackEstimate:
    """One flight's learnt pack: capacity [Ah] and resistance scale [-] (x the configured
    pack's DC resistance), each posterior mean and sigma with the prior it started from."""
    pack_id: str
    flight: str
    start_stamp_s: float
    nameplate_ah: float
    capacity_ah: float
    capacity_sigma_ah: float
    capacity_prior_ah: float
    capacity_prior_sigma_ah: float
    resistance_scale: float
    resistance_sigma: float
    resistance_prior: float
    resistance_prior_sigma: float
    charge_drawn_ah: float = NAN
    capacity_rest_ah: float = NAN         # rest to rest (estimation.rest_capacity), no prior
    capacity_rest_sigma_ah: float = NAN
    capacity_rest_systematic_ah: float = NAN   # its OCV-curve part: the same every flight
    voltage_offset_v: float = 0.0         # subtracted by the full-charge check: OCV not ours

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "FlightPackEstimate":
        names = cls.__dataclass_fields__
        return cls(**{k: (str(v) if k in ("pack_id", "flight") else float(v))
                      for k, v in d.items() if k in names})

    def capacity_likelihood(self) -> tuple[float, float] | None:
        """(mean, sigma) [Ah] of what this flight's data said of the capacity, or None: rest
        to rest where the flight has both rests, else the posterior with the prior divided
        out."""
        if math.isfinite(self.capacity_rest_ah) and self.capacity_rest_sigma_ah > 0.0:
            return self.capacity_rest_ah, self.capacity_rest_sigma_ah
        return flight_likelihood(self.capacity_ah, self.capacity_sigma_ah,
                                 self.capacity_prior_ah, self.capacity_prior_sigma_ah)

    def resistance_likelihood(self) -> tuple[float, float] | None:
        return flight_likelihood(self.resistance_scale, self.resistance_sigma,
                                 self.resistance_prior, self.resistance_prior_sigma)


def learnt_from(filt, pack_id: str, flight: str, start_stamp_s: float,
                charge_drawn_ah: float = NAN,
                voltage_offset_v: float = 0.0) -> FlightPackEstimate | None:
    """The learnt pack of an estimation.pack_filter.PackFilter at the end of a flight; None
    when it does not adapt the pack (the fixed filter) or never started. No rest-to-rest
    capacity when the full-charge check subtracted a ``voltage_offset_v`` (the fault
    detector's): the pack is charged above the configured chemistry's full, so the OCV curve
    the rests are read on is not this pack's."""
    e = filt.ekf
    if not filt.adaptive or not e.initialized:
        return None
    nominal = float(filt.capacity_nominal_ah)
    P, a = e.kf.P, e.adaptive
    rest = (filt.rests.estimate(filt.circuit, filt.circuit.capacity_c)
            if not voltage_offset_v > 0.0 else None) or (NAN, NAN, NAN)
    return FlightPackEstimate(
        pack_id=str(pack_id), flight=str(flight), start_stamp_s=float(start_stamp_s),
        nameplate_ah=nominal, capacity_ah=float(e.capacity_scale) * nominal,
        capacity_sigma_ah=math.sqrt(max(float(P[3, 3]), 0.0)) * nominal,
        capacity_prior_ah=nominal,
        capacity_prior_sigma_ah=float(a.initial_capacity_scale_sigma) * nominal,
        resistance_scale=float(e.resistance_scale),
        resistance_sigma=math.sqrt(max(float(P[4, 4]), 0.0)), resistance_prior=1.0,
        resistance_prior_sigma=float(a.initial_resistance_scale_sigma),
        charge_drawn_ah=float(charge_drawn_ah), capacity_rest_ah=float(rest[0]),
        capacity_rest_sigma_ah=float(rest[1]), capacity_rest_systematic_ah=float(rest[2]),
        voltage_offset_v=float(voltage_offset_v))


def flight_likelihood(post_mean: float, post_sigma: float, prior_mean: float,
                      prior_sigma: float) -> tuple[float, float] | None:
    """The posterior with the prior divided out (module docstring), or None when the flight
    added less than MIN_INFORMATION of the prior's information."""
    vals = (post_mean, post_sigma, prior_mean, prior_sigma)
    if not all(math.isfinite(v) for v in vals) or post_sigma <= 0 or prior_sigma <= 0:
        return None
    info_prior = 1.0 / prior_sigma ** 2
    info = 1.0 / post_sigma ** 2 - info_prior
    if info < MIN_INFORMATION * info_prior:
        return None
    mean = (post_mean / post_sigma ** 2 - prior_mean * info_prior) / info
    return mean, 1.0 / math.sqrt(info)


@dataclass(frozen=True)
class Trend:
    """A weighted line through (flight number, value +/- sigma): the value at the last flight
    and the slope per flight, each with its sigma; ``n`` points used; ``chi2_dof`` their
    scatter against their sigmas (the covariance is scaled by it when > 1)."""
    now: float = NAN
    now_sigma: float = NAN
    slope_per_flight: float = NAN
    slope_sigma: float = NAN
    n: int = 0
    chi2_dof: float = NAN

    @property
    def direction(self) -> str:
        """'falling' / 'rising' (slope beyond 2 sigma), 'steady', or 'unknown'."""
        if not (self.n >= 3 and math.isfinite(self.slope_sigma)):
            return "unknown"
        if self.slope_per_flight < -2 * self.slope_sigma:
            return "falling"
        if self.slope_per_flight > 2 * self.slope_sigma:
            return "rising"
        return "steady"


def trend(x, y, sigma, x_now: float | None = None) -> Trend:
    """Weighted least squares y = a + b x (module docstring), 'now' at ``x_now`` (default the
    last x); fewer than 3 points: the weighted mean, no slope."""
    x, y, s = (np.asarray(v, dtype=float) for v in (x, y, sigma))
    ok = np.isfinite(x) & np.isfinite(y) & np.isfinite(s) & (s > 0)
    x, y, w = x[ok], y[ok], 1.0 / s[ok] ** 2
    n = int(len(x))
    if n == 0:
        return Trend()
    if n < 3 or np.ptp(x) == 0:
        mean = float(np.sum(w * y) / np.sum(w))
        return Trend(mean, float(1.0 / math.sqrt(np.sum(w))), NAN, NAN, n, NAN)
    A = np.column_stack([np.ones(n), x - (x[-1] if x_now is None else x_now)])  # a = now
    cov = np.linalg.inv(A.T @ (A * w[:, None]))
    coef = cov @ (A.T @ (w * y))
    chi2_dof = float(np.sum(w * (y - A @ coef) ** 2) / (n - 2)) if n > 2 else NAN
    if math.isfinite(chi2_dof) and chi2_dof > 1.0:
        cov = cov * chi2_dof
    return Trend(float(coef[0]), float(math.sqrt(cov[0, 0])), float(coef[1]),
                 float(math.sqrt(cov[1, 1])), n, chi2_dof)


@dataclass
class PackHealth:
    """A pack's history: its flights in time order, the capacity [Ah] and resistance-scale
    trends, and the replace verdict with its reasons (REPLACE_RULE)."""
    pack_id: str
    flights: list[FlightPackEstimate]
    capacity: Trend
    resistance: Trend
    nameplate_ah: float
    replace_soon: bool = False
    reasons: list[str] = field(default_factory=list)
    uninformative_flights: int = 0
    caveats: list[str] = field(default_factory=list)    # what the figures may not show

    @property
    def capacity_fraction(self) -> float:
        return self.capacity.now / self.nameplate_ah if self.nameplate_ah > 0 else NAN


def flight_series(flights: list[FlightPackEstimate], which: str):
    """(flight numbers, what each informative flight's data said, its sigma, the count of
    flights that said nothing) of ``which``: 'capacity' [Ah] or 'resistance' [x]."""
    xs, ys, ss, skipped = [], [], [], 0
    for k, f in enumerate(flights):
        lik = f.capacity_likelihood() if which == "capacity" else f.resistance_likelihood()
        if lik is None:
            skipped += 1
            continue
        xs.append(k)
        ys.append(lik[0])
        ss.append(lik[1])
    return xs, ys, ss, skipped


def pack_health(flights: list[FlightPackEstimate]) -> PackHealth:
    """One pack's health from its flights (any order; sorted by start stamp)."""
    flights = sorted(flights, key=lambda f: (f.start_stamp_s, f.flight))
    if not flights:
        raise ValueError("pack_health: no flights")
    caveats = []
    above_full = sum(f.voltage_offset_v > 0.0 for f in flights)
    if above_full:     # the pack is not the configured chemistry: no flight's rests count
        flights = [replace(f, capacity_rest_ah=NAN, capacity_rest_sigma_ah=NAN,
                           capacity_rest_systematic_ah=NAN) for f in flights]
        caveats.append(OCV_CAVEAT.format(n=above_full))
    cx, cy, cs, c_skipped = flight_series(flights, "capacity")
    rx, ry, rs, _ = flight_series(flights, "resistance")
    last = len(flights) - 1          # x = the flight number; 'now' = the last flight
    cap, res = trend(cx, cy, cs, last), trend(rx, ry, rs, last)
    rel_sys = [f.capacity_rest_systematic_ah / f.capacity_rest_ah for f in flights
               if f.capacity_rest_ah > 0.0 and f.capacity_rest_systematic_ah >= 0.0]
    if rel_sys and math.isfinite(cap.now):   # the OCV curve's error does not average out
        cap = replace(cap, now_sigma=math.hypot(cap.now_sigma,
                                                float(np.median(rel_sys)) * cap.now))
    nameplate = flights[-1].nameplate_ah
    h = PackHealth(flights[0].pack_id, flights, cap, res, nameplate,
                   uninformative_flights=c_skipped, caveats=caveats)
    limit = REPLACE_CAPACITY_FRACTION * nameplate
    if math.isfinite(cap.now) and cap.now + 2 * cap.now_sigma < limit:
        h.reasons.append(f"capacity {cap.now:.2f} +/- {cap.now_sigma:.2f} Ah is below "
                         f"{limit:.2f} Ah ({REPLACE_CAPACITY_FRACTION:.0%} of {nameplate:g})")
    elif cap.direction == "falling":    # at or below the limit already: 0 flights left
        flights_left = max(cap.now - limit, 0.0) / -cap.slope_per_flight
        if flights_left <= REPLACE_HORIZON_FLIGHTS:
            when = f"in about {flights_left:.0f} flights" if flights_left > 0.0 else "now"
            h.reasons.append(f"capacity fading {cap.slope_per_flight * 1000:+.1f} mAh/flight: "
                             f"{REPLACE_CAPACITY_FRACTION:.0%} of the nameplate {when}")
    if math.isfinite(res.now) and res.now - 2 * res.now_sigma > REPLACE_RESISTANCE_SCALE:
        h.reasons.append(f"resistance {res.now:.2f} +/- {res.now_sigma:.2f} x the configured "
                         f"pack's, above {REPLACE_RESISTANCE_SCALE:g} x")
    h.replace_soon = bool(h.reasons)
    divided = sum(f.capacity_likelihood() is not None and not
                  math.isfinite(f.capacity_rest_ah) for f in flights)
    if divided and math.isfinite(res.now) and res.now > CAPACITY_CAVEAT_RESISTANCE_SCALE:
        h.caveats.append(CAPACITY_CAVEAT.format(n=divided, m=len(flights)))
    return h


def fleet_health(flights: list[FlightPackEstimate]) -> dict[str, PackHealth]:
    """{pack id: PackHealth} over every pack's flights."""
    by: dict[str, list[FlightPackEstimate]] = {}
    for f in flights:
        by.setdefault(f.pack_id, []).append(f)
    return {k: pack_health(v) for k, v in sorted(by.items())}


HISTORY_SECTION = "pack_history"      # the state file's section (extra) it lives in
MAX_FLIGHTS_PER_PACK = 100      # the section is rewritten at every save (1 Hz): kept small


class OnboardHistory:
    """The packs' histories on board, carried from flight to flight in the state file's
    ``pack_history`` section (read whatever the SOC snapshot's age or pack, like the
    aircraft's terms): per pack (the battery's serial number, else ``configured``) the
    learnt pack of each flight (:class:`FlightPackEstimate`). A flight starts when the
    filter initialises from a voltage (:meth:`new_flight`); its record is rewritten at every
    save, so a restart that resumes the snapshot goes on with the same flight. The last
    :data:`MAX_FLIGHTS_PER_PACK` flights of each pack are kept."""

    def __init__(self, filt, faults):
        self.filter, self.faults = filt, faults
        self.packs: dict[str, list[dict]] = {}
        self.flight: tuple[str, float] | None = None      # (flight id, start stamp [s])

    def new_flight(self, stamp_s: float) -> None:
        self.flight = (f"onboard {stamp_s:.3f}", float(stamp_s))

    def pack_id(self) -> str:
        return self.faults.pack_serial or "configured"

    def state(self, stamp_s: float | None) -> dict:
        """The section to save (this flight's record updated first)."""
        if self.flight is None and stamp_s is not None:
            self.new_flight(stamp_s)
        pid = self.pack_id()
        est = learnt_from(self.filter, pid, *self.flight,
                          voltage_offset_v=self.faults.voltage_offset_v) if self.flight else None
        if est is not None:
            flights = self.packs.setdefault(pid, [])
            rec = est.as_dict()
            if flights and flights[-1].get("flight") == est.flight:
                flights[-1] = rec
            else:
                flights.append(rec)
            del flights[:-MAX_FLIGHTS_PER_PACK]
        return {"version": 1, "packs": self.packs,
                "flight": list(self.flight) if self.flight else None}

    def resume(self, section: dict) -> None:
        """The histories of a saved section (entries that do not parse are dropped)."""
        packs = section.get("packs") if isinstance(section, dict) else None
        self.packs = {}
        for pid, flights in (packs or {}).items():
            good = []
            for rec in flights if isinstance(flights, list) else []:
                try:
                    good.append(FlightPackEstimate.from_dict(rec).as_dict())
                except (TypeError, ValueError, KeyError):
                    continue
            self.packs[str(pid)] = good
        fl = section.get("flight") if isinstance(section, dict) else None
        if isinstance(fl, list) and len(fl) == 2:
            self.flight = (str(fl[0]), float(fl[1]))

    def health(self, pack_id: str | None = None) -> PackHealth | None:
        """The history's health of ``pack_id`` (default: the pack in use), None if none."""
        flights = self.packs.get(pack_id or self.pack_id()) or []
        return pack_health([FlightPackEstimate.from_dict(f) for f in flights]) \
            if flights else None
