"""``uav_prop report BAG``: the flight report of any bag the suite reads, as one HTML file.

    uav_prop report out/demo/bag                 # -> out/demo/bag_report/report.html
    uav_prop report bags/docile --out /tmp/r     # inputs only: the estimator runs first

Writes into ``--out`` (default ``BAG_report/``): ``report.html`` (self-contained: the PNGs are
embedded as base64, no network, opens anywhere), the PNGs beside it, and ``report.json``
(the summary figures). A bag with the estimator's outputs (a demo, ``uav_prop record``, an
offline run) is reported as it is; a bag with only the inputs (an imported log, ``bags/``)
first goes through the offline pipeline (``uav_prop offline``, into ``OUT/estimated``).
Figures the bag cannot give (no PropulsionState in a battery-only bag, no position, no plan
forecast, no speed for a range) are listed with the reason instead of drawn. ``BAG`` may also
be a file inside the bag (its ``metadata.yaml``): the report is of that bag directory. The
summary says the estimates' valid share and the main reasons of the others; the events table
has one row per kind of event (repeats collapsed, with their count, first and last time: all
of them in report.json). The figures' definitions (SOC errors, endurance errors, the coulomb
count, the flight part): :mod:`.metrics`, shared with the demo and ``uav_prop offline``;
SOC in %, its errors in percentage points (pt). ``uav_prop offline`` writes this same report.

``-p NAME:=VALUE`` (repeatable; ``aircraft:=NAME`` or ``--aircraft NAME`` for ``-p
aircraft:=NAME``) sets the estimator's parameters as for ``uav_prop offline``: the bag is
then estimated again with them (its own estimates, if any, replaced in ``OUT/estimated``).
The summary says what the estimates assumed -- the aircraft and the pack, each value's
source -- from the bag's metadata (an offline run records it) or the estimator's
``assumptions`` diagnostic (a live recording), with the warnings of a real log run on the
built-in aircraft or pack or on an aircraft the autopilot contradicts.
"""
from __future__ import annotations

import argparse
import base64
import html
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..assumptions import PREFIX, Assumptions
from ..bags.command_line import cli_main
from ..bags.io import BagError, bag_info
from ..ros import param_overrides

if TYPE_CHECKING:          # numpy and matplotlib: imported by the functions that need them,
    from .data import ReportData      # so that `uav_prop report --help` answers at once

MAX_EVENTS = 300
LEVEL_CSS = {"OK": "ok", "WARN": "warn", "DEGRADED": "warn", "INITIALIZING": "info",
             "ERROR": "err", "INVALID": "err", "STALE": "stale"}


def ensure_estimates(bag: Path, out_dir: Path, log=print, overrides: dict | None = None
                     ) -> Path:
    """``bag`` itself if it has the estimates (and no ``overrides``: {node: {name: value}}
    of ``-p``), else the offline run's output bag."""
    from .data import BATTERY, ENDURANCE
    info = bag_info(bag)
    over = overrides or {}
    if ENDURANCE in info.topics and not over:
        return bag
    remaps = {}
    if BATTERY not in info.topics and "/mavros/battery" in info.topics:
        remaps["/mavros/battery"] = BATTERY
    if BATTERY not in info.topics and not remaps:
        raise BagError(f"bag '{bag}' has neither the estimates ({ENDURANCE}) nor a battery "
                       f"topic ({BATTERY}, /mavros/battery) to compute them from (topics: "
                       f"{', '.join(info.topics) or 'none'})")
    from ..bags.offline import run_offline
    est = out_dir / "estimated"
    why = (f"estimating it again with {param_overrides.describe(over)}" if
           ENDURANCE in info.topics else f"no {ENDURANCE} in it: running the estimator over "
           "it first")
    log(f"{bag}: {why} (uav_prop offline"
        f"{' --remap /mavros/battery:=/battery' if remaps else ''}) -> {est}")
    run_offline(bag, est, remaps=remaps, overwrite=True,
                propulsion_params=over.get("propulsion_node"),
                estimator_params=over.get("estimator_node"))
    return est


def run_assumptions(d: ReportData) -> Assumptions | None:
    """What the bag's estimates assumed: its metadata (an offline run), else the estimator's
    last ``assumptions`` diagnostic in it (a live recording); None: not recorded."""
    a = Assumptions.from_values(d.custom_data, PREFIX)
    if a is None:
        a = Assumptions.from_values(d.assumptions)
        if a is not None:
            a.add_log(d.custom_data, d.types)
    return a


