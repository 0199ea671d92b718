"""The run's figures, one definition each: the demo, ``uav_prop offline`` and the report call
these (SOC, its errors and the reserve as fractions [0..1] in the JSON; :func:`truth_rows`
words them for a human in % and percentage points).

Against a truth (the simulator's ``/sim/battery_truth``):

* :func:`reserve_crossing_s`: when the truth SOC first reaches the reserve (linear
  interpolation between the samples around the crossing).
* :func:`truth_reserve_time_s`: that crossing, or -- the truth does not reach the reserve
  within the run -- the truth continued at its own mean discharge rate of the run's last
  :data:`EXTEND_WINDOW_S` (a straight line through those samples); the rule says which.
* :func:`soc_error`: estimate - truth statistics at the estimate times (truth interpolated).
* :func:`soc_error_after`: RMSE and max |error| of the estimates from ``after_s`` on.
* :func:`endurance_error`: |predicted - actual remaining| / actual remaining over the
  estimates from 5 min on while the actual remaining time (to :func:`truth_reserve_time_s`)
  is > 0: median, 90th percentile, and the fraction whose bounds contain the actual.
* :func:`truth_metrics`: all of them over the VALID estimates (``valid`` and a finite SOC,
  :class:`~..bags.validity.ValidityTally`'s definition), the set the demo and the report show.

Of any bag (:func:`summary`, report.json; :func:`json_safe` makes such a dict strict JSON):

* :func:`flight_mask`: the flight part of the run (airborne by the navigation's landed state,
  else the battery power at least :data:`FLIGHT_POWER_FRACTION` of its 95th percentile): the
  endurance and range axes are scaled to it, not to hours of ground idle.
* :func:`speed_known`: estimates whose range rests on a speed the bag has (the estimate's
  measured ground/air speed, or the plan's legs); elsewhere range is n/a.
* :func:`coulomb_count`: a reference SOC on real logs with measured current: the first valid
  estimate minus the integral of the measured current over the pack's nameplate capacity.
"""
from __future__ import annotations

import math

import numpy as np

from ..bags.validity import STARTUP_S
from .data import BATTERY, ENDURANCE, NAVIGATION, STATUS, TRUTH, ReportData

ENDURANCE_FROM_S = 300.0        # endurance errors from 5 min on (the estimate has converged)
SOC_FROM_S = STARTUP_S          # SOC errors from 2 min on (the filter's start-up)
EXTEND_WINDOW_S = 120.0         # a truth that ends above the reserve: continued at this rate
CONVERGED_SOC = 0.02            # "SOC within 2 points"
FLIGHT_POWER_FRACTION = 0.25    # flight part: battery power >= this x its 95th percentile
AIRBORNE = (2.0, 3.0, 4.0)      # NavigationState LANDED_IN_AIR, _TAKEOFF, _LANDING
NO_SPEED = "no estimate has a speed (no airspeed or ground speed, no plan)"
MIN_GROUND_S = 10.0             # a shorter dip in the flight part is still flight


def reserve_crossing_s(t_s: np.ndarray, soc: np.ndarray, reserve: float) -> float | None:
    """First time the truth SOC reaches ``reserve`` [s]; None: not within the samples."""
    below = np.nonzero(soc <= reserve)[0]
    if not below.size:
        return None
    k = int(below[0])
    if k == 0:
        return float(t_s[0])
    f = (soc[k - 1] - reserve) / (soc[k - 1] - soc[k])
    return float(t_s[k - 1] + f * (t_s[k] - t_s[k - 1]))


def soc_error(est_t_s, est_soc, truth_t_s, truth_soc) -> dict | None:
    """Estimated minus true SOC at the estimate times (truth interpolated); None w/o truth."""
    ok = np.isfinite(est_soc)
    if len(truth_t_s) < 2 or not ok.any():
        return None
    inside = ok & (est_t_s >= truth_t_s[0]) & (est_t_s <= truth_t_s[-1])
    e = est_soc[inside] - np.interp(est_t_s[inside], truth_t_s, truth_soc)
    if not len(e):
        return None
    after = est_t_s[inside] >= est_t_s[inside][0] + 60.0
    return {"max_abs": float(np.max(np.abs(e))), "rms": float(np.sqrt(np.mean(e ** 2))),
            "mean": float(np.mean(e)),
            "max_abs_after_60s": float(np.max(np.abs(e[after]))) if after.any() else math.nan,
            "final": float(e[-1]), "n": int(len(e))}


