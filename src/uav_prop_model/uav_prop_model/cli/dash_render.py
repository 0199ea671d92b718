"""The live dashboard's picture: :class:`~.dash_state.DashState` -> a ``rich`` renderable.

Pure (state and the wall time in, renderable out), laid out for an 80x24 terminal:
a status line; what the estimator assumed (the aircraft, the pack and its values' sources:
its ``assumptions`` diagnostic); the battery estimate (SOC ± σ, endurance and range with their bounds, power
measured / model / used, voltage measured / predicted) beside the plan forecast (point of no
return, landing SOC, best speeds; "no data" until ``/uav_prop/plan_forecast`` is published);
the component efficiencies; the inputs' rates and ages; the diagnostics in their own
full-width list, the worst first, messages wrapped in full (the OK ones in one summary line,
those that were bad in the last minute said so); sparklines of SOC and endurance. Silent topics
show "no data since HH:MM:SS". A value held through a short not-valid gap
(:class:`~.dash_state.Shown`) says how old it is; a value that is not valid is dimmed and its
panel title says "NOT VALID".
"""
from __future__ import annotations

import io
import math
import textwrap
import time

from rich import box
from rich.console import Console, Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from ..assumptions import BUILT_IN, Assumptions
from .dash_state import CLEARED_KEEP_S, DIAG_LEVELS, STATUS_NAMES, DashState

DASH = "—"
STATUS_STYLE = {0: "bold green", 1: "cyan", 2: "bold yellow", 3: "bold magenta",
                4: "bold red"}
DIAG_STYLE = {0: "green", 1: "yellow", 2: "bold red", 3: "magenta"}
SPARK = "▁▂▃▄▅▆▇█"
LABELS = {"flight_condition": "flight_condition", "battery": "battery",
          "propulsion": "propulsion_state", "estimator_state": "estimator_state",
          "endurance": "endurance", "forecast": "plan_forecast", "diagnostics": "diagnostics"}


def num(v, fmt: str = "{:.1f}", scale: float = 1.0) -> str:
    """A number for the screen: NaN/None -> —, ±inf -> ∞."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return DASH
    if isinstance(v, float) and math.isinf(v):
        return "∞" if v > 0 else "-∞"
    return fmt.format(v * scale)


def minutes(v) -> str:
    return num(v, "{:.1f}", 1 / 60)


def bounds(lo, hi, fmt: str = "{:.1f}", scale: float = 1.0) -> str:
    return f"[{num(lo, fmt, scale)}, {num(hi, fmt, scale)}]"


def age(age_s: float) -> str:
    """A held value's age (data time)."""
    return f"{age_s:.2f} s" if age_s < 1 else f"{age_s:.1f} s" if age_s < 10 else \
        f"{age_s:.0f} s"


def clock(ts: float) -> str:
    return time.strftime("%H:%M:%S", time.localtime(ts))


def silence(stat, now_s: float, age: bool = True) -> str:
    if not stat.count:
        return "no data yet"
    return f"no data since {clock(stat.last_rx_s)}" + \
        (f" ({stat.age_s(now_s):.0f} s)" if age else "")


