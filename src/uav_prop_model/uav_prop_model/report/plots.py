"""Flight report figures from :class:`~.data.ReportData` (matplotlib, Agg).

Each ``fig_*`` returns the PNG path, or a one-line reason why the bag cannot give that figure
(no PropulsionState in a battery-only bag, no position, ...). Non-finite values are never
plotted as numbers: ``inf`` endurance (no load) is left out of the line and counted in the
title, NaN makes a gap; the y limits come from the finite values only -- for endurance and
range from the flight part (:func:`~.metrics.flight_mask`; the ground part is shaded), so hours
of ground idle do not flatten the flight. SOC is drawn in %; the coulomb-count reference
(:func:`~.metrics.coulomb_count`) where the bag has measured current; range only where it
rests on a speed the bag has (:func:`~.metrics.speed_known`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .data import (BATTERY, ENDURANCE, ESTIMATOR_STATE, FORECAST, NAVIGATION, PROPULSION,
                   TRUTH, ReportData)
from .metrics import NO_SPEED, flight_mask, soc_at_landing, speed_known, truth_reserve_time_s

EARTH_RADIUS_M = 6_371_000.0


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _finite(a: np.ndarray) -> np.ndarray:
    """Copy with every non-finite value as NaN (a gap in a line)."""
    a = np.array(a, dtype=float)
    a[~np.isfinite(a)] = np.nan
    return a


def _minutes(t: np.ndarray) -> np.ndarray:
    return np.asarray(t, dtype=float) / 60.0


def save_png(fig, path: Path, dpi: int = 100) -> str:
    """Lay out, write and close ``fig``; returns the path."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return str(path)


def _ylim(ax, *arrays, lo: float | None = None, margin: float = 0.05) -> None:
    vals = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays]) \
        if arrays else np.array([])
    vals = vals[np.isfinite(vals)]
    if not len(vals):
        return
    a = float(np.min(vals)) if lo is None else lo
    b = float(np.percentile(vals, 99.5))
    if b <= a:
        b = a + 1.0
    ax.set_ylim(a - margin * (b - a) if lo is None else lo, b + margin * (b - a))