def soc_error_after(est_t_s, est_soc, truth_t_s, truth_soc,
                    after_s: float = SOC_FROM_S) -> dict:
    """``soc_rmse_after_120s`` and ``soc_max_abs_err_after_120s`` (None: no estimate then)."""
    m = (est_t_s >= after_s) & np.isfinite(est_soc)
    err = est_soc[m] - np.interp(est_t_s[m], truth_t_s, truth_soc)
    return {"soc_rmse_after_120s": float(np.sqrt(np.mean(err ** 2))) if m.any() else None,
            "soc_max_abs_err_after_120s": float(np.max(np.abs(err))) if m.any() else None}


def endurance_error(t_s, endurance_s, lower_s, upper_s, t_reserve_s: float,
                    use=True) -> dict:
    """The endurance figures of the module docstring ({} when no estimate qualifies);
    ``use``: a mask of the estimates to consider (e.g. the valid ones)."""
    actual = t_reserve_s - t_s
    sel = use & (t_s >= ENDURANCE_FROM_S) & (actual > 0) & np.isfinite(endurance_s)
    if not sel.any():
        return {}
    frac = np.abs(endurance_s[sel] - actual[sel]) / actual[sel]
    inside = (lower_s[sel] <= actual[sel]) & (actual[sel] <= upper_s[sel])
    return {"endurance_err_median_frac": float(np.median(frac)),
            "endurance_err_p90_frac": float(np.percentile(frac, 90)),
            "endurance_bounds_cover_frac": float(np.mean(inside))}


def truth_reserve_time_s(truth_t_s, truth_soc, reserve: float,
                         extend: bool = True) -> tuple[float | None, str]:
    """When [s] the truth reaches ``reserve`` and the rule that gave it (module docstring);
    ``extend`` False (a run stopped before its end, the rest not flown): only if reached."""
    t = reserve_crossing_s(truth_t_s, truth_soc, reserve)
    if t is not None:
        return t, "reached"
    if not extend:
        return None, "not reached before the run was stopped (not extrapolated)"
    if len(truth_t_s) < 2:
        return None, "not reached within the bag"
    w = (truth_t_s >= truth_t_s[-1] - EXTEND_WINDOW_S) & np.isfinite(truth_soc)
    rate = -np.polyfit(truth_t_s[w], truth_soc[w], 1)[0] if w.sum() >= 2 else 0.0
    if not rate > 0.0:
        return None, "not reached within the bag (the truth is not discharging at its end)"
    t = float(truth_t_s[-1] + (truth_soc[-1] - reserve) / rate)
    return t, (f"extrapolated: not reached within the bag; the truth continued at its rate of "
               f"the last {EXTEND_WINDOW_S:.0f} s, {100 * 60 * rate:.2f} % per min")


def truth_metrics(est_t_s, est_soc, est_valid, endurance_s, lower_s, upper_s,
                  reserve: float, truth_t_s, truth_soc, extend: bool = True) -> dict:
    """The accuracy figures against a truth over the valid estimates (module docstring);
    ``est_valid``: the estimates' ``valid`` flags; ``extend``: as in
    :func:`truth_reserve_time_s`. None = not available."""
    est_t_s, est_soc = np.asarray(est_t_s, float), np.asarray(est_soc, float)
    ok = (np.asarray(est_valid, float) > 0.5) & np.isfinite(est_soc)
    s: dict = {"final_soc_true": finite_or_none(truth_soc[-1]) if len(truth_soc) else None,
               "reserve_soc": finite_or_none(reserve),
               "soc_error": soc_error(est_t_s[ok], est_soc[ok], truth_t_s, truth_soc)}
    s.update(soc_error_after(est_t_s[ok], est_soc[ok], truth_t_s, truth_soc))
    near = np.abs(est_soc - np.interp(est_t_s, truth_t_s, truth_soc)) <= CONVERGED_SOC
    k = np.nonzero(ok & near)[0]
    s["soc_converged_within_2pt_at_s"] = float(est_t_s[k[0]]) if k.size else None
    t_res, how = truth_reserve_time_s(truth_t_s, truth_soc, reserve, extend)
    s["t_reserve_true_s"], s["t_reserve_rule"] = finite_or_none(t_res), how
    s.update({"endurance_err_median_frac": None, "endurance_err_p90_frac": None,
              "endurance_bounds_cover_frac": None})
    if t_res is not None:
        s.update(endurance_error(est_t_s, np.asarray(endurance_s, float),
                                 np.asarray(lower_s, float), np.asarray(upper_s, float),
                                 t_res, ok))
    return s


