"""The estimator's state file: snapshot, periodic atomic save, resume at start-up
(predicted over the downtime, gated, a pack swapped while down detected).

A part of :class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` (a mixin: it uses
the processor's filter, parameters and inputs); tested through the processor.
"""
from __future__ import annotations

import math

from ..filters.adaptive import AdaptiveBatteryEKF
from .state_file import Snapshot, load_state, save_state


NAN = math.nan


class EstimatorPersistence:
    """The state file: snapshot, periodic atomic save, resume at start-up."""

    def snapshot(self) -> Snapshot | None:
        e = self.ekf
        if not e.initialized:
            return None
        x, P = e.state.tolist(), e.covariance.tolist()   # N_STATES (STATE_NAMES) and P
        return Snapshot(self._cfg_hash, self._t_batt if self._t_batt is not None else NAN,
                        e.soc, x, P,
                        adapted={"capacity_ah": self.capacity_ah,
                                 "capacity_scale": self.capacity_ah / self._capacity_nominal_ah,
                                 "resistance_scale": self.resistance_scale},
                        extra={"power": self.power.state(), "updates": e.n_updates,
                               "rejected": e.n_rejected,
                               **({} if self.adaptive else
                                  {"uncertainty": e.uncertainty_state()})})

    def _maybe_save(self, t: float) -> None:
        if not self.p["state_file"] or t - self._t_saved < self.p["state_save_period_s"]:
            return
        self._t_saved = t
        snap = self.snapshot()
        if snap is None:
            return
        try:
            save_state(self.p["state_file"], snap, self.wall_clock())
            self.state_saves += 1
        except OSError as exc:
            self.state_save_failures += 1
            self.state_message = f"saving {self.p['state_file']} failed: {exc}"

    def _resume(self) -> None:
        snap, why = load_state(self.p["state_file"], self._cfg_hash,
                               self.p["state_max_age_s"], self.wall_clock())
        if snap is None:
            self.state_message = why
            return
        n = AdaptiveBatteryEKF.N_STATES if self.adaptive else 3
        if len(snap.x) != n:
            self.state_message = (f"state file {self.p['state_file']} holds {len(snap.x)} "
                                  f"states, this filter has {n} (adapt_parameters "
                                  f"{self.adaptive}): ignored")
            return
        if self.adaptive:
            ad = snap.adapted
            x = list(snap.x)
            x[3] = float(ad.get("capacity_scale", x[3]))
            x[4] = float(ad.get("resistance_scale", x[4]))
            self.ekf.set_state(x, snap.P)
        else:
            self.ekf.set_state(snap.x, snap.P)
            why = self.ekf.restore_uncertainty(snap.extra.get("uncertainty"))
        self.power.restore(snap.extra.get("power", {}), 0.0)
        self._resume_pending = (float(snap.stamp_s), self.wall_clock() - snap.saved_wall_s)
        self.resumed = True
        self.state_message = (f"resumed from {self.p['state_file']}: SOC {snap.soc:.3f}, "
                              f"saved {self.wall_clock() - snap.saved_wall_s:.0f} s ago")
        if not self.adaptive and why:
            self.state_message += f"; {why}: SOC sigma from the filter covariance only"
