"""Flight report from a bag of the pipeline's outputs (offline run or a live record).

:func:`load_series` pulls the plotted series out of a bag (any bag with the suite's topics:
``bag_offline`` output or a ``bag_record`` of the live graph); :func:`write_report` writes
``flight_report.png`` (SOC estimate +/- k sigma vs the simulator truth if the bag has
``/sim/battery_truth``; measured vs predicted terminal voltage; battery current and power;
remaining endurance with bounds) and ``summary.json`` (counts, final estimate, SOC error
statistics against the truth).

``python -m uav_prop_model.ros.bag_report BAG --out DIR``

(The demo's own report functions were not available when this was written; this is the bag
side's reusable report. No physics here: only messages read back and plotted.)
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from . import topics as T
from .bag_io import NS_PER_S, BagError, BagReader, cli_main, deserialize

ENDURANCE = "/" + T.ENDURANCE
ESTIMATOR_STATE = "/" + T.ESTIMATOR_STATE
PROPULSION = "/" + T.PROPULSION_STATE
BATTERY = "/" + T.BATTERY
TRUTH = "/" + T.BATTERY_TRUTH


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def load_series(bag: str | Path, propulsion_every: int = 10) -> dict[str, np.ndarray]:
    """Arrays (SI, names with units) of the report's series; time is header stamp [s]."""
    cols: dict[str, list] = {k: [] for k in (
        "est_t_s", "soc", "soc_std", "endurance_s", "endurance_lower_s", "endurance_upper_s",
        "est_valid", "power_draw_w", "state_t_s", "measured_voltage_v", "predicted_voltage_v",
        "current_a", "truth_t_s", "truth_soc", "prop_t_s", "prop_power_w")}
    with BagReader(bag) as r:
        r.require({ENDURANCE: "uav_prop_msgs/msg/EnduranceEstimate"})
        want = [t for t in (ENDURANCE, ESTIMATOR_STATE, PROPULSION, TRUTH)
                if t in r.info.topics]
        k_prop = 0
        for m in r.messages(want):
            if m.topic == PROPULSION:
                k_prop += 1
                if (k_prop - 1) % propulsion_every:
                    continue
            msg = deserialize(m.data, m.msgtype)
            if m.topic == ENDURANCE:
                cols["est_t_s"].append(_stamp_s(msg))
                cols["soc"].append(msg.soc)
                cols["soc_std"].append(msg.soc_std)
                cols["endurance_s"].append(msg.endurance_s)
                cols["endurance_lower_s"].append(msg.endurance_lower_s)
                cols["endurance_upper_s"].append(msg.endurance_upper_s)
                cols["est_valid"].append(float(msg.valid))
                cols["power_draw_w"].append(msg.power_draw_w)
            elif m.topic == ESTIMATOR_STATE:
                cols["state_t_s"].append(_stamp_s(msg))
                cols["measured_voltage_v"].append(msg.measured_voltage_v)
                cols["predicted_voltage_v"].append(msg.predicted_voltage_v)
                cols["current_a"].append(msg.discharge_current_a)
            elif m.topic == TRUTH:
                cols["truth_t_s"].append(_stamp_s(msg))
                cols["truth_soc"].append(msg.percentage)
            elif m.topic == PROPULSION:
                cols["prop_t_s"].append(_stamp_s(msg))
                cols["prop_power_w"].append(msg.predicted_battery_power_w)
        counts = {t: i.count for t, i in r.info.topics.items()}
    out = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    out["_counts"] = counts
    return out


def soc_error(series: dict) -> dict | None:
    """Estimated minus true SOC at the estimate times (truth interpolated); None w/o truth."""
    tt, ts = series["truth_t_s"], series["truth_soc"]
    te, se = series["est_t_s"], series["soc"]
    ok = np.isfinite(se)
    if len(tt) < 2 or not ok.any():
        return None
    inside = ok & (te >= tt[0]) & (te <= tt[-1])
    e = se[inside] - np.interp(te[inside], tt, ts)
    if not len(e):
        return None
    after = te[inside] >= te[inside][0] + 60.0
    return {"max_abs": float(np.max(np.abs(e))), "rms": float(np.sqrt(np.mean(e ** 2))),
            "mean": float(np.mean(e)),
            "max_abs_after_60s": float(np.max(np.abs(e[after]))) if after.any() else math.nan,
            "final": float(e[-1]), "n": int(len(e))}


