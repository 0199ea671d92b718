"""The live dashboard's picture: :class:`~.dash_state.DashState` -> a ``rich`` renderable.

Pure (state and the wall time in, renderable out), laid out for an 80x24 terminal:
a status line; what the estimator assumed (the aircraft, the pack and its values' sources:
its ``assumptions`` diagnostic); the battery estimate (SOC ± σ, endurance and range with their bounds, power
measured / model / used, voltage measured / predicted) beside the plan forecast (point of no
return, landing SOC, best speeds; "no data" until ``/uav_prop/plan_forecast`` is published);
the component efficiencies; the inputs' rates and ages beside the latest diagnostics in
colour; sparklines of SOC and endurance. Silent topics show "no data since HH:MM:SS".
"""
from __future__ import annotations

import io
import math
import time

from rich import box
from rich.console import Console, Group
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from ..assumptions import BUILT_IN, Assumptions
from .dash_state import DIAG_LEVELS, STATUS_NAMES, DashState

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
    code = e["status"]
    t.append(STATUS_NAMES.get(code, str(code)), style=STATUS_STYLE.get(code, "bold"))
    if not e["valid"]:
        t.append(", not valid", style="bold red")
    if stale:
        t.append(", silent", style="bold red")
    elif e["status_text"]:
        t.append(f" {e['status_text']}"[:40], style=STATUS_STYLE.get(code, ""))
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
    e, p, v = s.endurance, s.power, s.voltage
    g = _grid(6)
    if e:
        k = e["bound_sigma"]
        soc_lo, soc_hi = e["soc"] - k * e["soc_std"], e["soc"] + k * e["soc_std"]
        g.add_row("SOC", Text(f"{num(e['soc'], '{:.1f}', 100)} % ± "
                              f"{num(e['soc_std'], '{:.1f}', 100)} ({num(k, '{:.3g}')}σ "
                              f"{num(soc_lo, '{:.0f}', 100)}-{num(soc_hi, '{:.0f}', 100)})",
                         style="bold"))
        g.add_row("endur.", Text(f"{minutes(e['endurance_s'])} min ", style="bold").append(
            bounds(e["endurance_lower_s"], e["endurance_upper_s"], scale=1 / 60), style=""))
        g.add_row("range", f"{num(e['range_m'], '{:.1f}', 1e-3)} km "
                           f"{bounds(e['range_lower_m'], e['range_upper_m'], scale=1e-3)}")
    else:
        g.add_row("SOC", Text(silence(s.stats["endurance"], now_s), style="red"))
    g.add_row("power", f"{num(p['measured_w'], '{:.0f}')} W meas, "
                       f"{num(p['model_w'], '{:.0f}')} model")
    g.add_row("volts", f"{num(v['measured_v'], '{:.2f}')} meas, "
                       f"{num(v['predicted_v'], '{:.2f}')} pred")
    g.add_row("ekf", f"NIS {num(v['nis'], '{:.2f}')}, {v['rejected']} rejected, I "
                     f"{v['current_source'] or DASH}")
    if e:
        g.add_row("basis", f"{e['forecast'] or DASH} at {num(p['estimator_w'], '{:.0f}')} W")
        g.add_row("limit", f"{e['limit'] or DASH}, reserve "
                           f"{num(e['reserve_soc'], '{:.0f}', 100)} %")
    stale = s.stats["endurance"].stale(now_s)
    title = f"battery: {silence(s.stats['endurance'], now_s, age=False)}" if stale and e \
        else "battery"
    return Panel(g, title=title, title_align="left", box=box.ROUNDED, padding=(0, 1),
                 border_style="red" if stale else "blue")


