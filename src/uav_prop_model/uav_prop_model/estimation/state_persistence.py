"""The estimator's state file part: periodic atomic save, load at start-up, the pending
resume (predicted over the downtime by the estimator's loop) and the ``state_file``
diagnostic. The file format and its checks are :mod:`.state_file`'s; the snapshot is the
filter part's (:meth:`.pack_filter.PackFilter.get_state` / ``set_state``).
"""
from __future__ import annotations

import math
from typing import Callable

from ..params import Settings
from .input_checks import LEVEL_ERROR, LEVEL_OK, DiagEntry
from .state_file import Snapshot, load_state, save_state


class StatePersistence:
    """The state file: periodic save, load and the resume pending at start-up."""

    def __init__(self, p: Settings, wall_clock: Callable[[], float]):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.wall_clock = wall_clock
        self.saves = 0
        self.save_failures = 0
        self.message = ""
        self.resumed = False
        # (stamp_s, wall age s, the saved time line's stamp seconds per wall second)
        self._resume_pending: tuple[float, float, float] | None = None
        self._t_saved = -math.inf
        self._last_save: tuple[float, float] | None = None   # (stamp_s, wall_s)
        self.time_line_rate = 1.0     # stamp seconds per wall second, measured between saves

    @property
    def resume_pending(self) -> bool:
        """A resumed state waits for its first sample (predicted over the downtime)."""
        return self._resume_pending is not None

    def restart_time_line(self) -> None:
        """Stamps restart: save on the new time line."""
        self._t_saved = -math.inf

    def maybe_save(self, t: float, snapshot: Callable[[], Snapshot | None]) -> None:
        """Every state_save_period_s (stamp ``t``) the filter's ``snapshot()``, atomically."""
        if not self.p.state_file or t - self._t_saved < self.p.state_save_period_s:
            return
        self._t_saved = t
        snap = snapshot()
        if snap is None:
            return
        wall = self.wall_clock()
        self._measure_rate(t, wall)
        snap.extra["time_line_rate"] = self.time_line_rate
        try:
            save_state(self.p.state_file, snap, wall)
            self.saves += 1
        except OSError as exc:
            self.save_failures += 1
            self.message = f"saving {self.p.state_file} failed: {exc}"

    def _measure_rate(self, t: float, wall: float) -> None:
        """The stamps' rate against the wall clock (a sim at 10x: 10), over >= 1 s of wall
        time: what the downtime of a resume is checked against."""
        if self._last_save is None:
            self._last_save = (t, wall)
            return
        dt, dw = t - self._last_save[0], wall - self._last_save[1]
        if dw >= 1.0:
            if 0.0 < dt and math.isfinite(dt):
                self.time_line_rate = dt / dw
            self._last_save = (t, wall)

    def load(self, cfg_hash: str, n_states: int, adaptive: bool) -> Snapshot | None:
        """The saved state for this configuration and filter, or None (the message says why)."""
        snap, why = load_state(self.p.state_file, cfg_hash, self.p.state_max_age_s,
                               self.wall_clock())
        if snap is None:
            self.message = why
            return None
        if len(snap.x) != n_states:
            self.message = (f"state file {self.p.state_file} holds {len(snap.x)} "
                            f"states, this filter has {n_states} (adapt_parameters "
                            f"{adaptive}): ignored")
            return None
        return snap

    def resumed_from(self, snap: Snapshot, why: str) -> None:
        """The filter took ``snap``: the first sample predicts over the downtime; ``why``:
        the fixed filter's uncertainty was not restored."""
        rate = snap.extra.get("time_line_rate", 1.0)
        rate = float(rate) if isinstance(rate, (int, float)) and 0.0 < rate < 1e4 else 1.0
        self._resume_pending = (float(snap.stamp_s), self.wall_clock() - snap.saved_wall_s,
                                rate)
        self.resumed = True
        self.message = (f"resumed from {self.p.state_file}: SOC {snap.soc:.3f}, "
                        f"saved {self.wall_clock() - snap.saved_wall_s:.0f} s ago")
        if why:
            self.message += f"; {why}: SOC sigma from the filter covariance only"

    def malformed(self, exc: Exception) -> None:
        """A malformed state file never stops a start: ignored, said."""
        self._resume_pending, self.resumed = None, False
        self.message = (f"state file {self.p.state_file} is malformed "
                        f"({type(exc).__name__}: {exc}): ignored")

    def cancel_resume(self) -> None:
        """Another pack: the resumed state's downtime no longer applies."""
        self._resume_pending = None

    def drop_resume(self, why: str) -> None:
        """The resumed state is not this pack's: dropped, said."""
        self.resumed, self._resume_pending = False, None
        self.message += f"; dropped: {why}"

    def take_resume_gap_s(self, t: float) -> float:
        """Time the node was down (the resume is then done): the stamp gap to the saved state
        when it is on the same time line (0 <= gap <= 1.5 x the saved time line's rate x the
        wall age + 60 s: a sim at 10x is down 10x its wall age), else the state file's
        wall-clock age times that rate."""
        stamp_s, wall_age_s, rate = self._resume_pending
        self._resume_pending = None
        gap, wall_age_s, rate = t - stamp_s, max(wall_age_s, 0.0), max(rate, 1.0)
        if math.isfinite(gap) and 0.0 <= gap <= 1.5 * rate * wall_age_s + 60.0:
            return gap
        return rate * wall_age_s

    def diag(self) -> DiagEntry:
        s_lvl = LEVEL_ERROR if self.save_failures else LEVEL_OK
        return DiagEntry("state_file", s_lvl, self.message or
                         (self.p.state_file or "persistence off"), {
                             "state_file": self.p.state_file, "resumed": self.resumed,
                             "saves": self.saves, "save_failures": self.save_failures})
