"""The demo's figures (``make demo``): soc.png, endurance.png, voltage.png, efficiency.png and
the plan forecast's forecast.png (:func:`.demo_forecast.plot`), drawn from the demo
recorder's rows (:class:`~.demo.Recorder`: sim time first, then the columns its ``on_*``
handlers append) and the run's summary (the metrics in the titles, :func:`.demo.metrics`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..report.plots import pyplot, save_png
from . import demo_forecast

DPI = 110                       # the demo's figures (the report's: 100)


def plots(rec, summary: dict, out: Path) -> list[str]:
    """The demo's figures of a :class:`~.demo.Recorder`'s rows and its summary (module
    docstring); returns the PNG paths."""
    plt = pyplot()
    truth, end, est = rec.truth.numpy(), rec.end.numpy(), rec.est.numpy()
    prop, meas = rec.prop.numpy(), rec.meas.numpy()
    files = []
    k = float(end[0, 10]) if len(end) else 2.0

    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True,
                           gridspec_kw={"height_ratios": [3, 1.3]})
    tm = end[:, 0] / 60
    ax[0].plot(truth[:, 0] / 60, truth[:, 1], "k-", lw=1.5, label="true SOC (battery_sim)")
    ax[0].plot(tm, end[:, 1], "C0-", lw=1, label="estimated SOC (EKF)")
    ax[0].fill_between(tm, end[:, 1] - k * end[:, 2], end[:, 1] + k * end[:, 2], color="C0",
                       alpha=0.25, label=f"±{k:g}σ")
    ax[0].axhline(summary.get("reserve_soc", 0.2), color="r", ls=":", lw=1, label="reserve")
    ax[0].set_ylabel("SOC [-]")
    ax[0].legend(loc="upper right")
    ax[0].set_title(f"SOC, true vs estimated (RMSE after 120 s: "
                    f"{_num(summary.get('soc_rmse_after_120s')):.4f})")
    if len(truth) and len(end):
        err = end[:, 1] - np.interp(end[:, 0], truth[:, 0], truth[:, 1])
        ax[1].plot(tm, err, "C0-", lw=1, label="estimate − truth")
        ax[1].fill_between(tm, -k * end[:, 2], k * end[:, 2], color="C0", alpha=0.25,
                           label=f"±{k:g}σ")
        ax[1].set_ylim(-0.05, 0.05)
        ax[1].legend(loc="lower right")
    ax[1].set_ylabel("SOC error [-]")
    ax[1].set_xlabel("mission time [min]")
    files.append(save_png(fig, out / "soc.png", DPI))

    fig, ax = plt.subplots(figsize=(10, 5))
    t_res = summary.get("t_reserve_true_s")
    ax.plot(tm, end[:, 3] / 60, "C0-", lw=1,
            label="predicted (plan / learnt load / present power)")
    ax.fill_between(tm, end[:, 4] / 60, end[:, 5] / 60, color="C0", alpha=0.25,
                    label="lower/upper bound")
    if t_res is not None:
        ax.plot(tm, np.maximum(t_res - end[:, 0], 0) / 60, "k--", lw=1.5,
                label=f"actual remaining to reserve ({summary.get('t_reserve_rule')})")
    finite = end[np.isfinite(end[:, 3]), 3] if len(end) else end   # +inf: no load
    ax.set_ylim(0, max(60.0, float(finite.max()) / 60 * 1.05) if len(finite) else 60.0)
    ax.set_xlabel("mission time [min]")
    ax.set_ylabel("remaining endurance [min]")
    ax.set_title(f"Endurance: median |error| from 5 min "
                 f"{100 * _num(summary.get('endurance_err_median_frac')):.1f} %")
    ax.legend(loc="upper right")
    files.append(save_png(fig, out / "endurance.png", DPI))

    fig, ax = plt.subplots(2, 1, figsize=(10, 7), sharex=True,
                           gridspec_kw={"height_ratios": [3, 1.3]})
    ax[0].plot(meas[:, 0] / 60, meas[:, 1], ".", ms=1, color="0.6", label="measured (noisy)")
    ax[0].plot(truth[:, 0] / 60, truth[:, 2], "k-", lw=1, label="true terminal voltage")
    ax[0].plot(est[:, 0] / 60, est[:, 2], "C1-", lw=0.8, label="EKF predicted (prior)")
    ax[0].plot(prop[:, 0] / 60, prop[:, 5], "C2-", lw=0.8, label="propulsion model ESC input")
    ax[0].set_ylabel("voltage [V]")
    ax[0].legend(loc="upper right")
    ax[0].set_title("Battery voltage: measured vs predicted")
    ax[1].plot(est[:, 0] / 60, est[:, 3], "C1-", lw=0.5)
    ax[1].set_ylabel("innovation [V]")
    ax[1].set_xlabel("mission time [min]")
    files.append(save_png(fig, out / "voltage.png", DPI))

    fig, ax = plt.subplots(figsize=(10, 5))
    ok = prop[:, 7] > 0.5
    for col, name in ((1, "propeller"), (2, "motor"), (3, "ESC"), (4, "overall")):
        ax.plot(prop[ok, 0] / 60, prop[ok, col], lw=1, label=name)
    ax.set_ylim(0, 1)
    ax.set_xlabel("mission time [min]")
    ax.set_ylabel("efficiency [-]")
    ax.set_title("Component efficiencies (PropulsionState)")
    ax.legend(loc="lower right")
    files.append(save_png(fig, out / "efficiency.png", DPI))
    files += demo_forecast.plot(rec.fc.numpy(), summary, out, DPI)
    return files


def _num(v) -> float:
    """A summary figure for a title: None (not computed, e.g. a short run) -> NaN."""
    return math.nan if v is None else float(v)
