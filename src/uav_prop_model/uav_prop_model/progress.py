"""The progress bar of the long runs (offline, bench, reproduce, soak, the demo): rich.progress.

    from uav_prop_model.progress import Progress
    with Progress(total=3000.0, label="offline", unit="sim s") as bar:
        for ...:
            bar(t_done_s, total_s)          # the ``progress=`` hook of the long runs
            bar.update(t_done_s, note="")   # the same, with a note after the ETA
            bar.write("a log line")         # printed above the bar

The columns: label, bar, done/total, the speed (``x real time`` when the unit is simulated
seconds, else units per wall second), the ETA and the note:

    offline ━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━━  41%  1,234/3,000 sim s  208x  ETA 0:08

A total of NaN/inf/<=0 is unknown: no fraction, no ETA, the elapsed time instead. On a terminal
rich redraws the line in place; when the stream is not a terminal (CI logs, pipes) only the
final line is printed. ``quiet=True`` -- or ``UAV_PROP_QUIET=1`` in the environment, which
``uav_prop --quiet`` sets for the command it runs -- prints nothing (``write`` still prints).
It writes to stderr by default, so a command's stdout (JSON, tables) stays clean.
"""
from __future__ import annotations

import math
import os
import sys

from rich.console import Console
from rich.progress import BarColumn, ProgressColumn, TextColumn
from rich.progress import Progress as RichProgress
from rich.text import Text

QUIET_ENV = "UAV_PROP_QUIET"
SIM_UNITS = ("s", "sim s")      # units that are simulated seconds: speed is "x real time"
LOG_WIDTH = 250                 # columns of the final line when the stream is not a terminal


def quiet_from_env() -> bool:
    """True when ``UAV_PROP_QUIET`` is set to anything but ''/0."""
    return os.environ.get(QUIET_ENV, "") not in ("", "0")


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def _num(v: float) -> str:
    return f"{v:,.0f}" if abs(v) >= 100 else f"{v:.3g}"


def _known(total: float | None) -> bool:
    return total is not None and math.isfinite(total) and total > 0


def status_text(done: float, total: float | None, wall_s: float, unit: str = "sim s") -> str:
    """Done/total, speed and ETA (or elapsed) as text (pure function: the tests call it)."""
    rate = done / wall_s if wall_s > 0 else math.nan
    if not math.isfinite(rate):
        speed = ""
    elif unit in SIM_UNITS:
        speed = f"  {rate:,.0f}x" if rate >= 10 else f"  {rate:.2g}x"
    else:
        speed = f"  {rate:,.1f} {unit}/s"
    if _known(total):
        eta = max(total - done, 0.0) / rate if rate > 0 else math.nan
        return f"{_num(done)}/{_num(total)} {unit}{speed}  ETA {_clock(eta)}"
    return f"{_num(done)} {unit}{speed}  {_clock(wall_s)} elapsed"


class _StatusColumn(ProgressColumn):
    """:func:`status_text` of a task, then its note; the percentage when the total is known."""

    def render(self, task) -> Text:
        total = task.total if _known(task.total) else None
        pct = f"{100 * min(max(task.completed / total, 0.0), 1.0):3.0f}%  " if total else ""
        note = task.fields.get("note", "")
        text = pct + status_text(task.completed, total, task.elapsed or 0.0,
                                 task.fields["unit"])
        return Text(f"{text}  {note}" if note else text)


class Progress:
    """See the module docstring. ``total`` in ``unit`` (default simulated seconds)."""

    def __init__(self, total: float, label: str = "", unit: str = "sim s", *, stream=None,
                 quiet: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet_from_env() if quiet is None else bool(quiet)
        self.done = 0.0
        console = Console(file=self.stream)
        if not console.is_terminal:
            console.width = LOG_WIDTH      # a log line is not cut at 80 columns
        self._bar = RichProgress(TextColumn("{task.description}"), BarColumn(bar_width=20),
                                 _StatusColumn(), console=console, disable=self.quiet,
                                 auto_refresh=console.is_terminal)   # a log: no redraws
        self._task = self._bar.add_task(label, total=self._total(total), unit=unit, note="")
        self._closed = False
        self._bar.start()

    @staticmethod
    def _total(total: float | None) -> float | None:
        return float(total) if _known(total) else None    # None: rich's "unknown"

    def update(self, done: float, note: str | None = None) -> None:
        """Set the amount done (absolute, in ``unit``); rich redraws when due."""
        self.done = float(done)
        fields = {} if note is None else {"note": note}
        self._bar.update(self._task, completed=self.done, **fields)

    def __call__(self, done: float, total: float | None = None) -> None:
        """``progress=bar`` hook of the long runs: ``bar(done, total)``."""
        if total is not None:
            self._bar.update(self._task, total=self._total(total))
        self.update(done)

    def write(self, text: str, stream=None) -> None:
        """Print ``text`` on its own line (above the bar on a terminal), even when quiet;
        to ``stream`` (e.g. sys.stdout) instead of the bar's stream if given."""
        if stream is None and not self.quiet:
            self._bar.console.print(text, markup=False, highlight=False)
            return
        out = stream if stream is not None else self.stream
        out.write(text + "\n")
        out.flush()

    def close(self, note: str | None = None, done: float | None = None) -> None:
        """The final line (once); ``done``: the final amount."""
        if self._closed:
            return
        self._closed = True
        if done is not None or note is not None:
            self.update(self.done if done is None else done, note)
        self._bar.stop()

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()
