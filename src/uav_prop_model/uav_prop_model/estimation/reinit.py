"""A (re-)initialisation is a beginning, not an answer (issue 27, item 2).

:class:`Anchor` -- what the filter's SOC rests on since its last initialisation: a rest
voltage, ``initial_soc``, the state file, or a *loaded* voltage. A loaded voltage gives the
SOC only through the circuit's sag (OCV = V + I R_DC + the RC pairs), whose error
(``load_model_sigma_rel`` of the sag: temperature, diffusion the circuit does not have) is
systematic, not the white noise the filter's updates average: every later loaded voltage
repeats it. So while the SOC rests on loaded voltages the published sigma holds that error
through the OCV slope, ``load_model_sigma_rel x sag / (dOCV/dSOC)`` at the operating point
now, and the status is not OK; a rest voltage whose remaining polarisation is within the
voltage calibration earns the anchor back (the SOC is then an OCV's).

:class:`Restarts` -- the estimator's re-initialisations (a mixin of
:class:`.estimator.EstimatorProcessor`, moved out of it): reset, resume, another pack or a
corrected current sign (started over from the voltage: a loaded anchor), the guard, a gate
rejection after a resume.
"""
from __future__ import annotations

import math

from .pack_health import HISTORY_SECTION
from .state_file import saved_section

REST = "rest voltage"
LOADED = "loaded voltage"
GIVEN = "initial_soc"
STATE = "state file"


class Anchor:
    """What the SOC rests on (see the module docstring)."""

    def __init__(self):
        self.kind = ""          # '' (not initialised) | REST | LOADED | GIVEN | STATE
        self.why = ""           # the event that started it (a swap, a restart, ...)
        self.since_s = math.nan
        self.pending_why = "start"

    def started(self, kind: str, t_s: float) -> None:
        """The filter was initialised (``kind``), after the pending event."""
        self.kind, self.why, self.since_s = kind, self.pending_why, t_s
        self.pending_why = "start"

    @property
    def loaded(self) -> bool:
        return self.kind == LOADED

    @staticmethod
    def sag_v(circuit, charges, soc: float, current_a: float) -> float:
        """|What the circuit puts between the OCV and the terminal voltage| [V] of the
        configured circuit: |I| R_DC at ``soc``, or the RC pairs' polarisation (after a load
        drop) when larger."""
        vcp, vcs = circuit.branch_voltages_v(charges)
        i = abs(current_a) if math.isfinite(current_a) else 0.0
        return max(i * circuit.dc_resistance_ohm(soc), abs(vcp + vcs))

    def floor(self, circuit, charges, soc: float, current_a: float, rel: float) -> float:
        """The SOC sigma a loaded anchor leaves (0 otherwise): rel x sag / dOCV/dSOC."""
        if not self.loaded:
            return 0.0
        slope = circuit.ocv_slope_v(min(max(soc, 0.02), 0.98))
        sag = rel * self.sag_v(circuit, charges, soc, current_a)
        return min(sag / slope, 0.5) if slope > 0.0 else 0.5

    def maybe_earned(self, circuit, charges, soc: float, current_a: float, rel: float,
                     rest_current_a: float, calibration_v: float) -> bool:
        """A rested sample whose remaining polarisation's error (rel x sag) is within the
        voltage calibration: the SOC is an OCV's again (REST); True when it happened now."""
        if not self.loaded or not abs(current_a) < rest_current_a:
            return False
        if rel * self.sag_v(circuit, charges, soc, current_a) > calibration_v:
            return False
        self.kind = REST
        return True

    def note(self, t_s: float) -> str:
        """'' or what the status says while the SOC rests on loaded voltages."""
        if not self.loaded:
            return ""
        return (f"SOC from the voltage under load for {t_s - self.since_s:.0f} s "
                f"({self.why}): not confirmed at rest, the sag's error in the sigma")


class Restarts:
    """The estimator's re-initialisations (a mixin: see the module docstring)."""

    def reset(self, reason: str) -> None:
        """Start over (time jumped back, or the filter became unusable); counted, said."""
        self.resets += 1
        self.last_reset_reason = reason
        self.state.restart_time_line()
        self._fresh_state()
        self.filter.anchor.pending_why = reason
        self.inputs.restart()

    def _resume(self) -> None:
        f = self.filter
        self.terms.resume(saved_section(self.p.state_file, "aircraft_terms"))
        self.history.resume(saved_section(self.p.state_file, HISTORY_SECTION))
        snap = self.state.load(f.cfg_hash, f.n_states, f.adaptive)
        if snap is None:
            return
        why = f.set_state(snap)
        self.outputs.restore_power(snap.extra.get("power", {}))
        self.state.resumed_from(snap, why)

    def _reinit_pack(self, why: str, in_flight: bool = False) -> None:
        """Another pack (swap, hot plug, swapped while down): start the filter over from this
        sample's voltage; counted and said."""
        self.pack_reinits += 1
        self._restart_filter(why, in_flight, f"{why}: re-initialised from the voltage")
        self.state.cancel_resume()
        self.faults.clear_pack_fault()

    def _restart_filter(self, why: str, in_flight: bool, note: str) -> None:
        """A new filter from the next voltage (PackFilter.restart); the reason kept, said."""
        self.last_reset_reason = why
        self.filter.restart(in_flight, why)
        self._t_batt = None
        self._notes.append(note)

    def _guard(self) -> None:
        """A filter whose state or covariance broke (PackFilter.broken) starts over."""
        why = self.filter.broken()
        if why:
            self.nan_guard_hits += 1
            self.filter_resets += 1
            self._restart_filter(why, True, f"EKF re-initialised ({why})")

    def _gate_rejected(self, voltage_v: float, v_pred: float, after_resume: bool) -> None:
        """The Mahalanobis gate rejected this voltage (``v_pred`` predicted): after a resume
        the pack was swapped while down (re-initialised), else said and not valid."""
        if after_resume:
            self._reinit_pack(f"first sample after the resume ({voltage_v:.2f} V vs "
                              f"{v_pred:.2f} V predicted) rejected by the gate: "
                              "pack swapped while down?")
        else:
            self._notes.append(f"voltage {voltage_v:.2f} V rejected by the "
                               f"Mahalanobis gate (NIS {self.filter.ekf.nis:.3g})")
            self._input_bad = True
