"""The report's accuracy figures against a truth, one definition each (the demo uses them too).

* :func:`reserve_crossing_s`: when the truth SOC first reaches the reserve (linear
  interpolation between the samples around the crossing).
* :func:`soc_error`: estimate - truth statistics at the estimate times (truth interpolated).
* :func:`soc_error_after`: RMSE and max |error| of the estimates from ``after_s`` on.
* :func:`endurance_error`: |predicted - actual remaining| / actual remaining over the
  estimates from 5 min on while the actual remaining time (to the truth's reserve crossing)
  is > 0: median, 90th percentile, and the fraction whose bounds contain the actual.
* :func:`summary`: the headline figures of a :class:`~.data.ReportData` (report.json);
  :func:`json_safe` makes any such dict strict JSON.
"""
from __future__ import annotations

import math

import numpy as np

from .data import ENDURANCE, STATUS, TRUTH, ReportData

ENDURANCE_FROM_S = 300.0        # endurance errors from 5 min on (the estimate has converged)
SOC_FROM_S = 120.0              # SOC errors from 2 min on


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


def true_reserve_time_s(data: ReportData) -> tuple[float | None, str]:
    """When [s] the truth SOC reaches the estimator's last published reserve (sim bags only),
    and the rule that gave it."""
    if not data.has(TRUTH):
        return None, "no truth in the bag"
    truth, end = data.series[TRUTH], data.series[ENDURANCE]
    res = end["reserve_soc"][np.isfinite(end["reserve_soc"])]
    t = reserve_crossing_s(truth["t"], truth["soc"], float(res[-1]) if len(res) else 0.2)
    return t, "reached" if t is not None else "not reached within the bag"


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


def summary(d: ReportData) -> dict:
    """The report's headline figures (SI, fractions; None = not available)."""
    e = d.series[ENDURANCE]
    ok = (e["valid"] > 0.5) & np.isfinite(e["soc"])
    s: dict = {"bag": d.bag, "duration_s": d.duration_s, "estimates": int(len(e["t"])),
               "valid_fraction": finite_or_none(float(np.mean(ok))) if len(ok) else None,
               "status_counts": {}}
    for code in np.unique(e["status"]):
        s["status_counts"][STATUS.get(int(code), str(int(code)))] = \
            int(np.sum(e["status"] == code))
    if ok.any():
        i0, i1 = np.nonzero(ok)[0][[0, -1]]
        s.update(first_soc=finite_or_none(e["soc"][i0]), final_soc=finite_or_none(e["soc"][i1]),
                 final_soc_std=finite_or_none(e["soc_std"][i1]),
                 final_endurance_s=finite_or_none(e["endurance_s"][i1]),
                 final_range_m=finite_or_none(e["range_m"][i1]))
    s["unbounded_endurance_estimates"] = int(np.sum(np.isinf(e["endurance_s"])))
    if d.has(TRUTH):
        tr = d.series[TRUTH]
        s["final_soc_true"] = finite_or_none(tr["soc"][-1])
        s["soc_error"] = soc_error(e["t"][ok], e["soc"][ok], tr["t"], tr["soc"])
        s.update(soc_error_after(e["t"][ok], e["soc"][ok], tr["t"], tr["soc"]))
        t_res, how = true_reserve_time_s(d)
        s["t_reserve_true_s"], s["t_reserve_rule"] = finite_or_none(t_res), how
        if t_res is not None:
            s.update({k: finite_or_none(v) for k, v in endurance_error(
                e["t"], e["endurance_s"], e["endurance_lower_s"], e["endurance_upper_s"],
                t_res, ok).items()})
    return s