def write_report(bag: str | Path, out_dir: str | Path, title: str | None = None) -> dict:
    """``flight_report.png`` + ``summary.json`` in ``out_dir``; returns the summary dict."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = load_series(bag)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = min([a[0] for a in (s["est_t_s"], s["truth_t_s"], s["state_t_s"]) if len(a)])
    rel = {k: s[k] - t0 for k in ("est_t_s", "state_t_s", "truth_t_s", "prop_t_s")}
    err = soc_error(s)
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=True)
    m = lambda v: v / 60.0  # noqa: E731  minutes
    k = 2.0
    ax[0].plot(m(rel["est_t_s"]), 100 * s["soc"], label="estimate")
    ax[0].fill_between(m(rel["est_t_s"]), 100 * (s["soc"] - k * s["soc_std"]),
                       100 * (s["soc"] + k * s["soc_std"]), alpha=0.25, label=f"±{k:g}σ")
    if len(s["truth_t_s"]):
        ax[0].plot(m(rel["truth_t_s"]), 100 * s["truth_soc"], "k--", lw=1, label="truth (sim)")
    ax[0].set_ylabel("SOC [%]")
    ax[0].set_ylim(-5.0, 110.0)            # the initial sigma (0.35) would swamp the scale
    ax[0].legend(loc="upper right")
    if len(s["state_t_s"]):
        ax[1].plot(m(rel["state_t_s"]), s["measured_voltage_v"], lw=0.6, label="measured")
        ax[1].plot(m(rel["state_t_s"]), s["predicted_voltage_v"], lw=0.8, label="EKF predicted")
        ax[1].legend(loc="upper right")
        ax[2].plot(m(rel["state_t_s"]), s["current_a"], lw=0.6, label="current used [A]")
    ax[1].set_ylabel("terminal voltage [V]")
    ax2 = ax[2].twinx()
    if len(s["prop_t_s"]):
        ax2.plot(m(rel["prop_t_s"]), s["prop_power_w"], "C1", lw=0.8, label="model power [W]")
    ax[2].set_ylabel("discharge current [A]")
    ax2.set_ylabel("predicted battery power [W]")
    ax[3].plot(m(rel["est_t_s"]), m(s["endurance_s"]), label="endurance")
    ax[3].fill_between(m(rel["est_t_s"]), m(s["endurance_lower_s"]), m(s["endurance_upper_s"]),
                       alpha=0.25, label="bounds")
    fin = s["endurance_upper_s"][np.isfinite(s["endurance_upper_s"])]
    if len(fin):   # the first samples (no load yet) predict hours: scale to the flight
        ax[3].set_ylim(0.0, 1.2 * m(float(np.percentile(fin, 95))))
    ax[3].set_ylabel("remaining endurance [min]")
    ax[3].set_xlabel("time [min]")
    ax[3].legend(loc="upper right")
    for a in ax:
        a.grid(alpha=0.3)
    name = title or Path(bag).name
    if err:
        name += f" — SOC error vs truth: max {100 * err['max_abs']:.2f} pt, rms " \
                f"{100 * err['rms']:.2f} pt"
    fig.suptitle(name)
    fig.tight_layout()
    png = out_dir / "flight_report.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    valid = s["est_valid"] > 0.5
    last = int(np.nonzero(valid)[0][-1]) if valid.any() else -1
    summary = {
        "bag": str(bag), "png": str(png), "summary": str(out_dir / "summary.json"),
        "counts": s["_counts"],
        "duration_s": float(rel["est_t_s"][-1]) if len(rel["est_t_s"]) else 0.0,
        "final": ({"soc": float(s["soc"][last]), "soc_std": float(s["soc_std"][last]),
                   "endurance_s": float(s["endurance_s"][last])} if last >= 0 else None),
        "soc_error": err,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=True))
    return summary


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.ros.bag_report",
                                 description="Flight report (PNG + summary.json) from a bag.")
    ap.add_argument("bag")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    s = write_report(a.bag, a.out)
    print(json.dumps({k: s[k] for k in ("png", "final", "soc_error")}, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
