"""Flight report from a bag of the pipeline's outputs (offline run or a live record).

:func:`load_series` pulls the plotted series out of a bag (any bag with the suite's topics:
``bag_offline`` output or a ``bag_record`` of the live graph); :func:`write_report` writes
the demo's figures (:func:`.demo.plots`: soc.png, endurance.png, voltage.png,
efficiency.png; the truth curves need ``/sim/battery_truth``) and ``summary.json`` (counts,
the demo's SOC/endurance metrics, SOC error statistics against the truth).

``python -m uav_prop_model.report.bag_report BAG --out DIR``

The figures and row layouts are the demo's (reused); the metrics follow the demo's
definitions, except that a truth that never reaches the reserve is not extended (no
simulator state in a bag). No physics here: only messages read back and plotted.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from ..ros import topics as T
from ..bags.io import NS_PER_S, BagError, BagReader, cli_main, deserialize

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


class BagRows:
    """The demo's :class:`~.demo.Recorder` rows, filled from a bag instead of live topics.

    The row layouts and the ``on_*`` handlers are the demo's own (reused, not copied), so
    :func:`~.demo.plots` draws the same figures for a bag as for a live demo run. Times are
    header stamps relative to the bag's first message (mission time for our bags).
    """

    def __init__(self, t0_s: float):
        from ..cli.demo import Series
        self._t0 = float(t0_s)
        self.counts: dict[str, int] = {}
        self.truth, self.meas, self.end = Series(4), Series(3), Series(11)
        self.est, self.prop, self.bat_est = Series(4), Series(8), Series(2)
        from ..cli.demo_forecast import COLS
        self.fc = Series(COLS)   # the demo's plan-forecast rows (not read from bags: none drawn)

    def _t(self, msg) -> float:
        return _stamp_s(msg) - self._t0


def _bind_demo_handlers() -> None:
    from ..cli.demo import Recorder
    for name in ("on_truth", "on_meas", "on_end", "on_est", "on_prop", "on_bat_est"):
        setattr(BagRows, name, getattr(Recorder, name))


def rows_from_bag(bag: str | Path) -> BagRows:
    """Read the suite's topics of ``bag`` into :class:`BagRows` (demo layouts)."""
    _bind_demo_handlers()
    handlers = {TRUTH: "on_truth", BATTERY: "on_meas", ENDURANCE: "on_end",
                ESTIMATOR_STATE: "on_est", PROPULSION: "on_prop",
                "/" + T.BATTERY_ESTIMATE: "on_bat_est"}
    with BagReader(bag) as r:
        r.require({ENDURANCE: "uav_prop_msgs/msg/EnduranceEstimate"})
        rows = BagRows(r.info.start_ns / NS_PER_S)
        want = [t for t in handlers if t in r.info.topics]
        for m in r.messages(want):
            rows.counts[m.topic] = rows.counts.get(m.topic, 0) + 1
            getattr(rows, handlers[m.topic])(deserialize(m.data, m.msgtype))
    return rows


def _reserve_time(truth: np.ndarray, reserve: float) -> tuple[float | None, str]:
    """First time the truth SOC reaches ``reserve`` (None: not within the bag)."""
    if not len(truth):
        return None, "no truth in bag"
    below = np.nonzero(truth[:, 1] <= reserve)[0]
    if not below.size:
        return None, "not reached within the bag"
    k = int(below[0])
    if k == 0:
        return float(truth[0, 0]), "reached"
    t, soc = truth[:, 0], truth[:, 1]
    f = (soc[k - 1] - reserve) / (soc[k - 1] - soc[k])
    return float(t[k - 1] + f * (t[k] - t[k - 1])), "reached"


def bag_metrics(rows: BagRows) -> dict:
    """The demo's accuracy metrics (same definitions) computed from bag rows."""
    truth, end = rows.truth.numpy(), rows.end.numpy()
    out: dict = {"messages_by_topic": dict(sorted(rows.counts.items()))}
    out["final_soc_true"] = float(truth[-1, 1]) if len(truth) else None
    out["final_soc_est"] = float(end[-1, 1]) if len(end) else None
    out["reserve_soc"] = float(end[-1, 9]) if len(end) else 0.2
    if len(truth) and len(end):
        soc_true_at = np.interp(end[:, 0], truth[:, 0], truth[:, 1])
        m = (end[:, 0] >= 120.0) & np.isfinite(end[:, 1])
        err = end[m, 1] - soc_true_at[m]
        out["soc_rmse_after_120s"] = float(np.sqrt(np.mean(err ** 2))) if m.any() else None
        out["soc_max_abs_err_after_120s"] = float(np.max(np.abs(err))) if m.any() else None
        t_res, how = _reserve_time(truth, out["reserve_soc"])
        out["t_reserve_true_s"], out["t_reserve_rule"] = t_res, how
        if t_res is not None:
            actual = t_res - end[:, 0]
            sel = (end[:, 0] >= 300.0) & (actual > 0) & np.isfinite(end[:, 3])
            if sel.any():
                frac = np.abs(end[sel, 3] - actual[sel]) / actual[sel]
                out["endurance_err_median_frac"] = float(np.median(frac))
    return out


def write_report(bag: str | Path, out_dir: str | Path) -> dict:
    """The demo's figures (soc/endurance/voltage/efficiency.png) + ``summary.json`` for a bag.

    Returns the summary (with ``soc_error``: estimate - truth statistics, see
    :func:`soc_error`, and ``figures``).
    """
    from ..cli.demo import plots

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = rows_from_bag(bag)
    summary = {"bag": str(bag), **bag_metrics(rows)}
    end, truth = rows.end.numpy(), rows.truth.numpy()
    summary["soc_error"] = soc_error({"est_t_s": end[:, 0], "soc": end[:, 1],
                                      "truth_t_s": truth[:, 0] if len(truth) else truth,
                                      "truth_soc": truth[:, 1] if len(truth) else truth})
    # the demo's plots read optional keys with .get(key, default): leave unknown ones out
    known = {k: v for k, v in summary.items() if v is not None}
    summary["figures"] = plots(rows, known, out_dir) if len(end) else []
    summary["summary"] = str(out_dir / "summary.json")
    summary["png"] = summary["figures"][0] if summary["figures"] else ""
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="python -m uav_prop_model.report.bag_report",
                                 description="Flight report (PNG + summary.json) from a bag.")
    ap.add_argument("bag")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    s = write_report(a.bag, a.out)
    print(json.dumps({k: s.get(k) for k in ("figures", "soc_rmse_after_120s", "soc_error")},
                     indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