def _forecast_panel(s: DashState, now_s: float) -> Panel:
    f = s.forecast
    g = _grid(10)
    if not f:
        g.add_row("no data", Text(silence(s.stats["forecast"], now_s), style="dim"))
        g.add_row("topic", Text("/uav_prop/plan_forecast", style="dim"))
    else:
        plan = f.get("plan_name") or "no plan"
        g.add_row("plan", f"{plan} · leg {f.get('active_leg', -1)} · "
                          f"{minutes(f.get('plan_remaining_s'))} min")
        g.add_row("land SOC", f"{num(f.get('landing_soc'), '{:.0f}', 100)} % "
                              f"{bounds(f.get('landing_soc_lower'), f.get('landing_soc_upper'), '{:.0f}', 100)}"
                              + (" RESERVE" if f.get("reserve_reached") else ""))
        g.add_row("reserve in", f"{minutes(f.get('time_to_reserve_s'))} min "
                                f"{bounds(f.get('time_to_reserve_lower_s'), f.get('time_to_reserve_upper_s'), scale=1 / 60)}")
        g.add_row("no return", Text(f"{minutes(f.get('point_of_no_return_s'))} min ",
                                    style="bold").append(
            bounds(f.get("point_of_no_return_lower_s"), f.get("point_of_no_return_upper_s"),
                   scale=1 / 60), style=""))
        g.add_row("home", f"{num(f.get('home_distance_m'), '{:.1f}', 1e-3)} km, "
                          f"{minutes(f.get('return_time_s'))} min at "
                          f"{num(f.get('return_airspeed_mps'), '{:.0f}')} m/s")
        g.add_row("best end.", f"{num(f.get('best_endurance_airspeed_mps'))} m/s → "
                               f"{minutes(f.get('best_endurance_s'))} min")
        g.add_row("best range", f"{num(f.get('best_range_airspeed_mps'))} m/s → "
                                f"{num(f.get('best_range_m'), '{:.1f}', 1e-3)} km")
    stale = bool(f) and s.stats["forecast"].stale(now_s)
    title = "plan forecast" + ("" if not f or f.get("valid") else " (not valid)")
    if stale:
        title = f"forecast: {silence(s.stats['forecast'], now_s, age=False)}"
    return Panel(g, title=title, title_align="left", box=box.ROUNDED, padding=(0, 1),
                 border_style="red" if stale else "blue")


def _efficiency_line(s: DashState) -> Text:
    f = s.efficiency
    t = Text("eff. % ", style="bold")
    if not f:
        t.append("no PropulsionState yet", style="dim")
        return t
    for key, name in (("propeller", "prop"), ("motor", "motor"), ("esc", "ESC"),
                      ("overall", "overall")):
        t.append(f"{name} ")
        t.append(f"{num(f[key], '{:.1f}', 100)}  ", style="bold")
    t.append(f"· {num(f['rpm'], '{:.0f}')} rpm · {num(f['airspeed_mps'])} m/s")
    return t


def _inputs_table(s: DashState, now_s: float) -> Table:
    t = Table(box=None, padding=(0, 1), show_edge=False, header_style="bold")
    t.add_column("topic", no_wrap=True)
    t.add_column("Hz", justify="right", no_wrap=True)
    t.add_column("age", justify="right", no_wrap=True)
    for key, stat in s.stats.items():
        if not stat.count:
            t.add_row(LABELS[key], Text("no data", style="dim"), "")
            continue
        stale = stat.stale(now_s)
        age = stat.age_s(now_s)
        t.add_row(LABELS[key], num(stat.rate_hz(now_s), "{:.0f}"),
                  Text(f"{age:.1f} s" if age < 100 else clock(stat.last_rx_s),
                       style="bold red" if stale else "green"))
    return t


def _diagnostics_table(s: DashState, rows: int) -> Table:
    t = Table(box=None, padding=(0, 1), show_edge=False, header_style="bold")
    t.add_column("level", no_wrap=True)
    t.add_column("diagnostics", no_wrap=True, overflow="ellipsis", max_width=36)
    worst = s.worst_diagnostics(rows)
    if not worst:
        t.add_row("", Text("none received", style="dim"))
    for d in worst:
        style = DIAG_STYLE.get(d.level, "")
        node, _, name = d.name.rpartition(":")
        node = node.strip().split("_")[0][:4]       # estimator_node -> esti, propulsion -> prop
        name = f"{node}/{name.strip()}" if node else name.strip()
        t.add_row(Text(DIAG_LEVELS.get(d.level, str(d.level)), style=style),
                  Text(f"{name}: {d.message}", style=style))
    return t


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


def render(s: DashState, now_s: float | None = None, width: int = 80, domain: str = ""):
    """The whole dashboard as one renderable (fits ``width`` x 24)."""
    now_s = time.time() if now_s is None else now_s
    top = Table.grid(expand=True)
    top.add_column(ratio=1)
    top.add_column(ratio=1)
    top.add_row(_battery_panel(s, now_s), _forecast_panel(s, now_s))
    mid = Table.grid(expand=True, padding=(0, 2))
    mid.add_column(no_wrap=True)
    mid.add_column(ratio=1)
    mid.add_row(_inputs_table(s, now_s), _diagnostics_table(s, len(s.stats)))
    return Group(_header(s, now_s, domain), _assumptions_line(s), top, _efficiency_line(s), mid,
                 _history(s, width))


def render_text(s: DashState, now_s: float | None = None, width: int = 80, height: int = 24,
                domain: str = "") -> str:
    """The dashboard as plain text of ``width`` columns (for tests and ``--once``)."""
    con = Console(file=io.StringIO(), width=width, height=height, record=True,
                  color_system=None, legacy_windows=False)
    con.print(render(s, now_s, width, domain))
    return con.export_text()
