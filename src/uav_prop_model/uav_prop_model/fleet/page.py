"""The fleet page of the HTML report: one self-contained file (plots embedded as base64 PNG).

Sections: the packs (capacity and resistance now with sigma, trend per flight, the replace
verdict and why, under the stated rule), one figure per pack (each flight's learnt capacity
and resistance as what that flight's data said, +/- 1 sigma, with the trend line and its
2-sigma band, the nameplate and the 80 % line), the flights (status, pack, the headline
metrics) and the failed logs with their error.
"""
from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

import numpy as np

from ..estimation.pack_health import (REPLACE_CAPACITY_FRACTION, REPLACE_RULE, PackHealth,
                                      flight_series)

CSS = ("body{font-family:sans-serif;margin:1.5em;max-width:1100px}"
       "table{border-collapse:collapse;margin:0.5em 0 1.5em}"
       "td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:right}"
       "th{background:#eee}td.l{text-align:left}.bad{color:#b00;font-weight:bold}"
       ".ok{color:#070}.warn{color:#a60}")


def _f(v, spec: str = "{:.3f}") -> str:
    return "n/a" if v is None or (isinstance(v, float) and not math.isfinite(v)) \
        else spec.format(v)


def _trend_line(ax, h: PackHealth, which: str, scale: float = 1.0) -> None:
    tr = h.capacity if which == "capacity" else h.resistance
    if not math.isfinite(tr.slope_per_flight):
        return
    n = len(h.flights) - 1
    x = np.arange(0, n + 1)
    y = (tr.now + tr.slope_per_flight * (x - n)) * scale
    sig = np.sqrt(tr.now_sigma ** 2 + (tr.slope_sigma * (x - n)) ** 2) * scale
    ax.plot(x, y, "C3-", lw=1.2, label=f"trend {tr.slope_per_flight * scale:+.4f}/flight "
                                       f"({tr.direction})")
    ax.fill_between(x, y - 2 * sig, y + 2 * sig, color="C3", alpha=0.15, label="trend ±2σ")


