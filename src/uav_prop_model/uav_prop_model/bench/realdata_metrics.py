"""Accuracy metrics of the estimator on a real logged flight (ROS-free: numpy arrays in, floats out).

Issue 11 item 8 (``make realdata``). The truth on a real flight needs no model: the charge
drawn (integral of the measured current) and the rest voltage after landing. Inputs
(:class:`FlightData`): the measured samples fed to the estimator (time, voltage, current
positive discharging) and what it published for them (EnduranceEstimate: SOC, sigma,
endurance, valid; EstimatorState: measured and one-step predicted voltage), all on one
time axis [s].

Flight phases (from the measured current only):

* **airborne**: a sample with current > ``AIRBORNE_CURRENT_A`` (5 A; the M100 hovers at
  ~15-25 A, the motors off draw < 1 A).
* **take-off** ``t_takeoff``: the first airborne sample; **landing** ``t_landing``: the last.
  **In flight** = ``t_takeoff <= t <= t_landing``.
* **post-landing rest**: the trailing run of samples with |current| < ``REST_CURRENT_A``
  (1 A) after the landing, kept only if it lasts >= ``MIN_REST_S`` (5 s).

Metrics (each NaN, with a note, when its phase is absent from the log):

* ``valid_frac_airborne``: fraction of the EnduranceEstimate outputs with ``valid`` true
  among those stamped at an airborne sample at ``t >= t_takeoff + SETTLE_S`` (30 s).
* ``soc_rmse_vs_coulomb``: RMSE over the in-flight outputs of ``soc - soc_cc`` with the
  coulomb count ``soc_cc(t) = soc_0 - Q(t_takeoff, t) / (capacity_ah x 3600)``, ``Q`` the
  trapezoidal integral of the measured current, ``soc_0`` the estimator's own SOC at
  take-off (its last output at or before ``t_takeoff``, else its first output).
* ``soc_2sigma_coverage``: fraction of those in-flight outputs with
  ``|soc - soc_cc| <= 2 soc_std`` (issue 12 target: >= 0.90).
* ``n_valid_far_off`` (extra, not in the table): valid in-flight outputs more than
  ``FAR_OFF_SOC`` (0.05) and 2 soc_std from the coulomb count (issue 27 target: 0 anywhere).
* ``voltage_rmse_airborne_v``: RMSE of EstimatorState ``predicted_voltage_v`` (the
  one-step prediction before the update) minus ``measured_voltage_v`` over the airborne
  samples from take-off (samples without a prediction -- the first one -- are skipped).
* ``soc_rest_gap``: the estimator's SOC at the end of the post-landing rest minus the SOC
  whose open-circuit voltage is the rest voltage (median measured voltage over the last
  ``REST_VOLTAGE_WINDOW_S`` = 2 s of the rest), through the configured pack's OCV curve
  (``ocv_soc``). The pack is still relaxing after 5-70 s of rest (the M100 logs: +0.14 V in
  the last 10 s of a 14 s rest, +0.01-0.02 V after 45-70 s), so the rest voltage sits below
  the true OCV and the gap is biased positive: with dOCV/dSOC ~2.4-3.8 V for the paper's
  curve scaled to 6S at SOC 0.3-0.7, each 0.1 V still to recover is ~0.03-0.04 of SOC.
* ``endurance_slope``: d endurance / dt over **steady-load windows**. The flight from
  ``t_takeoff + SETTLE_S`` to ``t_landing`` is cut into consecutive, non-overlapping
  ``STEADY_WINDOW_S`` (20 s) windows; a window is steady-load when every measured sample in
  it is airborne and the 5 s centred moving average of the measured power V x I stays within
  +/- ``STEADY_POWER_TOL`` (10 %) of the window's mean power. In a steady window the slope
  is the least-squares slope of the finite ``endurance_s`` outputs against time (at least
  ``MIN_WINDOW_OUTPUTS`` = 10 outputs, valid or not); the flight's value is the median over
  its steady windows. At constant power an exact estimator gives -1 (one second of
  endurance used per second).

:func:`flight_metrics` returns the metrics and a :class:`Phases`; :func:`summarize` the
medians over flights and the issue 11 targets (median within target and no flight worse than
twice the target).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np

AIRBORNE_CURRENT_A = 5.0
REST_CURRENT_A = 1.0
MIN_REST_S = 5.0
SETTLE_S = 30.0
REST_VOLTAGE_WINDOW_S = 2.0
STEADY_WINDOW_S = 20.0
STEADY_POWER_TOL = 0.10
STEADY_SMOOTH_S = 5.0
MIN_WINDOW_OUTPUTS = 10
FAR_OFF_SOC = 0.05

METRICS = ("valid_frac_airborne", "soc_rmse_vs_coulomb", "soc_2sigma_coverage",
           "voltage_rmse_airborne_v", "soc_rest_gap", "endurance_slope")


@dataclass(frozen=True)
class Target:
    """``kind``: 'min' (value >= goal), 'max' (value <= goal), 'abs_max' (|value| <= goal),
    'around' (|value - goal| <= tol). "2x the target" doubles the allowed shortfall/excess."""

    kind: str
    goal: float
    tol: float = 0.0

    def excess(self, v: float) -> float:
        """How far ``v`` is outside the target (<= 0: met), in the target's own units."""
        if self.kind == "min":
            return self.goal - v
        if self.kind == "max":
            return v - self.goal
        if self.kind == "abs_max":
            return abs(v) - self.goal
        return abs(v - self.goal) - self.tol

    def slack(self) -> float:
        """Allowed deviation from the ideal: distance from ideal to the target boundary."""
        if self.kind == "min":
            return 1.0 - self.goal          # fractions: ideal 1
        if self.kind in ("max", "abs_max"):
            return self.goal                # ideal 0
        return self.tol

    def met(self, v: float) -> bool:
        return math.isfinite(v) and self.excess(v) <= 0.0

    def within_2x(self, v: float) -> bool:
        """Not worse than twice the target: the deviation from the ideal is <= 2 x slack."""
        return math.isfinite(v) and self.excess(v) <= self.slack()

    def text(self) -> str:
        if self.kind == "abs_max":
            return f"within ±{self.goal:g}"
        sym = {"min": ">=", "max": "<="}.get(self.kind)
        return f"{sym} {self.goal:g}" if sym else f"{self.goal:g} ± {self.tol:g}"