def sparkline(values: list[float], lo: float | None = None, hi: float | None = None) -> str:
    """Unicode block sparkline; NaN/inf -> space; flat series -> mid blocks."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return " " * len(values)
    lo = min(finite) if lo is None else lo
    hi = max(finite) if hi is None else hi
    out = []
    for v in values:
        if not math.isfinite(v):
            out.append(" ")
        elif hi <= lo:
            out.append(SPARK[3])
        else:
            k = int((min(max(v, lo), hi) - lo) / (hi - lo) * (len(SPARK) - 1) + 0.5)
            out.append(SPARK[k])
    return "".join(out)


def _header(s: DashState, now_s: float, domain: str) -> Text:
    e = s.endurance
    t = Text(no_wrap=True, overflow="ellipsis")
    t.append("uav_prop dash", style="bold")
    if domain:
        t.append(f" · domain {domain}")
    t.append(f" · t {num(s.sim_time_s, '{:.1f}')}" + (" s" if s.endurance else "")
             + f" · {clock(now_s)}  ")
    stale = s.stats["endurance"].stale(now_s)
    if not e:
        t.append(silence(s.stats["endurance"], now_s), style="bold red")
        return t
    shown = s.shown_estimate()
    code = shown.values["status"]
    t.append(STATUS_NAMES.get(code, str(code)), style=STATUS_STYLE.get(code, "bold"))
    if not shown.valid:
        t.append(", not valid", style="bold red")
    if stale:
        t.append(", silent", style="bold red")
    elif shown.held:
        now = STATUS_NAMES.get(e["status"], str(e["status"]))
        t.append(f" held {age(shown.age_s)}; latest {now}"
                 + ("" if e["valid"] else " not valid") + f": {e['status_text']}", style="dim")
    elif e["status_text"]:
        t.append(f" {e['status_text']}", style=STATUS_STYLE.get(code, ""))
    return t


def _assumptions_line(s: DashState) -> Text:
    """What the estimator assumed: the aircraft and the pack (its ``assumptions`` diagnostic)."""
    t = Text(no_wrap=True, overflow="ellipsis")
    a = Assumptions.from_values(s.assumptions)
    if a is None:
        t.append("aircraft, pack: not known yet (the estimator's diagnostics)", style="dim")
        return t
    t.append(f"{a.aircraft} (built-in aircraft)" if a.aircraft_is_default else
             f"aircraft {a.aircraft}", style="yellow" if a.aircraft_is_default else "")
    cells = f"{a.pack_cells_series}S" if a.pack_cells_series else "?S"
    chem = "" if a.pack_chemistry == "lipo" else f" {a.pack_chemistry}"
    t.append(f" · {cells} {a.pack_capacity_ah:g} Ah{chem}: ")
    built_in = a.pack_capacity_source == BUILT_IN
    t.append(f"capacity {'built-in' if built_in else a.pack_capacity_source}",
             style="yellow" if built_in else "")
    t.append(f", cells {a.pack_cells_source}")
    return t


def _grid(label_width: int) -> Table:
    g = Table.grid(padding=(0, 1), expand=True)
    g.add_column(style="bold", no_wrap=True, min_width=label_width, max_width=label_width)
    g.add_column(no_wrap=True, overflow="ellipsis", ratio=1)
    return g


def _battery_panel(s: DashState, now_s: float) -> Panel:
    shown, p, v = s.shown_estimate(), s.power, s.voltage
    e = shown.values
    g = _grid(6)
    dim = "" if shown.valid else "dim"
    if e:
        k = e["bound_sigma"]
        soc_lo, soc_hi = e["soc"] - k * e["soc_std"], e["soc"] + k * e["soc_std"]
        g.add_row("SOC", Text(f"{num(e['soc'], '{:.1f}', 100)} % ± "
                              f"{num(e['soc_std'], '{:.1f}', 100)} ({num(k, '{:.3g}')}σ "
                              f"{num(soc_lo, '{:.0f}', 100)}-{num(soc_hi, '{:.0f}', 100)})",
                         style=dim or "bold"))
        g.add_row("endur.", Text(f"{minutes(e['endurance_s'])} min ", style=dim or "bold")
                  .append(bounds(e["endurance_lower_s"], e["endurance_upper_s"], scale=1 / 60),
                          style=dim))
        g.add_row("range", Text(f"{num(e['range_m'], '{:.1f}', 1e-3)} km "
                                f"{bounds(e['range_lower_m'], e['range_upper_m'], scale=1e-3)}",
                                style=dim))
    else:
        g.add_row("SOC", Text(silence(s.stats["endurance"], now_s), style="red"))
    g.add_row("power", f"{num(p['measured_w'], '{:.0f}')} W meas, "
                       f"{num(p['model_w'], '{:.0f}')} model")
    g.add_row("volts", f"{num(v['measured_v'], '{:.2f}')} meas, "
                       f"{num(v['predicted_v'], '{:.2f}')} pred")
    g.add_row("ekf", f"NIS {num(v['nis'], '{:.2f}')}, {v['rejected']} rejected, I "
                     f"{v['current_source'] or DASH}")
    if e:
        limit = {"reserve_soc": "reserve", "cutoff_voltage": "cut-off"}.get(e["limit"],
                                                                          e["limit"] or DASH)
        g.add_row("basis", Text(f"{(e['forecast'] or DASH).replace('_', ' ')} at "
                                f"{num(e['power_w'], '{:.0f}')} W → {limit} "
                                f"{num(e['reserve_soc'], '{:.0f}', 100)} %", style=dim))
    stale = s.stats["endurance"].stale(now_s)
    title = "battery"
    if stale and e:
        title = f"battery: {silence(s.stats['endurance'], now_s, age=False)}"
    elif e and not shown.valid:
        title = "battery: NOT VALID"
    elif shown.held:
        title = f"battery ({e['forecast'].replace('_', ' ')} {age(shown.age_s)} ago)"
    return Panel(g, title=title, title_align="left", box=box.ROUNDED, padding=(0, 1),
                 border_style="red" if stale or not shown.valid else
                 "yellow" if shown.held else "blue")


def _forecast_panel(s: DashState, now_s: float) -> Panel:
    shown = s.shown_forecast()
    f = shown.values
    g = _grid(10)
    dim = "" if shown.valid else "dim"
    if not f:
        g.add_row("no data", Text(silence(s.stats["forecast"], now_s), style="dim"))
        g.add_row("topic", Text("/uav_prop/plan_forecast", style="dim"))
    else:
        if f.get("plan_name"):
            plan = f"{f['plan_name']} · leg {f.get('active_leg', -1)} · " \
                   f"{minutes(f.get('plan_remaining_s'))} min"
        else:
            plan = "no plan: constant power" if shown.valid else \
                (f.get("status_text") or "not valid")
        def row(*cells):
            g.add_row(*cells, style=dim or None)
        row("plan", plan)
        row("land SOC", f"{num(f.get('landing_soc'), '{:.0f}', 100)} % "
                              f"{bounds(f.get('landing_soc_lower'), f.get('landing_soc_upper'), '{:.0f}', 100)}"
                              + (" RESERVE" if f.get("reserve_reached") else "")
                              + (" CUT-OFF" if f.get("cutoff_reached") else ""))
        row("reserve in", f"{minutes(f.get('time_to_reserve_s'))} min "
                                f"{bounds(f.get('time_to_reserve_lower_s'), f.get('time_to_reserve_upper_s'), scale=1 / 60)}")
        row("no return", Text(f"{minutes(f.get('point_of_no_return_s'))} min ",
                                    style="bold").append(
            bounds(f.get("point_of_no_return_lower_s"), f.get("point_of_no_return_upper_s"),
                   scale=1 / 60), style=""))
        row("home", f"{num(f.get('home_distance_m'), '{:.1f}', 1e-3)} km, "
                          f"{minutes(f.get('return_time_s'))} min at "
                          f"{num(f.get('return_airspeed_mps'), '{:.0f}')} m/s")
        row("best end.", f"{num(f.get('best_endurance_airspeed_mps'))} m/s → "
                               f"{minutes(f.get('best_endurance_s'))} min")
        row("best range", f"{num(f.get('best_range_airspeed_mps'))} m/s → "
                                f"{num(f.get('best_range_m'), '{:.1f}', 1e-3)} km")
    stale = bool(f) and s.stats["forecast"].stale(now_s)
    title = "plan forecast" + ("" if not f or shown.valid else ": NOT VALID") + \
        (f" ({age(shown.age_s)} ago)" if shown.held else "")
    if stale:
        title = f"forecast: {silence(s.stats['forecast'], now_s, age=False)}"
    return Panel(g, title=title, title_align="left", box=box.ROUNDED, padding=(0, 1),
                 border_style="red" if stale or (f and not shown.valid) else
                 "yellow" if shown.held else "blue")


def _efficiency_line(s: DashState) -> Text:
    shown = s.shown_propulsion()
    f = shown.values
    t = Text("eff. % ", style="bold", no_wrap=True, overflow="ellipsis")
    if not f:
        t.append("no PropulsionState yet", style="dim")
        return t
    dim = "" if shown.valid else "dim"
    for key, name in (("propeller", "prop"), ("motor", "motor"), ("esc", "ESC"),
                      ("overall", "overall")):
        t.append(f"{name} ", style=dim)
        t.append(f"{num(f[key], '{:.1f}', 100)}  ", style=dim or "bold")
    t.append(f"· {num(f['rpm'], '{:.0f}')} rpm ", style=dim)
    if shown.held:
        t.append(f"({age(shown.age_s)} ago)", style="yellow")
    elif not shown.valid:
        t.append(f"NOT VALID: {f['status']}", style="bold red")
    else:
        t.append(f"· {num(f['airspeed_mps'])} m/s")
    return t


def _inputs_table(s: DashState, now_s: float) -> Table:
    """The topics' rates and ages, in two column groups (4 rows for 7 topics)."""
    cells = []
    for key, stat in s.stats.items():
        t = Text(f"{LABELS[key]:<17}", no_wrap=True)
        if not stat.count:
            cells.append(t.append(f"{'no data':>8}", style="dim").append(" " * 8))
            continue
        a = stat.age_s(now_s)
        t.append(f"{num(stat.rate_hz(now_s), '{:.0f}'):>5} Hz")
        t.append(f"{f'{a:.1f} s' if a < 100 else clock(stat.last_rx_s):>8}",
                 style="bold red" if stat.stale(now_s) else "green")
        cells.append(t)
    g = Table.grid(padding=(0, 3))
    g.add_column(no_wrap=True)
    g.add_column(no_wrap=True)
    half = (len(cells) + 1) // 2
    for i in range(half):
        g.add_row(cells[i], cells[half + i] if half + i < len(cells) else "")
    return g


