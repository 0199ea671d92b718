"""The estimator's reactions to sensor faults (issue 12, docs/hardening.md): a mixin of
:class:`~uav_prop_model.estimation.estimator.EstimatorProcessor` that turns the ROS-free
detectors of :mod:`uav_prop_model.estimation.faults` into filter actions (re-initialise, subtract an
offset, latch a pack fault, inflate the charge variance, predict over a resume gap) and the
``faults`` diagnostic. It uses the processor's state (``ekf``, ``circuit``, ``params``,
``p``, ``swap``, ``current_check``, ``_notes``, ...); nothing here is used on its own.
"""
from __future__ import annotations

import math
from dataclasses import replace

from .faults import (IMPLAUSIBLE, SIGN_FLIP, cell_count_check, full_charge_excess_v,
                      published_soc_sigma, soc_sigma_floor)
from .input_checks import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, DiagEntry
from .samples import BatterySample

NAN = math.nan


class FaultHooks:
    """Fault reactions of the estimator processor (see the module docstring)."""

    def _predicted_voltage(self, current: float) -> float:
        """The filter's terminal voltage for ``current`` now [V] (NaN if not initialised)."""
        if not self.ekf.initialized:
            return NAN
        return self.ekf.predicted_voltage_v(current)

    def _inflate_qb(self, var_c2: float) -> None:
        self.ekf.inflate_soc_variance(var_c2)

    def _swap_check(self, msg: BatterySample, r, current: float | None) -> str:
        """SwapDetector on this sample: '' | 'absent' | why it is another pack."""
        v_pred = NAN
        if r.voltage_ok and current is not None and self.ekf.initialized:
            v_pred = self._predicted_voltage(current)
        return self.swap.observe(r.voltage_v, NAN if current is None else current, v_pred,
                                 bool(msg.present), str(msg.serial_number or ""))

    def _reinit_pack(self, why: str, in_flight: bool = False) -> None:
        """Another pack (swap, hot plug, swapped while down) or a corrected current sign
        (``in_flight``: the same pack, its load seen): start the filter over from this
        sample's voltage; counted and said."""
        self.pack_reinits += 1
        self.last_reset_reason = why
        self.ekf = self._make_filter(None, in_flight)
        self._t_batt = None
        self._resume_pending = None
        self._pack_fault = ""
        self._notes.append(f"{why}: re-initialised from the voltage")

    def _pack_checks(self, msg: BatterySample, r, current: float):
        """At (re-)initialisation: a voltage offset above full charge (subtracted, said) and
        a cell-count mismatch (latched: outputs not valid). Returns the sample to use."""
        c, n = self.circuit, self.params.cells_series
        ocv_lo = r.voltage_v + max(current, 0.0) * c.r_i_ohm
        off = full_charge_excess_v(ocv_lo, c.ocv_at_soc_v(1.0), 0.05 + 0.25 * max(current, 0.0)
                                   * c.r_i_ohm)
        if off > 0.0:
            self._v_offset += off
            r = replace(r, voltage_v=r.voltage_v - off)
            ocv_lo -= off
        self._pack_fault = cell_count_check(ocv_lo, n, lambda s: c.ocv_at_soc_v(s) / n,
                                            tuple(msg.cell_voltages_v))
        return r

    def _resume_gap_s(self, t: float) -> float:
        """Time the node was down: the stamp gap to the saved state when it is on the same
        time line (0 <= gap <= wall age + 60 s), else the state file's wall-clock age."""
        stamp_s, wall_age_s = self._resume_pending
        gap = t - stamp_s
        if math.isfinite(gap) and 0.0 <= gap <= max(wall_age_s, 0.0) + 60.0:
            return gap
        return max(wall_age_s, 0.0)

    def _soc_floor(self) -> float:
        """SOC sigma the voltage calibration uncertainty leaves (faults.soc_sigma_floor)."""
        return soc_sigma_floor(self.circuit.ocv_at_soc_v, self.ekf.soc,
                               self.p["voltage_calibration_std_v"])

    def _soc_sigma(self) -> float:
        """Published SOC sigma (faults.published_soc_sigma, as tools.sigma_coverage measures)."""
        return published_soc_sigma(self.ekf, self.circuit.ocv_at_soc_v,
                                   self.p["voltage_calibration_std_v"])

    def _faults_diag(self) -> DiagEntry:
        """Sensor faults (faults.py): ERROR for a pack mismatch, WARN for a current fault,
        a voltage offset or a swap seen; each named with its numbers."""
        cc, sw = self.current_check, self.swap
        found = []
        if self._pack_fault:
            found.append(f"pack fault: {self._pack_fault}")
        if cc.fault != "ok":
            found.append(cc.last_note)
        if self._v_offset:
            found.append(f"voltage offset +{self._v_offset:.2f} V subtracted")
        if self.pack_reinits:
            found.append(f"{self.pack_reinits} pack re-initialisation(s), last: "
                         f"{self.last_reset_reason}")
        lvl = LEVEL_ERROR if self._pack_fault else LEVEL_WARN if found else LEVEL_OK
        return DiagEntry("faults", lvl, "; ".join(found) or "none", {
            "current_fault": cc.fault, "sign_flip_detections": cc.detections[SIGN_FLIP],
            "implausible_current_detections": cc.detections[IMPLAUSIBLE],
            "first_current_fault_s": cc.first_detected_s, "swaps": sw.swaps,
            "last_swap": sw.last_reason, "pack_reinits": self.pack_reinits,
            "pack_fault": self._pack_fault, "voltage_offset_v": self._v_offset,
            "soc_sigma_floor": self._soc_floor() if self.ekf.initialized else NAN})
