"""Status text and diagnostics of the estimator: what the outputs and ``/diagnostics`` say.

A part of :class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` (a mixin: it uses
the processor's filter, parameters and inputs); tested through the processor.
"""
from __future__ import annotations

import math

from .input_checks import (DUPLICATE, JUMP_BACK, JUMP_FORWARD, LEVEL_ERROR, LEVEL_OK,
                            LEVEL_STALE, LEVEL_WARN, OUT_OF_ORDER, DiagEntry)
from .results import Endurance


NAN = math.nan


class EstimatorStatus:
    """Status code, validity and status text of the outputs, and the ``/diagnostics`` entries."""

    def diagnostics(self, now_s: float) -> list[DiagEntry]:
        """Input rates/staleness, EKF innovation statistics and rejections, resets, state."""
        out = []
        for mon, what in ((self.batt_in, "battery input"), (self.prop_in, "propulsion input")):
            if mon is self.prop_in and not mon.received:   # battery-only: nothing is missing
                out.append(DiagEntry(what, LEVEL_OK, "none received: battery-only, power from "
                                     "the measured V x I", mon.summary(now_s)))
                continue
            stale = mon.is_stale(now_s)
            lvl = LEVEL_STALE if stale else (LEVEL_WARN if mon.last_reason and
                                             mon.rejected > 0 and not mon.accepted
                                             else LEVEL_OK)
            msg = (f"silent {mon.silence_s(now_s):.2f} s (> {mon.stale_factor:g} x "
                   f"{mon.period_s:.3g} s)" if stale else f"{mon.rate_hz():.1f} Hz")
            out.append(DiagEntry(what, lvl, msg, mon.summary(now_s)))
        e = self.ekf
        st = self.batt_stamps.counts
        emin = self.covariance_min_eigenvalue()
        ekf_lvl = LEVEL_OK if e.initialized else LEVEL_WARN
        held = e.initialized and e.mismatch_held and \
            self._soc_sigma() > self.p["max_valid_soc_std"]   # what makes outputs not valid
        if self.nan_guard_hits or e.model_mismatch or held:
            ekf_lvl = max(ekf_lvl, LEVEL_WARN)
        ekf_msg = f"SOC {e.soc:.3f} +/- {e.soc_sigma:.3f}" if e.initialized else "not initialised"
        if e.model_mismatch:
            ekf_msg += f"; model mismatch: {e.mismatch_text}"
        elif held:
            ekf_msg += (f"; model mismatch seen (peak NIS {e.monitor.peak_nis_mean:.1f}): "
                        "SOC sigma held")
        out.append(DiagEntry("ekf", ekf_lvl, ekf_msg, {
                                 "soc": e.soc if e.initialized else NAN,
                                 "soc_std": e.soc_sigma if e.initialized else NAN,
                                 "innovation_v": e.innovation_v,
                                 "innovation_std_v": math.sqrt(e.innovation_var_v2)
                                 if e.innovation_var_v2 > 0 else NAN,
                                 "nis": e.nis, "gate_sigma": self.cfg.gate_sigma,
                                 "updates": e.n_updates, "gate_rejected": e.n_rejected,
                                 "gate_forced_accepts": e.n_forced,
                                 "covariance_min_eigenvalue_c2": emin,
                                 "filter_resets": self.filter_resets,
                                 "current_source": self._source or "none",
                                 "current_from_model_samples": self.current_fallbacks,
                                 "nis_mean": e.nis_mean, "model_mismatch": e.model_mismatch,
                                 "mismatch_soc_sigma": e.mismatch_soc_sigma,
                                 "mismatch_moved_soc": e.monitor.moved_soc,
                                 "consider_scale": NAN if self.adaptive else e.consider.scale,
                                 "adapt_parameters": self.adaptive,
                                 "capacity_ah": self.capacity_ah,
                                 "resistance_scale": self.resistance_scale,
                                 "voltage_bias_v": e.voltage_bias_v if self.adaptive and
                                 e.initialized else NAN,
                                 "measurement_noise_v": e.measurement_noise_v if self.adaptive
                                 else self.cfg.measurement_noise_v,
                                 "pack": f"{self.params.cells_series}S "
                                         f"{self.params.capacity_ah:g} Ah "
                                         f"{self.p['pack_chemistry']}"
                                         + (f" ({self.pack_message})" if self.pack_message
                                            else ""),
                             }))
        out.append(self._faults_diag())
        t_lvl = LEVEL_WARN if self.resets or st[OUT_OF_ORDER] or st[DUPLICATE] else LEVEL_OK
        t_msg = f"{self.resets} resets" + (f" (last: {self.last_reset_reason})"
                                           if self.last_reset_reason else "")
        if self.internal_errors:
            t_lvl = LEVEL_ERROR
            t_msg = f"{self.internal_errors} internal error(s) (a bug: please report); " + t_msg
        off = self.stamp_offset_s
        if math.isfinite(off) and abs(off) > self.p["stamp_clock_tolerance_s"]:
            t_lvl = LEVEL_WARN
            t_msg = (f"stamps differ from the node clock by {off:+.1f} s (bag without --clock, "
                     "use_sim_time without /clock, or unsynchronised clocks); staleness is "
                     "judged on arrival; " + t_msg)
        out.append(DiagEntry("time", t_lvl, t_msg, {
                                 "duplicate_stamps": st[DUPLICATE],
                                 "out_of_order_stamps": st[OUT_OF_ORDER],
                                 "time_jumps_back": st[JUMP_BACK],
                                 "time_jumps_forward": st[JUMP_FORWARD],
                                 "resets": self.resets,
                                 "internal_errors": self.internal_errors,
                                 "stamp_minus_clock_s": off,
                                 "stamp_clock_mismatches": self.stamp_offset_reports,
                             }))
        s_lvl = LEVEL_ERROR if self.state_save_failures else LEVEL_OK
        out.append(DiagEntry("state_file", s_lvl, self.state_message or
                             (self.p["state_file"] or "persistence off"), {
                                 "state_file": self.p["state_file"], "resumed": self.resumed,
                                 "saves": self.state_saves,
                                 "save_failures": self.state_save_failures}))
        return out

    def _status(self, t: float) -> tuple[int, bool, list[str]]:
        E = Endurance   # its STATUS_* codes
        notes = list(self._notes)
        if not self.ekf.initialized:
            return E.STATUS_INITIALIZING, False, notes + ["waiting for a first valid sample"]
        if t - self._t_valid > self._stale_timeout_s():
            return E.STATUS_STALE, False, notes + [
                f"no valid battery sample for {t - self._t_valid:.1f} s"]
        if self.batt_in.is_stale(self._arrival):
            return E.STATUS_STALE, False, notes + [
                f"battery input stale ({self.batt_in.silence_s(self._arrival):.2f} s > "
                f"{self.batt_in.stale_factor:g} x {self.batt_in.period_s:.3g} s)"]
        if self._pack_fault:
            return E.STATUS_DEGRADED, False, notes + [f"pack fault: {self._pack_fault}"]
        sigma = self._soc_sigma()
        if sigma > self.p["max_valid_soc_std"]:
            if self.ekf.mismatch_held:   # widened by a model mismatch, not converging
                return E.STATUS_DEGRADED, False, notes + [
                    f"model mismatch: {self.ekf.mismatch_text} (peak NIS "
                    f"{self.ekf.monitor.peak_nis_mean:.1f}, threshold "
                    f"{self.cfg.nis_mismatch_threshold:g}): SOC sigma {sigma:.3f} > "
                    f"{self.p['max_valid_soc_std']:g}, not valid"]
            return E.STATUS_INITIALIZING, False, notes + [
                f"converging (SOC sigma {sigma:.3f})"]
        status = E.STATUS_OK
        if self._v_offset:
            notes.append(f"voltage offset +{self._v_offset:.2f} V found (above the full-charge "
                         "OCV): subtracted, pack assumed full at that sample")
            status = E.STATUS_DEGRADED
        if self.ekf.model_mismatch:
            notes.append(f"model mismatch: {self.ekf.mismatch_text} (NIS threshold "
                         f"{self.cfg.nis_mismatch_threshold:g}); SOC sigma inflated")
            status = E.STATUS_DEGRADED
        if self._source == "model":
            notes.append(f"current from model ({self._current_note or 'not measured'})")
            status = E.STATUS_DEGRADED
        if self._notes:
            status = E.STATUS_DEGRADED
        return status, True, notes