TARGETS: dict[str, Target] = {
    "valid_frac_airborne": Target("min", 0.95),
    "soc_rmse_vs_coulomb": Target("max", 0.03),
    "soc_2sigma_coverage": Target("min", 0.90),
    "voltage_rmse_airborne_v": Target("max", 0.10),
    "soc_rest_gap": Target("abs_max", 0.03),
    "endurance_slope": Target("around", -1.0, 0.25),
}


@dataclass
class FlightData:
    """One flight: measured input samples and the estimator's outputs (times in s)."""

    t_s: np.ndarray                     # measured samples
    voltage_v: np.ndarray
    current_a: np.ndarray               # positive discharging
    est_t_s: np.ndarray                 # EnduranceEstimate
    soc: np.ndarray
    soc_std: np.ndarray
    endurance_s: np.ndarray
    valid: np.ndarray                   # bool or 0/1
    state_t_s: np.ndarray               # EstimatorState
    measured_voltage_v: np.ndarray
    predicted_voltage_v: np.ndarray

    def __post_init__(self):
        for f in self.__dataclass_fields__:
            setattr(self, f, np.asarray(getattr(self, f), dtype=float))


@dataclass
class Phases:
    t_takeoff_s: float = math.nan
    t_landing_s: float = math.nan
    rest_start_s: float = math.nan
    rest_end_s: float = math.nan
    rest_voltage_v: float = math.nan
    steady_windows: list[tuple[float, float]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def phases(d: FlightData) -> Phases:
    """Take-off, landing and the post-landing rest from the measured current."""
    ph = Phases()
    t, i = d.t_s, d.current_a
    air = np.nonzero(i > AIRBORNE_CURRENT_A)[0]
    if not air.size:
        ph.notes.append(f"no take-off: current never above {AIRBORNE_CURRENT_A:g} A")
        return ph
    ph.t_takeoff_s, ph.t_landing_s = float(t[air[0]]), float(t[air[-1]])
    k = len(t)
    while k > air[-1] + 1 and abs(i[k - 1]) < REST_CURRENT_A:
        k -= 1
    if k < len(t) and t[-1] - t[k] >= MIN_REST_S:
        ph.rest_start_s, ph.rest_end_s = float(t[k]), float(t[-1])
        last = (t >= t[-1] - REST_VOLTAGE_WINDOW_S) & (t >= t[k])
        ph.rest_voltage_v = float(np.median(d.voltage_v[last]))
    else:
        rest = t[-1] - t[k] if k < len(t) else 0.0
        ph.notes.append(f"no post-landing rest of >= {MIN_REST_S:g} s (current within "
                        f"±{REST_CURRENT_A:g} A for {rest:.1f} s at the end of the log)")
    return ph


def _cumulative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal running integral of ``y`` over ``t`` (0 at the first sample)."""
    return np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))))


def charge_drawn_c(d: FlightData, t_from_s: float, at_s) -> np.ndarray:
    """Measured charge drawn [C] from ``t_from_s`` to each of ``at_s``."""
    q = _cumulative(d.t_s, d.current_a)
    return np.interp(at_s, d.t_s, q) - np.interp(t_from_s, d.t_s, q)


def coulomb_soc(d: FlightData, t_from_s: float, soc_0: float, capacity_ah: float,
                at_s: np.ndarray) -> np.ndarray:
    """``soc_0`` minus the measured charge drawn since ``t_from_s`` / capacity, at ``at_s``."""
    return soc_0 - charge_drawn_c(d, t_from_s, at_s) / (capacity_ah * 3600.0)


def _rmse(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e ** 2))) if len(e) else math.nan


def _current_at(d: FlightData, at_s: np.ndarray) -> np.ndarray:
    """Measured current of the sample at or before each time (outputs carry its stamp)."""
    k = np.clip(np.searchsorted(d.t_s, at_s, side="right") - 1, 0, len(d.t_s) - 1)
    return d.current_a[k]


def steady_windows(d: FlightData, t0_s: float, t1_s: float) -> list[tuple[float, float]]:
    """The steady-load windows in [t0_s, t1_s] (definition in the module docstring)."""
    p = d.voltage_v * d.current_a
    energy = _cumulative(d.t_s, p)
    half = 0.5 * STEADY_SMOOTH_S
    out = []
    a = t0_s
    while a + STEADY_WINDOW_S <= t1_s:
        b = a + STEADY_WINDOW_S
        sel = (d.t_s >= a) & (d.t_s < b)
        if sel.sum() >= 2 and np.all(d.current_a[sel] > AIRBORNE_CURRENT_A):
            ts = d.t_s[sel]
            lo = np.clip(ts - half, d.t_s[0], d.t_s[-1])
            hi = np.clip(ts + half, d.t_s[0], d.t_s[-1])
            avg = (np.interp(hi, d.t_s, energy) - np.interp(lo, d.t_s, energy)) / \
                np.maximum(hi - lo, 1e-9)
            mean = float(np.mean(p[sel]))
            if mean > 0 and np.all(np.abs(avg - mean) <= STEADY_POWER_TOL * mean):
                out.append((float(a), float(b)))
        a = b
    return out


def _slope(t: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(y)
    if ok.sum() < MIN_WINDOW_OUTPUTS:
        return math.nan
    t, y = t[ok], y[ok]
    tc = t - t.mean()
    den = float(np.sum(tc * tc))
    return float(np.sum(tc * (y - y.mean())) / den) if den > 0 else math.nan


def flight_metrics(d: FlightData, capacity_ah: float,
                   ocv_soc: Callable[[float], float]) -> tuple[dict, Phases]:
    """The metrics of the module docstring for one flight (NaN where a phase is missing)."""
    ph = phases(d)
    m = {k: math.nan for k in METRICS}
    m["n_outputs"] = int(len(d.est_t_s))
    if math.isnan(ph.t_takeoff_s):
        return m, ph
    te = d.est_t_s
    i_out = _current_at(d, te)
    sel = (i_out > AIRBORNE_CURRENT_A) & (te >= ph.t_takeoff_s + SETTLE_S)
    m["n_airborne_outputs"] = int(sel.sum())
    if sel.any():
        m["valid_frac_airborne"] = float(np.mean(d.valid[sel] > 0.5))
    else:
        ph.notes.append(f"no airborne output after the first {SETTLE_S:g} s")
    finite = np.isfinite(d.soc)
    before = np.nonzero(finite & (te <= ph.t_takeoff_s))[0]
    after = np.nonzero(finite)[0]
    if after.size:
        k0 = before[-1] if before.size else after[0]
        soc_0, t_0 = float(d.soc[k0]), max(float(te[k0]), ph.t_takeoff_s)
        fl = finite & (te >= ph.t_takeoff_s) & (te <= ph.t_landing_s)
        if fl.any():
            ref = coulomb_soc(d, t_0, soc_0, capacity_ah, te[fl])
            err = d.soc[fl] - ref
            m["soc_rmse_vs_coulomb"] = _rmse(err)
            sd = d.soc_std[fl]
            m["soc_2sigma_coverage"] = float(np.mean(np.abs(err) <= 2.0 * sd))
            far = (np.abs(err) > FAR_OFF_SOC) & (np.abs(err) > 2.0 * sd) & (d.valid[fl] > 0.5)
            m["n_valid_far_off"] = int(far.sum())
            m["soc_at_takeoff"], m["coulomb_from_s"] = soc_0, t_0
            m["charge_drawn_ah"] = float(charge_drawn_c(d, t_0, ph.t_landing_s)) / 3600.0
    ts = d.state_t_s
    air = (_current_at(d, ts) > AIRBORNE_CURRENT_A) & (ts >= ph.t_takeoff_s) & \
        (ts <= ph.t_landing_s)
    m["voltage_rmse_airborne_v"] = _rmse(d.predicted_voltage_v[air] - d.measured_voltage_v[air])
    if math.isfinite(ph.rest_voltage_v):
        at_end = np.nonzero(finite & (te <= ph.rest_end_s))[0]
        if at_end.size:
            m["soc_rest_ocv"] = float(ocv_soc(ph.rest_voltage_v))
            m["soc_rest_est"] = float(d.soc[at_end[-1]])
            m["soc_rest_gap"] = m["soc_rest_est"] - m["soc_rest_ocv"]
    ph.steady_windows = steady_windows(d, ph.t_takeoff_s + SETTLE_S, ph.t_landing_s)
    slopes = [_slope(te[(te >= a) & (te < b)], d.endurance_s[(te >= a) & (te < b)])
              for a, b in ph.steady_windows]
    slopes = [s for s in slopes if math.isfinite(s)]
    m["n_steady_windows"] = len(ph.steady_windows)
    if slopes:
        m["endurance_slope"] = float(np.median(slopes))
    elif ph.steady_windows:
        ph.notes.append("no steady window with enough finite endurance outputs")
    else:
        ph.notes.append("no steady-load window")
    return m, ph


def summarize(per_flight: Mapping[str, Mapping[str, float]],
              metrics: Sequence[str] = METRICS) -> dict:
    """Median (and worst) over flights per metric, with the issue 11 target verdicts."""
    out = {}
    for k in metrics:
        vals = np.array([float(f.get(k, math.nan)) for f in per_flight.values()], dtype=float)
        ok = vals[np.isfinite(vals)]
        med = float(np.median(ok)) if len(ok) else math.nan
        row = {"median": med, "n_flights": int(len(ok)),
               "min": float(ok.min()) if len(ok) else math.nan,
               "max": float(ok.max()) if len(ok) else math.nan}
        tgt = TARGETS.get(k)
        if tgt is not None:
            worst = [n for n, f in per_flight.items()
                     if math.isfinite(float(f.get(k, math.nan)))
                     and not tgt.within_2x(float(f[k]))]
            row.update(target=tgt.text(), median_met=tgt.met(med),
                       flights_worse_than_2x_target=worst,
                       met=bool(tgt.met(med) and not worst and len(ok) > 0))
        out[k] = row
    return out
