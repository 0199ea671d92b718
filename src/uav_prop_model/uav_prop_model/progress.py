"""A progress bar for the long runs (offline, bench, reproduce, soak, realdata).

    from uav_prop_model.progress import Progress
    with Progress(total=3000.0, label="offline", unit="sim s") as bar:
        for ...:
            bar.update(t_done_s)            # rate-limited: cheap to call often
            bar.write("a log line")         # printed above the bar, bar redrawn

The line shows the fraction, done/total, the speed (``x real time`` when the unit is simulated
seconds, else units per wall second) and the ETA:

    offline [########............]  41%  1234/3000 sim s  208x  ETA 0:08

On a terminal it is redrawn in place (``\\r``) at most every ``every_s`` (0.2 s); when the
stream is not a terminal (CI logs, pipes) one plain line every ``log_every_s`` (10 s) and the
final one. ``quiet=True`` -- or ``UAV_PROP_QUIET=1`` in the environment, which
``uav_prop --quiet`` sets for the command it runs -- prints nothing (``write`` still prints).
It writes to stderr by default, so a command's stdout (JSON, tables) stays clean.
"""
from __future__ import annotations

import math
import os
import sys
import time

QUIET_ENV = "UAV_PROP_QUIET"
SIM_UNITS = ("s", "sim s")      # units that are simulated seconds: speed is "x real time"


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


def format_line(label: str, done: float, total: float, wall_s: float, unit: str = "sim s",
                bar_width: int = 20, note: str = "") -> str:
    """The bar as text (pure function: the tests call it directly).

    ``total`` NaN/inf/<=0 = unknown: no fraction, no ETA, only done and speed.
    """
    known = math.isfinite(total) and total > 0
    frac = min(max(done / total, 0.0), 1.0) if known else math.nan
    rate = done / wall_s if wall_s > 0 else math.nan
    if known:
        filled = int(round(frac * bar_width))
        bar = f"[{'#' * filled}{'.' * (bar_width - filled)}] {100 * frac:3.0f}%  "
        amount = f"{_num(done)}/{_num(total)} {unit}"
        eta = (total - done) / rate if rate > 0 else math.nan
        tail = f"  ETA {_clock(eta)}"
    else:
        bar, amount, tail = "", f"{_num(done)} {unit}", f"  {_clock(wall_s)} elapsed"
    if not math.isfinite(rate):
        speed = ""
    elif unit in SIM_UNITS:
        speed = f"  {rate:,.0f}x" if rate >= 10 else f"  {rate:.2g}x"
    else:
        speed = f"  {rate:,.1f} {unit}/s"
    text = f"{label} {bar}{amount}{speed}{tail}"
    return f"{text}  {note}" if note else text


class Progress:
    """See the module docstring. ``total`` in ``unit`` (default simulated seconds)."""

    def __init__(self, total: float, label: str = "", unit: str = "sim s", *, stream=None,
                 quiet: bool | None = None, every_s: float = 0.2, log_every_s: float = 10.0):
        self.total, self.label, self.unit = float(total), label, unit
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet_from_env() if quiet is None else bool(quiet)
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every_s = every_s if self.tty else log_every_s
        self.t0 = time.monotonic()
        self.done = 0.0
        self.note = ""
        self._last = -math.inf
        self._shown = False
        self._drawn: tuple | None = None
        self._closed = False

    @property
    def wall_s(self) -> float:
        return time.monotonic() - self.t0

    def line(self) -> str:
        return format_line(self.label, self.done, self.total, self.wall_s, self.unit,
                           note=self.note)

    def update(self, done: float, note: str | None = None, force: bool = False) -> None:
        """Set the amount done (absolute, in ``unit``); redraw if due."""
        self.done = float(done)
        if note is not None:
            self.note = note
        if self.quiet:
            return
        now = time.monotonic()
        if force or now - self._last >= self.every_s:
            self._last = now
            self._draw()

    def __call__(self, done: float, total: float | None = None) -> None:
        """``progress=bar`` hook of the long runs: ``bar(done, total)``."""
        if total is not None:
            self.total = float(total)
        self.update(done)

    def _draw(self, final: bool = False) -> None:
        text = self.line()
        if self.tty:
            self.stream.write("\r\x1b[2K" + text + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()
        self._shown = not final
        self._drawn = (self.done, self.note)

    def write(self, text: str, stream=None) -> None:
        """Print ``text`` on its own line (above the bar on a terminal), even when quiet;
        to ``stream`` (e.g. sys.stdout) instead of the bar's stream if given."""
        redraw = self.tty and self._shown and not self.quiet
        if self.tty and self._shown:
            self.stream.write("\r\x1b[2K")
            self.stream.flush()
        out = stream if stream is not None else self.stream
        out.write(text + "\n")
        out.flush()
        if redraw:
            self.stream.write(self.line())
            self.stream.flush()

    def close(self, note: str | None = None, done: float | None = None) -> None:
        """The final line (once), ending with a newline; ``done``: the final amount."""
        if self._closed:
            return
        self._closed = True
        if done is not None:
            self.done = float(done)
        if note is not None:
            self.note = note
        if not self.quiet and (self.tty or self._drawn != (self.done, self.note)):
            self._draw(final=True)      # (a log already has this very line: not twice)

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        elif self._shown and self.tty:
            self.stream.write("\n")
            self.stream.flush()