def percent(v, spec: str = "{:.1f} %") -> str:
    """A fraction in % (or percentage points: ``spec`` "{:.2f} pt"); None/NaN -> "n/a"."""
    return "n/a" if v is None or not math.isfinite(v) else spec.format(100 * v)


def truth_rows(s: dict) -> list[tuple[str, str]]:
    """The figures of :func:`truth_metrics` in words: [(label, text)], SOC in %, its errors
    in percentage points (pt), endurance errors in % of the actual (demo, offline, report)."""
    t_res, pt = s.get("t_reserve_true_s"), "{:.2f} pt"
    conv, res = s.get("soc_converged_within_2pt_at_s"), s.get("reserve_soc")
    return [
        ("SOC error vs truth from 2 min: rms / max",
         f"{percent(s.get('soc_rmse_after_120s'), pt)} / "
         f"{percent(s.get('soc_max_abs_err_after_120s'), pt)}"),
        ("SOC within 2 pt of the truth from", "n/a" if conv is None else f"{conv:.1f} s"),
        ("truth reaches the reserve" + ("" if res is None else f" ({percent(res, '{:.0f} %')})"),
         ("n/a" if t_res is None else f"{t_res:.0f} s") + f" ({s.get('t_reserve_rule')})"),
        ("endurance error median / p90 (from 5 min)",
         f"{percent(s.get('endurance_err_median_frac'))} / "
         f"{percent(s.get('endurance_err_p90_frac'))}"),
        ("endurance bounds contain the actual", percent(s.get("endurance_bounds_cover_frac")))]