def _fmt(v, spec: str = "{:.3f}", scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return spec.format(v * scale)


def _clock(t_s: float) -> str:
    if not math.isfinite(t_s):
        return "?"
    m, s = divmod(max(t_s, 0.0), 60)
    return f"{int(m)}:{s:04.1f}"


CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:24px auto;max-width:1080px;
color:#222;padding:0 16px}h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.15em;margin-top:1.6em;
border-bottom:1px solid #ddd;padding-bottom:.2em}table{border-collapse:collapse;font-size:.9em}
td,th{border:1px solid #ddd;padding:3px 8px;text-align:left}th{background:#f4f4f4}
td.num{text-align:right;font-variant-numeric:tabular-nums}img{max-width:100%;border:1px solid #eee}
.ok{color:#1a7f37}.warn{color:#9a6700;font-weight:600}.err{color:#cf222e;font-weight:700}
.stale{color:#8250df;font-weight:600}.info{color:#0969da}.muted{color:#777}
.grid{display:grid;grid-template-columns:1fr 1fr;gap:16px}"""


def _summary_rows(d: ReportData, s: dict) -> list[tuple[str, str]]:
    from .metrics import truth_rows
    esc = html.escape
    rows = [("bag", esc(d.bag)), ("duration", f"{d.duration_s / 60:.1f} min"),
            ("estimates", f"{s['estimates']} ({_fmt(s['valid_fraction'], '{:.1%}')} valid; after "
                          f"the start-up: {_fmt(s.get('valid_fraction_after_startup'), '{:.1%}')})"),
            ("status", ", ".join(f"{k} {v}" for k, v in s["status_counts"].items()))]
    n = max(s["estimates"], 1)
    rows += [(f"not valid ({r['count'] / n:.1%})", esc(r["text"]))
             for r in s.get("invalid_reasons", [])[:3]]
    rows += [("SOC first → final", f"{_fmt(s.get('first_soc'), '{:.1%}')} → "
                                   f"{_fmt(s.get('final_soc'), '{:.1%}')} ± "
                                   f"{_fmt(s.get('final_soc_std'), '{:.1%}')}"),
             ("final endurance / range", f"{_fmt(s.get('final_endurance_s'), '{:.1f} min', 1 / 60)}"
                                         f" / {_fmt(s.get('final_range_m'), '{:.1f} km', 1e-3)}"
                                         + ("" if s.get("final_range_m") is not None else
                                            f" ({esc(s.get('range_rule', ''))})")),
             ("unbounded endurance (no load)", str(s["unbounded_endurance_estimates"]))]
    cc = s.get("coulomb_count")
    if cc:
        rows.append(("SOC reference: " + esc(cc["label"]),
                     f"final {_fmt(cc['final_soc'], '{:.1%}')}; rms difference to the estimate "
                     f"{_fmt(cc['rms_difference'], '{:.2f} pt', 100)}"))
    if "t_reserve_rule" in s:
        rows += [("final SOC true", _fmt(s.get("final_soc_true"), "{:.1%}"))]
        rows += [(esc(a), esc(b)) for a, b in truth_rows(s)]
    return rows


def _events_html(groups) -> list[str]:
    esc = html.escape
    n = sum(g.count for g in groups)
    out = [f"<h2>Events ({n}, {len(groups)} kinds)</h2>"]
    if not groups:
        return out + ["<p class='muted'>no status changes, diagnostics warnings, rejections or "
                      "faults</p>"]
    out.append("<table><tr><th>first [min:s]</th><th>last [min:s]</th><th>count</th>"
               "<th>source</th><th>level</th><th>what (the first of its kind)</th></tr>")
    for g in groups[:MAX_EVENTS]:
        css = LEVEL_CSS.get(g.level, "")
        out.append(f"<tr><td class='num'>{_clock(g.first_s)}</td><td class='num'>"
                   f"{_clock(g.last_s) if g.count > 1 else ''}</td><td class='num'>{g.count}"
                   f"</td><td>{esc(g.source)}</td><td class='{css}'>{esc(g.level)}</td>"
                   f"<td>{esc(g.text)}</td></tr>")
    out.append("</table>")
    if len(groups) > MAX_EVENTS:
        out.append(f"<p class='muted'>… and {len(groups) - MAX_EVENTS} more kinds "
                   "(report.json)</p>")
    return out


def render_html(d: ReportData, s: dict, figures: list[tuple[str, str, bool]]) -> str:
    from .data import collapse
    esc = html.escape
    rows = _summary_rows(d, s)
    out = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
           f"<title>uav_prop flight report: {esc(Path(d.bag).name)}</title>",
           f"<style>{CSS}</style></head><body>",
           f"<h1>uav_prop flight report</h1><p class='muted'>{esc(d.bag)} · generated "
           f"{time.strftime('%Y-%m-%d %H:%M:%S')}</p>", "<h2>Summary</h2><table>"]
    assumed = s.get("assumptions")
    said = (Assumptions.from_values(assumed).lines() if assumed else
            [("aircraft, pack", "not recorded in this bag")])
    rows[2:2] = [(label, esc(text)) for label, text in said]
    out += [f"<tr><th>{a}</th><td>{b}</td></tr>" for a, b in rows]
    out += [f"<tr><th class='warn'>warning</th><td class='warn'>{esc(w)}</td></tr>"
            for w in s.get("warnings", [])]
    out.append("</table><h2>Topics</h2><table><tr><th>topic</th><th>type</th>"
               "<th>messages</th></tr>")
    out += [f"<tr><td>{esc(t)}</td><td>{esc(d.types.get(t, ''))}</td>"
            f"<td class='num'>{n}</td></tr>" for t, n in sorted(d.counts.items())]
    out.append("</table>")
    missing = []
    for title, res, made in figures:
        if not made:
            missing.append((title, res))
            continue
        data = base64.b64encode(Path(res).read_bytes()).decode("ascii")
        out.append(f"<h2>{esc(title)}</h2><img alt='{esc(title)}' "
                   f"src='data:image/png;base64,{data}'>")
    if missing:
        out.append("<h2>Not in this bag</h2><ul>")
        out += [f"<li><b>{esc(t)}</b>: {esc(r)}</li>" for t, r in missing]
        out.append("</ul>")
    out += _events_html(collapse(d.events))
    out.append("</body></html>\n")
    return "\n".join(out)


def write_report(bag: str | Path, out_dir: str | Path | None = None, log=print,
                 overrides: dict | None = None) -> dict:
    """Report ``bag`` (a bag directory, or a file in it) into ``out_dir`` (default
    ``BAG_report``); returns the summary. ``overrides``: {node: {name: value}} of ``-p`` (the
    bag is estimated again with them)."""
    bag = bag_info(bag).path          # .../metadata.yaml -> the bag directory
    out = Path(out_dir) if out_dir else bag.with_name(bag.name + "_report")
    out.mkdir(parents=True, exist_ok=True)
    src = ensure_estimates(bag, out, log, overrides)
    from .data import collapse, load
    from .metrics import coulomb_count, json_safe, summary
    from .plots import all_figures
    d = load(src)
    assumed = run_assumptions(d)
    cap = assumed.pack_capacity_ah if assumed is not None else math.nan
    d.coulomb = coulomb_count(d, cap)
    s = summary(d, d.coulomb)
    s["assumptions"] = assumed.values() if assumed is not None else None
    s["warnings"] = assumed.warnings() if assumed is not None else []
    figures = all_figures(d, out)
    (out / "report.html").write_text(render_html(d, s, figures), encoding="utf-8")
    s["html"] = str(out / "report.html")
    s["figures"] = [r for _, r, made in figures if made]
    s["not_available"] = {t: r for t, r, made in figures if not made}
    s["events"] = [{"t_s": e.t_s, "source": e.source, "level": e.level, "text": e.text}
                   for e in d.events]
    s["event_kinds"] = [{"source": g.source, "level": g.level, "text": g.text,
                         "count": g.count, "first_s": g.first_s, "last_s": g.last_s}
                        for g in collapse(d.events)]
    (out / "report.json").write_text(json.dumps(json_safe(s), indent=1, allow_nan=False)
                                     + "\n")
    return s


def _run(argv: list[str] | None) -> int:
    ap = argparse.ArgumentParser(prog="uav_prop report",
                                 description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("bag", help="bag directory (with metadata.yaml)")
    ap.add_argument("--out", default=None, help="report directory (default BAG_report)")
    param_overrides.add_argument(ap)
    a = ap.parse_args(param_overrides.aircraft_args(argv))
    from ..bags.offline import cli_nodes
    over = param_overrides.apply_overrides(a.param, cli_nodes())
    t0 = time.perf_counter()
    s = write_report(a.bag, a.out, overrides=over)
    print(f"report: {s['html']} ({len(s['figures'])} figures, {len(s['events'])} events, "
          f"{time.perf_counter() - t0:.1f} s)")
    said = s["assumptions"]
    for label, text in (Assumptions.from_values(said).lines() if said else
                        [("aircraft, pack", "not recorded in this bag")]):
        print(f"  {label}: {text}")
    for w in s["warnings"]:
        print(f"warning: {w}")
    for t, r in s["not_available"].items():
        print(f"  not in this bag: {t}: {r}")
    return 0


def main(argv: list[str] | None = None) -> int:
    return cli_main(_run, argv)


if __name__ == "__main__":
    sys.exit(main())