def invalid_spans(t: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) of each run of ``bad`` samples; a run lasts until the next good sample
    (or its own last sample at the end). ``t`` ascending."""
    spans, k, n = [], 0, len(t)
    while k < n:
        if not bad[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and bad[j + 1]:
            j += 1
        spans.append((float(t[k]), float(t[j + 1] if j + 1 < n else t[j])))
        k = j + 1
    return spans


def fig_soc(d: ReportData, out: Path) -> str:
    plt = pyplot()
    e = d.series[ENDURANCE]
    t, soc, sd, k = _minutes(e["t"]), 100 * _finite(e["soc"]), 100 * _finite(e["soc_std"]), e["k"]
    kk = float(np.nanmedian(k)) if np.isfinite(k).any() else 2.0
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.fill_between(t, soc - kk * sd, soc + kk * sd, color="C0", alpha=0.25,
                    label=f"±{kk:.3g}σ")
    ax.plot(t, soc, "C0-", lw=1, label="estimated SOC")
    if d.has(TRUTH):
        tr = d.series[TRUTH]
        ax.plot(_minutes(tr["t"]), 100 * _finite(tr["soc"]), "k-", lw=1.2,
                label="true SOC (sim)")
    if d.coulomb is not None:
        ax.plot(_minutes(d.coulomb["t"]), 100 * d.coulomb["soc"], "--", color="C3", lw=1,
                label=d.coulomb["label"])
    res = e["reserve_soc"][np.isfinite(e["reserve_soc"])]
    if len(res):
        ax.axhline(100 * res[-1], color="r", ls=":", lw=1, label=f"reserve {res[-1]:.0%}")
    for k, (a, b) in enumerate(invalid_spans(t, e["valid"] < 0.5)):
        ax.axvspan(a, b, color="0.5", alpha=0.15, lw=0,
                   label="estimate not valid" if k == 0 else None)
    ax.set_ylim(0, 102)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("SOC [%]")
    ax.set_title("State of charge with its uncertainty")
    ax.legend(loc="upper right", fontsize=8)
    return save_png(fig, out / "soc.png")


def _truth_reserve_s(d: ReportData) -> tuple[float | None, str]:
    if not d.has(TRUTH):
        return None, "no truth in the bag"
    e, tr = d.series[ENDURANCE], d.series[TRUTH]
    res = e["reserve_soc"][np.isfinite(e["reserve_soc"])]
    return truth_reserve_time_s(tr["t"], tr["soc"], float(res[-1]) if len(res) else 0.2)


def _flight_ylim(ax, t_min: np.ndarray, flying: np.ndarray, main: np.ndarray, *others) -> None:
    """y from 0 to the flight part's values (the predicted line's median x 3 at most: a
    take-off transient does not set the scale); the ground part shaded."""
    sel = [np.asarray(a, float)[flying] for a in (main, *others)]
    vals = np.concatenate(sel)
    vals = vals[np.isfinite(vals)]
    mid = main[flying][np.isfinite(main[flying])]
    if len(vals):
        top = float(np.percentile(vals, 99.5))
        if len(mid):
            top = min(top, 3.0 * float(np.median(mid))) if np.median(mid) > 0 else top
        ax.set_ylim(0.0, 1.05 * top if top > 0 else 1.0)
    if not flying.all():
        for k, (a, b) in enumerate(invalid_spans(t_min, ~flying)):
            ax.axvspan(a, b, color="0.6", alpha=0.12, lw=0,
                       label="on the ground (not in the axis scale)" if k == 0 else None)


def fig_endurance(d: ReportData, out: Path) -> str:
    plt = pyplot()
    e = d.series[ENDURANCE]
    t = _minutes(e["t"])
    end = e["endurance_s"]
    n_inf = int(np.sum(np.isinf(end)))
    fig, ax = plt.subplots(figsize=(10, 4.5))
    lo, hi = _finite(e["endurance_lower_s"]) / 60, _finite(e["endurance_upper_s"]) / 60
    ax.fill_between(t, lo, hi, color="C0", alpha=0.25, label="lower / upper bound")
    ax.plot(t, lo, "C0:", lw=0.7)      # visible alone where the upper bound is unbounded
    ax.plot(t, _finite(end) / 60, "C0-", lw=1, label="predicted endurance")
    t_res, how = _truth_reserve_s(d)
    ref = []
    if t_res is not None:
        actual = np.maximum(t_res - e["t"], 0) / 60
        ax.plot(t, actual, "k--", lw=1.3, label=f"actual remaining to reserve (truth, {how})"
                if how != "reached" else "actual remaining to reserve (truth)")
        ref = [actual]
    else:
        left = (e["t"][-1] - e["t"]) / 60
        ax.plot(t, left, ":", color="0.4", lw=1.2,
                label=f"time left in the recording (not to reserve: {how})")
    _flight_ylim(ax, t, flight_mask(d, e["t"]), _finite(end) / 60, lo, hi, *ref)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("remaining endurance [min]")
    ax.set_title("Endurance" + (f" ({n_inf} estimates unbounded: no load, not drawn)"
                                if n_inf else ""))
    ax.legend(loc="upper right", fontsize=8)
    return save_png(fig, out / "endurance.png")


def fig_range(d: ReportData, out: Path) -> str:
    e = d.series[ENDURANCE]
    known = speed_known(d)
    if not known.any():
        return f"n/a: {NO_SPEED}: a range would rest on a speed nobody measured"
    rng = [np.where(known, _finite(e[k]), np.nan) / 1000 for k in
           ("range_m", "range_lower_m", "range_upper_m")]
    if not np.isfinite(rng[0]).any():
        return "no finite range in the estimates"
    plt = pyplot()
    t = _minutes(e["t"])
    fig, ax = plt.subplots(figsize=(10, 4.5))
    ax.fill_between(t, rng[1], rng[2], color="C4", alpha=0.25, label="lower / upper bound")
    ax.plot(t, rng[0], "C4-", lw=1, label="predicted range (at the measured or planned speed)")
    _flight_ylim(ax, t, flight_mask(d, e["t"]), *rng)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("remaining range [km]")
    ax.set_title("Range" + ("" if known.all() else f" (n/a in {int((~known).sum())} "
                            "estimates without a speed: not drawn)"))
    ax.legend(loc="upper right", fontsize=8)
    return save_png(fig, out / "range.png")


def fig_voltage(d: ReportData, out: Path) -> str:
    plt = pyplot()
    have_state = d.has(ESTIMATOR_STATE)
    if not have_state and not d.has(BATTERY):
        return "no EstimatorState and no battery topic in the bag"
    fig, axes = plt.subplots(2 if have_state else 1, 1, figsize=(10, 6 if have_state else 4),
                             sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": [3, 1.2]} if have_state else None)
    ax = axes[0, 0]
    if d.has(PROPULSION):      # drawn first: the noisiest line, under the others
        p = d.series[PROPULSION]
        ax.plot(_minutes(p["t"]), _finite(p["voltage_v"]), "C2-", lw=0.5, alpha=0.6,
                label="propulsion model (ESC input)")
    if d.has(BATTERY):
        b = d.series[BATTERY]
        ax.plot(_minutes(b["t"]), _finite(b["voltage_v"]), ".", ms=1, color="0.45",
                label="measured (battery topic)")
    if have_state:
        s = d.series[ESTIMATOR_STATE]
        ax.plot(_minutes(s["t"]), _finite(s["predicted_v"]), "C1-", lw=0.8,
                label="EKF predicted")
        axes[1, 0].plot(_minutes(s["t"]), _finite(s["innovation_v"]), "C1-", lw=0.5)
        axes[1, 0].set_ylabel("innovation [V]")
    if d.has(TRUTH):
        tr = d.series[TRUTH]
        ax.plot(_minutes(tr["t"]), _finite(tr["voltage_v"]), "k-", lw=1, label="true (sim)")
    ax.set_ylabel("voltage [V]")
    ax.set_title("Battery voltage: measured vs predicted")
    ax.legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time [min]")
    return save_png(fig, out / "voltage.png")


def fig_power(d: ReportData, out: Path) -> str:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(10, 4.5))
    arrays = []
    if d.has(BATTERY):
        b = d.series[BATTERY]
        pw = _finite(b["power_w"])
        if np.isfinite(pw).any():
            ax.plot(_minutes(b["t"]), pw, ".", ms=1.5, color="k", alpha=0.35, zorder=3,
                    label="measured V × I")
            arrays.append(pw)
    if d.has(PROPULSION):
        p = d.series[PROPULSION]
        pw = np.where(p["valid"] > 0.5, _finite(p["power_w"]), np.nan)
        ax.plot(_minutes(p["t"]), pw, "C2-", lw=0.6, alpha=0.8, zorder=2,
                label="propulsion model (from the flight condition)")
        arrays.append(pw)
    e = d.series[ENDURANCE]
    pe = _finite(e["power_w"])
    ax.plot(_minutes(e["t"]), pe, "C0-", lw=1, label="used by the endurance prediction")
    arrays.append(pe)
    if not any(np.isfinite(a).any() for a in arrays):
        pyplot().close(fig)
        return "no finite battery power in the bag (current not measured, no model)"
    _ylim(ax, *arrays, lo=0.0)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("battery power [W]")
    ax.set_title("Battery power: measured vs model")
    ax.legend(loc="upper right", fontsize=8)
    return save_png(fig, out / "power.png")


def fig_efficiency(d: ReportData, out: Path) -> str:
    if not d.has(PROPULSION):
        return "no PropulsionState in the bag (battery-only: no flight condition)"
    plt = pyplot()
    p = d.series[PROPULSION]
    ok = p["valid"] > 0.5
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for key, name in (("propeller", "propeller"), ("motor", "motor"), ("esc", "ESC"),
                      ("overall", "overall")):
        ax.plot(_minutes(p["t"][ok]), _finite(p[key][ok]), lw=1, label=name)
    ax.set_ylim(0, 1)
    ax.set_xlabel("time [min]")
    ax.set_ylabel("efficiency [-]")
    ax.set_title("Component efficiencies (PropulsionState, valid points)")
    ax.legend(loc="lower right", fontsize=8)
    return save_png(fig, out / "efficiency.png")


def local_xy(lat: np.ndarray, lon: np.ndarray, lat0: float, lon0: float):
    """Equirectangular east/north metres from (lat0, lon0): fine over a flight's extent."""
    x = np.radians(lon - lon0) * math.cos(math.radians(lat0)) * EARTH_RADIUS_M
    y = np.radians(lat - lat0) * EARTH_RADIUS_M
    return x, y