def _fill_short_gaps(t_s: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """``inside`` with every False run shorter than :data:`MIN_GROUND_S` set True (a power dip
    in flight is not a landing, nor the first second before the first power sample)."""
    out, k, n = inside.copy(), 0, len(inside)
    while k < n:
        if out[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and not inside[j + 1]:
            j += 1
        if (t_s[j + 1] if j + 1 < n else t_s[j]) - t_s[max(k - 1, 0)] < MIN_GROUND_S:
            out[k:j + 1] = True
        k = j + 1
    return out


def flight_mask(d: ReportData, t_s: np.ndarray) -> np.ndarray:
    """Which of the times ``t_s`` (ascending) are in the flight part (module docstring); all
    of them when the bag cannot tell (no landed state, no power)."""
    t_s = np.asarray(t_s, float)
    inside = _flight_samples(d, t_s)
    return _fill_short_gaps(t_s, inside) if inside.sum() >= 2 else np.ones(len(t_s), bool)


def _flight_samples(d: ReportData, t_s: np.ndarray) -> np.ndarray:
    if d.has(NAVIGATION):
        n = d.series[NAVIGATION]
        known = n["landed"] > 0.5
        if known.sum() >= 2:
            air = np.isin(n["landed"][known], AIRBORNE).astype(float)
            inside = np.interp(t_s, n["t"][known], air) > 0.5
            if inside.sum() >= 2:
                return inside
    t_p, p = d.series[ENDURANCE]["t"], d.series[ENDURANCE]["power_w"]
    if d.has(BATTERY) and np.isfinite(d.series[BATTERY]["power_w"]).mean() > 0.5:
        t_p, p = d.series[BATTERY]["t"], d.series[BATTERY]["power_w"]
    fin = np.isfinite(p)
    if fin.sum() < 2:
        return np.ones(len(t_s), bool)
    on = (p[fin] >= FLIGHT_POWER_FRACTION * np.percentile(p[fin], 95)).astype(float)
    return np.interp(t_s, t_p[fin], on) > 0.5


def speed_known(d: ReportData) -> np.ndarray:
    """Per estimate: its range rests on a speed of the bag (module docstring)."""
    e = d.series[ENDURANCE]
    return np.isfinite(e["speed_mps"]) | (e["plan_speed"] > 0.5)


def coulomb_count(d: ReportData, capacity_ah: float) -> dict | None:
    """The coulomb-count reference SOC (module docstring): {"t", "soc", "label"}, or None
    when the bag has no measured current (finite in fewer than half the samples), no valid
    estimate or no nameplate capacity."""
    if not d.has(BATTERY) or not (capacity_ah > 0.0):
        return None
    b, e = d.series[BATTERY], d.series[ENDURANCE]
    fin = np.isfinite(b["current_a"])
    ok = np.nonzero((e["valid"] > 0.5) & np.isfinite(e["soc"]))[0]
    if fin.mean() < 0.5 or not ok.size:
        return None
    t, i = b["t"][fin], b["current_a"][fin]
    t0, soc0 = float(e["t"][ok[0]]), float(e["soc"][ok[0]])
    after = t >= t0
    if after.sum() < 2:
        return None
    t, i = t[after], i[after]
    ah = np.concatenate([[0.0], np.cumsum(0.5 * (i[1:] + i[:-1]) * np.diff(t))]) / 3600.0
    return {"t": t, "soc": soc0 - ah / capacity_ah,
            "label": f"coulomb count: measured current from the first valid estimate "
                     f"({soc0:.1%} at {t0:.0f} s), nameplate {capacity_ah:g} Ah"}


def soc_at_landing(d: ReportData) -> tuple[float, str] | None:
    """What the SOC was at the end of the flight part (:func:`flight_mask`), the reference the
    plan forecast's landing SOC is drawn against: the truth where the bag has one, else the
    coulomb count, else the last valid estimate; (SOC, what it is) or None."""
    e = d.series[ENDURANCE]
    sources = []
    if d.has(TRUTH):
        sources.append((d.series[TRUTH]["t"], d.series[TRUTH]["soc"], "true SOC (sim)"))
    if d.coulomb is not None:
        sources.append((d.coulomb["t"], d.coulomb["soc"], "coulomb count"))
    ok = (e["valid"] > 0.5) & np.isfinite(e["soc"])
    sources.append((e["t"][ok], e["soc"][ok], "last valid estimate"))
    for t, soc, what in sources:
        t, soc = np.asarray(t, float), np.asarray(soc, float)
        fin = np.isfinite(soc)
        if fin.sum() < 2:
            continue
        air = flight_mask(d, t[fin])
        k = np.nonzero(air)[0]
        if k.size:
            t_end = float(t[fin][k[-1]])
            return float(soc[fin][k[-1]]), f"{what} at the end of the flight ({t_end / 60:.1f} min)"
    return None


def finite_or_none(v):
    """JSON-safe float (NaN/inf -> None)."""
    return float(v) if v is not None and math.isfinite(v) else None


def json_safe(o):
    """Strict-JSON copy of ``o``, recursively: NaN/inf -> None, numpy scalars -> Python,
    tuples -> lists (report.json, the bench's and realdata's results.json)."""
    if isinstance(o, dict):
        return {k: json_safe(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [json_safe(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    return o


def summary(d: ReportData, coulomb: dict | None = None) -> dict:
    """The report's headline figures (SI, fractions; None = not available); ``coulomb``: the
    :func:`coulomb_count` reference, if any."""
    e = d.series[ENDURANCE]
    ok = (e["valid"] > 0.5) & np.isfinite(e["soc"])
    v = d.validity
    s: dict = {"bag": d.bag, "duration_s": d.duration_s, "estimates": int(len(e["t"])),
               "valid_fraction": finite_or_none(v.valid_fraction),
               "valid_fraction_after_startup": finite_or_none(v.judged_valid_fraction),
               "invalid_reasons": v.as_dict()["invalid_reasons"], "status_counts": {}}
    for code in np.unique(e["status"]):
        s["status_counts"][STATUS.get(int(code), str(int(code)))] = \
            int(np.sum(e["status"] == code))
    speed = speed_known(d)
    if ok.any():
        i0, i1 = np.nonzero(ok)[0][[0, -1]]
        s.update(first_soc=finite_or_none(e["soc"][i0]), final_soc=finite_or_none(e["soc"][i1]),
                 final_soc_std=finite_or_none(e["soc_std"][i1]),
                 final_endurance_s=finite_or_none(e["endurance_s"][i1]),
                 final_range_m=finite_or_none(e["range_m"][i1]) if speed[i1] else None)
    s["range_rule"] = ("speed measured or planned" if speed.any() else
                       NO_SPEED)
    s["unbounded_endurance_estimates"] = int(np.sum(np.isinf(e["endurance_s"])))
    if coulomb is not None:
        at = np.interp(coulomb["t"], e["t"][ok], e["soc"][ok])
        s["coulomb_count"] = {"label": coulomb["label"],
                              "final_soc": finite_or_none(coulomb["soc"][-1]),
                              "rms_difference": finite_or_none(
                                  float(np.sqrt(np.mean((at - coulomb["soc"]) ** 2))))}
    if d.has(TRUTH):
        tr = d.series[TRUTH]
        res = e["reserve_soc"][np.isfinite(e["reserve_soc"])]
        s.update(truth_metrics(e["t"], e["soc"], e["valid"], e["endurance_s"],
                               e["endurance_lower_s"], e["endurance_upper_s"],
                               float(res[-1]) if len(res) else 0.2, tr["t"], tr["soc"]))
    return s
