"""The estimator's fault detector (issue 12, docs/hardening.md): the ROS-free detectors of
:mod:`.fault_checks` on the estimator's samples -- the current check, the swap detector,
a voltage offset above full charge (subtracted) and a cell-count mismatch (latched) found at
(re-)initialisation -- and the ``faults`` diagnostic.

:class:`FaultDetector` says what it found; the estimator's loop (:mod:`.estimator`) acts on
it (re-initialises the filter, uses the model current).
"""
from __future__ import annotations

import math
from dataclasses import replace

from ..params import Settings
from .fault_checks import (IMPLAUSIBLE, SIGN_FLIP, CurrentCheck, CurrentSettings,
                           CurrentVerdict, SwapDetector, cell_count_check, full_charge_excess_v)
from .input_checks import LEVEL_ERROR, LEVEL_OK, LEVEL_WARN, BatteryCheck, DiagEntry
from .samples import BatterySample

NAN = math.nan


class FaultDetector:
    """Sensor faults of the estimator's inputs (see the module docstring)."""

    def __init__(self, p: Settings):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.current_check = CurrentCheck(CurrentSettings(
            abs_tol_a=p.current_check_abs_tol_a, rel_tol=p.current_check_rel_tol,
            window_s=p.current_check_window_s, voltage_k=p.current_check_voltage_k))
        self.swap: SwapDetector | None = None     # set_pack
        self.voltage_offset_v = 0.0               # found at rest, subtracted
        self.pack_fault = ""                      # cell-count mismatch of this pack (latched)

    def set_pack(self, cells_series: int, rest_current_threshold_a: float,
                 relax_s: float = 0.0) -> None:
        """A (new) pack: the swap detector for its cell count (``relax_s``: the slow RC
        pair's time constant, a rise at rest that soon after a load is relaxation)."""
        self.swap = SwapDetector(cells_series, rest_current_threshold_a,
                                 self.p.swap_step_v_per_cell, k_sigma=self.p.gate_sigma,
                                 relax_s=relax_s)

    def reset(self) -> None:
        """Start over (the estimator's fresh state)."""
        self.voltage_offset_v = 0.0
        self.pack_fault = ""
        self.current_check.reset()

    def clear_pack_fault(self) -> None:
        """Another pack: its cell count is judged again at its initialisation."""
        self.pack_fault = ""

    def check_current(self, t: float, voltage_v: float, current_a: float,
                      model_current_a: float | None, model_power_w: float | None,
                      arbiter=None) -> CurrentVerdict:
        """CurrentCheck on this sample (fault_checks.CurrentCheck.observe; ``arbiter``:
        the filter's voltage innovation of a current and its variance, PackFilter.arbiter)."""
        return self.current_check.observe(t, voltage_v, current_a, model_current_a,
                                          model_power_w, arbiter)

    @property
    def current_note(self) -> str:
        """The current check's last fault note ('' before the first)."""
        return self.current_check.last_note

    def corrected(self, r: BatteryCheck) -> BatteryCheck:
        """The checked sample with the voltage offset found so far subtracted."""
        if self.voltage_offset_v and r.voltage_ok:
            return replace(r, voltage_v=r.voltage_v - self.voltage_offset_v)
        return r

    @property
    def pack_serial(self) -> str:
        """The battery's serial number ('' when the monitor gives none)."""
        return self.swap.serial_number

    def swap_check(self, msg: BatterySample, r: BatteryCheck, current: float | None,
                   filt) -> str:
        """SwapDetector on this sample against the filter's prediction for this current and
        its sigma (``filt``: PackFilter.prediction), a step as large as the gate rejects
        (``gate_sigma``): '' | 'absent' | why it is another pack."""
        self.swap.k_sigma = self.p.gate_sigma     # (changeable at runtime)
        v_pred, std = filt.prediction(current) if r.voltage_ok and current is not None \
            else (NAN, NAN)
        return self.swap.observe(r.voltage_v, NAN if current is None else current,
                                 v_pred, bool(msg.present), str(msg.serial_number or ""),
                                 std, msg.stamp_s)

    def pack_checks(self, msg: BatterySample, r: BatteryCheck, current: float, circuit,
                    cells_series: int) -> BatteryCheck:
        """At (re-)initialisation: a voltage offset above full charge (subtracted, said) and
        a cell-count mismatch (latched: outputs not valid). Returns the sample to use."""
        c, n = circuit, cells_series
        ocv_lo = r.voltage_v + max(current, 0.0) * c.r_i_ohm
        off = full_charge_excess_v(ocv_lo, c.ocv_at_soc_v(1.0), 0.05 + 0.25 * max(current, 0.0)
                                   * c.r_i_ohm)
        if off > 0.0:
            self.voltage_offset_v += off
            r = replace(r, voltage_v=r.voltage_v - off)
            ocv_lo -= off
        self.pack_fault = cell_count_check(ocv_lo, n, lambda s: c.ocv_at_soc_v(s) / n,
                                           tuple(msg.cell_voltages_v))
        return r

    def false_alarms(self) -> int:
        """Faults declared so far (current faults, pack fault, voltage offset)."""
        return sum(self.current_check.detections.values()) + bool(self.pack_fault) + \
            bool(self.voltage_offset_v)

    def diag(self, pack_reinits: int, last_reset_reason: str, soc_floor: float,
             calibration: str = "") -> DiagEntry:
        """Sensor faults (fault_checks.py): ERROR for a pack mismatch, WARN for a current fault,
        a voltage offset, a calibration fault the filter's data contradict (``calibration``:
        the adaptive filter's calibration check, filters.calibration: capacity against the
        nameplate, a voltage drift) or a swap seen; each named with its numbers."""
        cc, sw = self.current_check, self.swap
        found = []
        if self.pack_fault:
            found.append(f"pack fault: {self.pack_fault}")
        if cc.fault != "ok":
            found.append(cc.last_note)
        if self.voltage_offset_v:
            found.append(f"voltage offset +{self.voltage_offset_v:.2f} V subtracted")
        if calibration:
            found.append(calibration)
        if pack_reinits:
            found.append(f"{pack_reinits} pack re-initialisation(s), last: "
                         f"{last_reset_reason}")
        lvl = LEVEL_ERROR if self.pack_fault else LEVEL_WARN if found else LEVEL_OK
        return DiagEntry("faults", lvl, "; ".join(found) or "none", {
            "current_fault": cc.fault, "sign_flip_detections": cc.detections[SIGN_FLIP],
            "implausible_current_detections": cc.detections[IMPLAUSIBLE],
            "first_current_fault_s": cc.first_detected_s, "swaps": sw.swaps,
            "last_swap": sw.last_reason, "pack_reinits": pack_reinits,
            "pack_fault": self.pack_fault, "voltage_offset_v": self.voltage_offset_v,
            "soc_sigma_floor": soc_floor, "calibration_fault": calibration})