def fig_track(d: ReportData, out: Path) -> str:
    if not d.has(NAVIGATION):
        return "no position in the bag (/uav_prop/navigation)"
    n = d.series[NAVIGATION]
    ok = np.isfinite(n["lat"]) & np.isfinite(n["lon"])
    if ok.sum() < 2:
        return "/uav_prop/navigation has no finite position"
    plt = pyplot()
    lat, lon, t = n["lat"][ok], n["lon"][ok], n["t"][ok]
    hl, ho = n["home_lat"][ok], n["home_lon"][ok]
    home = np.isfinite(hl) & np.isfinite(ho)
    lat0, lon0 = (hl[home][0], ho[home][0]) if home.any() else (lat[0], lon[0])
    x, y = local_xy(lat, lon, lat0, lon0)
    e = d.series[ENDURANCE]
    fin = np.isfinite(e["soc"])
    soc = 100 * np.interp(t, e["t"][fin], e["soc"][fin]) if fin.sum() >= 2 else \
        np.full(len(t), np.nan)
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(x, y, "-", color="0.7", lw=0.8)
    sc = ax.scatter(x, y, c=soc, s=6, cmap="viridis", vmin=0, vmax=100)
    fig.colorbar(sc, ax=ax, label="estimated SOC [%]")
    ax.plot(0, 0, "r^", ms=9, label="home" if home.any() else "start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_title("Flight track, coloured by estimated SOC")
    ax.legend(loc="upper right", fontsize=8)
    return save_png(fig, out / "track.png")


def fig_forecast(d: ReportData, out: Path) -> str:
    """Landing SOC and the point of no return along the flight, each where it is finite; the
    landing SOC against what happened (:func:`~.metrics.soc_at_landing`)."""
    if not d.has(FORECAST):
        return "no plan forecast in the bag (/uav_prop/plan_forecast)"
    f = d.series[FORECAST]
    t = _minutes(f["t"])
    rows = []
    land = [100 * _finite(f[k]) for k in ("landing_soc", "landing_soc_lower",
                                          "landing_soc_upper")]
    if np.isfinite(land[0]).any():
        rows.append(("landing SOC [%]", land, "C2", "predicted SOC at the end of the plan"))
    pnr = [_finite(f[k]) / 60 for k in ("pnr_s", "pnr_lower_s", "pnr_upper_s")]
    if np.isfinite(pnr[0]).any():
        rows.append(("[min]", pnr, "C3", "time to the point of no return"))
    if not rows:
        return "the plan forecast has neither a finite landing SOC nor a point of no return"
    plt = pyplot()
    fig, axes = plt.subplots(len(rows), 1, figsize=(10, 3.2 * len(rows)), sharex=True,
                             squeeze=False)
    for ax, (ylabel, (mid, lo, hi), colour, label) in zip(axes[:, 0], rows):
        ax.fill_between(t, lo, hi, color=colour, alpha=0.2, label="bounds")
        ax.plot(t, mid, "-", color=colour, lw=1, label=label)
        if colour == "C2" and (actual := soc_at_landing(d)) is not None:
            ax.axhline(100 * actual[0], color="k", ls="--", lw=1,
                       label=f"what happened: {100 * actual[0]:.1f} %, {actual[1]}")
        _ylim(ax, mid, lo, hi, lo=0.0)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper right", fontsize=8)
    axes[0, 0].set_title("Plan forecast (PlanForecast)")
    axes[-1, 0].set_xlabel("time [min]")
    return save_png(fig, out / "forecast.png")


FIGURES = (("SOC", fig_soc), ("Endurance", fig_endurance), ("Range", fig_range),
           ("Voltage", fig_voltage),
           ("Power", fig_power), ("Efficiencies", fig_efficiency), ("Flight track", fig_track),
           ("Plan forecast", fig_forecast))


def all_figures(d: ReportData, out: Path) -> list[tuple[str, str, bool]]:
    """[(title, png path or reason, made?)] for every figure, in report order."""
    rows = []
    for title, fn in FIGURES:
        res = fn(d, out)
        rows.append((title, res, res.endswith(".png")))
    return rows