def pack_figure(h: PackHealth) -> str:
    """PNG (base64) of one pack's capacity and resistance history."""
    from ..report.plots import pyplot
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    for a, which in zip(ax, ("capacity", "resistance")):
        xs, ys, ss, _ = flight_series(h.flights, which)
        a.errorbar(xs, ys, yerr=ss, fmt="C0o", ms=3, lw=0.8,
                   label="each flight's data (±1σ)")
        _trend_line(a, h, which)
        if which == "capacity":
            a.axhline(h.nameplate_ah, color="0.4", ls=":", label="nameplate")
            a.axhline(REPLACE_CAPACITY_FRACTION * h.nameplate_ah, color="C1", ls="--",
                      label=f"{REPLACE_CAPACITY_FRACTION:.0%} of nameplate")
            a.set_ylabel("usable capacity [Ah]")
        else:
            a.axhline(1.0, color="0.4", ls=":", label="configured pack")
            a.set_ylabel("resistance [x configured]")
        if ys:
            lo, hi = min(ys), max(ys)
            pad = 0.3 * (hi - lo) + 0.05 * abs(hi)
            a.set_ylim(lo - pad - (0.1 if which == "capacity" else 0.2),
                       hi + pad + (0.1 if which == "capacity" else 0.2))
        a.set_xlabel("flight number of this pack")
        a.legend(fontsize=7, loc="best")
    fig.suptitle(f"pack {h.pack_id}: {len(h.flights)} flights, {h.capacity.n} informative "
                 f"on capacity", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _packs_table(health: dict[str, PackHealth]) -> str:
    head = ("<tr><th>pack</th><th>flights</th><th>capacity now [Ah]</th><th>of nameplate</th>"
            "<th>trend [mAh/flight]</th><th>resistance now [x]</th><th>trend [x/flight]</th>"
            "<th>verdict</th></tr>")
    body = []
    for pid, h in health.items():
        c, r = h.capacity, h.resistance
        verdict = ("<span class='bad'>replace soon</span>: " + html.escape("; ".join(
            h.reasons))) if h.replace_soon else "<span class='ok'>ok</span>"
        if h.caveats:
            verdict += "<br><span class='warn'>" + html.escape("; ".join(h.caveats)) + "</span>"
        body.append(
            f"<tr><td class='l'>{html.escape(pid)}</td><td>{len(h.flights)}</td>"
            f"<td>{_f(c.now, '{:.3f}')} ± {_f(c.now_sigma, '{:.3f}')}</td>"
            f"<td>{_f(h.capacity_fraction, '{:.1%}')}</td>"
            f"<td>{_f(c.slope_per_flight * 1000, '{:+.1f}')} ± "
            f"{_f(c.slope_sigma * 1000, '{:.1f}')} ({c.direction})</td>"
            f"<td>{_f(r.now, '{:.2f}')} ± {_f(r.now_sigma, '{:.2f}')}</td>"
            f"<td>{_f(r.slope_per_flight, '{:+.4f}')} ± {_f(r.slope_sigma, '{:.4f}')} "
            f"({r.direction})</td><td class='l'>{verdict}</td></tr>")
    return "<table>" + head + "".join(body) + "</table>"


def _flights_table(rows: list[dict]) -> str:
    cols = [("flight", "flight", "{}"), ("status", "status", "{}"), ("pack", "pack_id", "{}"),
            ("valid airborne", "valid_frac_airborne", "{:.1%}"),
            ("SOC rmse vs coulomb", "soc_rmse_vs_coulomb", "{:.4f}"),
            ("within 2σ", "soc_2sigma_coverage", "{:.1%}"),
            ("capacity [Ah]", "pack_capacity_ah", "{:.3f}"),
            ("resistance [x]", "pack_resistance_scale", "{:.2f}"),
            ("wall [s]", "wall_s", "{:.1f}"), ("assumed pack", "pack", "{}"),
            ("assumed aircraft", "aircraft", "{}")]
    head = "<tr>" + "".join(f"<th>{c}</th>" for c, _, _ in cols) + "</tr>"
    body = "".join("<tr>" + "".join(
        f"<td class='l'>{html.escape(str(r.get(k) or ''))}</td>" if spec == "{}" else
        f"<td>{_f(r.get(k), spec)}</td>" for _, k, spec in cols) + "</tr>" for r in rows)
    return "<table>" + head + body + "</table>"


def write_page(rows: list[dict], health: dict[str, PackHealth], path: str | Path) -> Path:
    path = Path(path)
    ok = sum(r.get("status") == "ok" for r in rows)
    failed = [r for r in rows if r.get("status") != "ok"]
    unmapped = sum(r.get("status") == "ok" and not r.get("pack_id") for r in rows)
    parts = [f"<!doctype html><html><head><meta charset='utf-8'><title>uav_prop fleet</title>"
             f"<style>{CSS}</style></head><body><h1>Fleet: {len(rows)} flight logs</h1>",
             f"<p>{ok} run, {len(failed)} failed; {len(health)} packs; {unmapped} flights of "
             f"no known pack (no battery serial in the log, no match in the pack map).</p>",
             "<h2>Packs</h2>", f"<p>Rule: {html.escape(REPLACE_RULE)}. A flight's learnt "
             "capacity is what its own data said (the estimator's prior divided out); flights "
             "that said nothing are left out of the trend.</p>", _packs_table(health)]
    for pid, h in health.items():
        parts.append(f"<h3>{html.escape(pid)}</h3><img src='data:image/png;base64,"
                     f"{pack_figure(h)}'>")
    parts += ["<h2>Flights</h2>", _flights_table(rows)]
    if failed:
        parts += ["<h2>Failed logs</h2><table><tr><th>log</th><th>error</th></tr>"] + [
            f"<tr><td class='l'>{html.escape(r.get('log', ''))}</td><td class='l'>"
            f"{html.escape(r.get('error', ''))}</td></tr>" for r in failed] + ["</table>"]
    parts.append("</body></html>")
    tmp = path.with_suffix(".html.tmp")
    tmp.write_text("\n".join(parts))
    tmp.replace(path)
    return path
