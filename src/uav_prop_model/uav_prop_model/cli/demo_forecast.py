"""The demo's view of the plan forecast (issue 13): the progress-line text, the metrics and
the figure ``forecast.png`` -- predicted vs actual landing SOC and point of no return.

Actual landing SOC: the true pack's SOC (battery_sim) at the end of the mission.
Actual point of no return: on a 5 s grid of the flown mission, the true pack (battery_sim's
circuit) rested at the true SOC of that moment flies home from the mission's position at
the return airspeed the forecast chose then (way_home.return_cost, level at that altitude,
the mission's wind); the first moment it would arrive below the reserve is the actual PNR
(absolute mission time). Predicted: t + point_of_no_return_s of every PlanForecast.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

NAN = math.nan
# t, valid, landing_soc, lower, upper, pnr_s, pnr_lower_s, pnr_upper_s, return_airspeed,
# time_to_reserve_s, home_distance_m
COLS = 11


def row(m) -> tuple:
    """One recorded PlanForecast (Recorder series of COLS floats)."""
    from ..ros import conversions as cv
    return (cv.stamp_to_s(m.header.stamp), float(m.valid), m.landing_soc, m.landing_soc_lower,
            m.landing_soc_upper, m.point_of_no_return_s, m.point_of_no_return_lower_s,
            m.point_of_no_return_upper_s, m.return_airspeed_mps, m.time_to_reserve_s,
            m.home_distance_m)


def progress_text(last: tuple | None) -> str:
    if last is None or not last[1]:
        return " | plan: --"
    land, pnr = last[2], last[5]
    txt = f" | landing SOC {land:.3f}" if math.isfinite(land) else " | landing SOC  n/a"
    if math.isfinite(pnr):
        txt += f" | PNR {pnr / 60:5.1f} min"
    return txt


def actual_pnr_s(fc: np.ndarray, truth: np.ndarray, mission, circuit, reserve: float,
                 step_s: float = 5.0) -> float:
    """The actual point of no return [mission time, s] (module docstring); NaN if none."""
    from ..forecast.power_model import PowerModel
    from ..forecast.way_home import return_cost
    from ..propulsion.powertrain import Powertrain

    if not any(math.isfinite(s.track_rad) for s in mission.segments) or not len(truth):
        return NAN
    pm = PowerModel(Powertrain.from_config())
    ok = (fc[:, 1] > 0.5) & np.isfinite(fc[:, 8]) if len(fc) else np.zeros(0, bool)
    q_res = float(circuit.initial_state(reserve)[0])
    wind = (mission.wind_north_mps, mission.wind_east_mps)
    t_end = min(float(truth[-1, 0]), mission.duration_s)
    for t in np.arange(0.0, t_end, step_s):
        soc = float(np.interp(t, truth[:, 0], truth[:, 1]))
        va = float(np.interp(t, fc[ok, 0], fc[ok, 8])) if ok.any() else 14.0
        n, e = mission.position_m(t)
        x = tuple(circuit.initial_state(min(max(soc, 0.0), 1.0)))
        rc = return_cost(circuit, x, pm, n, e, mission.sample(t).altitude_m, va, wind)
        if x[0] - rc.charge_c - q_res <= 0.0:
            return float(t)
    return NAN


def metrics(fc: np.ndarray, truth: np.ndarray, graph, reserve: float) -> dict:
    out: dict = {"plan_forecasts": int(len(fc))}
    if not len(fc) or not len(truth):
        return out
    mission = graph.mission_player.proc.mission
    t_end = mission.duration_s
    if truth[-1, 0] >= t_end - 1.0:
        land_true = float(np.interp(t_end, truth[:, 0], truth[:, 1]))
        out["landing_soc_true"] = land_true
        sel = (fc[:, 0] >= 300.0) & (fc[:, 1] > 0.5) & np.isfinite(fc[:, 2])
        if sel.any():
            err = np.abs(fc[sel, 2] - land_true)
            out["landing_soc_err_median"] = float(np.median(err))
            out["landing_soc_err_max"] = float(np.max(err))
            out["landing_soc_bounds_cover_frac"] = float(np.mean(
                (fc[sel, 3] <= land_true) & (land_true <= fc[sel, 4])))
    pnr = actual_pnr_s(fc, truth, mission, graph.battery_sim.proc.circuit, reserve)
    out["pnr_true_s"] = None if math.isnan(pnr) else pnr
    if math.isfinite(pnr):
        sel = (fc[:, 0] >= 300.0) & (fc[:, 1] > 0.5) & np.isfinite(fc[:, 5]) & \
            (pnr - fc[:, 0] >= 60.0)
        if sel.any():
            rel = np.abs(fc[sel, 0] + fc[sel, 5] - pnr) / (pnr - fc[sel, 0])
            out["pnr_err_median_frac"] = float(np.median(rel))
            out["pnr_err_p90_frac"] = float(np.percentile(rel, 90))
    return out


def plot(fc: np.ndarray, summary: dict, out: Path, dpi: int) -> list[str]:
    if not len(fc):
        return []
    from ..report.plots import pyplot, save_png
    plt = pyplot()
    ok = fc[:, 1] > 0.5
    t = fc[ok, 0] / 60
    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    ax[0].plot(t, fc[ok, 2], "C0-", lw=1, label="predicted landing SOC (plan)")
    ax[0].fill_between(t, fc[ok, 3], fc[ok, 4], color="C0", alpha=0.25,
                       label="bounds (90 % nominal)")
    land = summary.get("landing_soc_true")
    if land is not None:
        ax[0].axhline(land, color="k", ls="--", lw=1.5, label=f"actual landing SOC {land:.3f}")
    ax[0].axhline(summary.get("reserve_soc", 0.2), color="r", ls=":", lw=1, label="reserve")
    ax[0].set_ylabel("SOC at the plan end [-]")
    med = summary.get("landing_soc_err_median")
    ax[0].set_title("Plan forecast: landing SOC" + (
        f" (median |error| from 5 min {100 * med:.2f} points)" if med is not None else ""))
    ax[0].legend(loc="upper right")
    ahead = fc[ok, 5] > 0.0            # 0: already past it (turn home now)
    pnr = np.where(ahead, fc[ok, 0] + fc[ok, 5], np.nan)
    ax[1].plot(t, pnr / 60, "C1-", lw=1, label="predicted PNR (t + time left)")
    ax[1].fill_between(t, np.where(ahead, fc[ok, 0] + fc[ok, 6], np.nan) / 60,
                       np.where(ahead, fc[ok, 0] + fc[ok, 7], np.nan) / 60,
                       color="C1", alpha=0.25, label="bounds")
    true = summary.get("pnr_true_s")
    if true is not None:
        ax[1].axhline(true / 60, color="k", ls="--", lw=1.5,
                      label=f"actual PNR {true / 60:.1f} min (true pack flies home)")
    ax[1].set_ylabel("point of no return [mission min]")
    ax[1].set_xlabel("mission time [min]")
    e = summary.get("pnr_err_median_frac")
    ax[1].set_title("Point of no return" + (f" (median |error| {100 * e:.1f} %)"
                                            if e is not None else ""))
    ax[1].legend(loc="upper right")
    return [save_png(fig, out / "forecast.png", dpi)]