def _diag_name(name: str) -> str:
    node, _, item = name.rpartition(":")
    node = node.strip().split("_")[0][:4]       # estimator_node -> esti, propulsion -> prop
    return f"{node}/{item.strip()}" if node else item.strip()


def _ago(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def diagnostics_lines(s: DashState, now_s: float, width: int, rows: int) -> list[Text]:
    """The diagnostics list: every status not OK, worst first, its message in full (wrapped
    under it) and how long it has had its level; then one line of the OK ones (those that
    were not OK in the last CLEARED_KEEP_S say so); at most ``rows`` lines, the rest
    counted on the last one."""
    if not s.diagnostics:
        return [Text("none received", style="dim")]
    bad = s.problems()
    ok = [d for d in s.worst_diagnostics(len(s.diagnostics)) if d.level == 0]
    entries = []
    for d in bad:
        level = DIAG_LEVELS.get(d.level, str(d.level))
        body = f"{_diag_name(d.name)}: {d.message} (for {_ago(now_s - d.since_rx_s)})"
        wrapped = textwrap.wrap(body, width - 8) or [""]
        lines = [Text(f"{level:<6}", style=DIAG_STYLE.get(d.level, "")).append(
            wrapped[0], style=DIAG_STYLE.get(d.level, ""))]
        lines += [Text(" " * 6 + w, style=DIAG_STYLE.get(d.level, "")) for w in wrapped[1:]]
        entries.append((lines, _diag_name(d.name)))
    if ok:
        names = []
        for d in ok:
            n = _diag_name(d.name)
            if d.was_level and now_s - d.was_rx_s <= CLEARED_KEEP_S:
                was = DIAG_LEVELS.get(d.was_level, str(d.was_level)).lower()
                n += f" (was {was} {_ago(now_s - d.was_rx_s)} ago)"
            names.append(n)
        line = Text("OK    ", style=DIAG_STYLE[0]).append(", ".join(names))
        line.no_wrap, line.overflow = True, "ellipsis"
        entries.append(([line], f"{len(ok)} OK"))
    out: list[Text] = []
    for k, (lines, _) in enumerate(entries):
        later = [name for _, name in entries[k + 1:]]
        room = rows - len(out) - (1 if later else 0)     # a line to name the ones left out
        if len(lines) <= room:
            out += lines
            continue
        if room > 0:                     # the start of this one, cut
            out += lines[:room]
            out[-1] = out[-1].copy().append(" …")
        else:
            later = [entries[k][1]] + later
        if later:
            more = Text(f"… not shown: {', '.join(later)}", style="bold",
                        no_wrap=True, overflow="ellipsis")
            out.append(more)
        break
    for line in out:
        line.no_wrap, line.overflow = True, "ellipsis"
    return out[:rows]


def _diagnostics_block(s: DashState, now_s: float, width: int, rows: int) -> Group:
    n_bad = len(s.problems())
    rule = Text(f"── diagnostics: {n_bad} not OK, worst first " if n_bad else
                "── diagnostics: all OK ", style="bold red" if n_bad else "bold")
    rule.append("─" * max(0, width - len(rule.plain)))
    rule.no_wrap, rule.overflow = True, "crop"
    return Group(rule, *diagnostics_lines(s, now_s, width, max(1, rows - 1)))


def _history(s: DashState, width: int) -> Table:
    n = max(10, width - 30)
    soc = s.soc_history.resample(n)
    end = [v / 60 for v in s.endurance_history.resample(n)]
    g = Table.grid(padding=(0, 1))
    g.add_column(style="bold", no_wrap=True)
    g.add_column(no_wrap=True)
    g.add_column(no_wrap=True)
    span = f"last {s.soc_history.span_s / 60:.0f} min" if s.soc_history.points else ""
    fin = [v for v in soc if math.isfinite(v)]
    g.add_row("SOC", Text(sparkline(soc, 0.0, 1.0), style="cyan"),
              f"{num(fin[0], '{:.0f}', 100)}→{num(fin[-1], '{:.0f}', 100)} % {span}"
              if fin else "no history")
    fin = [v for v in end if math.isfinite(v)]
    g.add_row("endur.", Text(sparkline(end, 0.0), style="cyan"),
              f"{num(fin[0])}→{num(fin[-1])} min" if fin else "no history")
    return g


def render(s: DashState, now_s: float | None = None, width: int = 80, domain: str = "",
           height: int = 24):
    """The whole dashboard as one renderable (fits ``width`` x ``height``, at least 24)."""
    now_s = time.time() if now_s is None else now_s
    top = Table.grid(expand=True)
    top.add_column(ratio=1)
    top.add_column(ratio=1)
    battery, forecast = _battery_panel(s, now_s), _forecast_panel(s, now_s)
    top.add_row(battery, forecast)
    panel_rows = 2 + max(battery.renderable.row_count, forecast.renderable.row_count)
    inputs = _inputs_table(s, now_s)
    rows = max(24, height) - (2 + panel_rows + 1 + inputs.row_count)   # + header lines, eff.
    history = _history(s, width)
    # the history's 2 rows go to the diagnostics when they need them
    keep_history = len(diagnostics_lines(s, now_s, width, rows)) <= rows - 1 - 2
    return Group(_header(s, now_s, domain), _assumptions_line(s), top, _efficiency_line(s),
                 inputs, _diagnostics_block(s, now_s, width, rows - 2 if keep_history else rows),
                 *([history] if keep_history else []))


def render_text(s: DashState, now_s: float | None = None, width: int = 80, height: int = 24,
                domain: str = "") -> str:
    """The dashboard as plain text of ``width`` columns (for tests and ``--once``)."""
    con = Console(file=io.StringIO(), width=width, height=height, record=True,
                  color_system=None, legacy_windows=False)
    con.print(render(s, now_s, width, domain, height))
    return con.export_text()
