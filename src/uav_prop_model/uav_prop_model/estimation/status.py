"""Status of the estimator's outputs and its ``ekf`` diagnostic: what the outputs and
``/diagnostics`` say about the filter.

:func:`output_status` judges the outputs (status code, validity, notes) from the parts'
public state; :func:`ekf_diag` is the ``ekf`` entry of ``/diagnostics`` and :func:`assumptions_diag` its
``assumptions`` entry (the aircraft and the pack the run assumed, each value's source:
:mod:`uav_prop_model.assumptions`); the other entries come from the part they describe:
inputs, faults, state file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..assumptions import from_settings
from .fault_detector import FaultDetector
from .pack_filter import PackFilter
from .input_checks import LEVEL_OK, LEVEL_WARN, DiagEntry
from .inputs import EstimatorInputs
from .results import Endurance

NAN = math.nan


@dataclass
class OutputStatus:
    """The outputs' status code (Endurance.STATUS_*), validity and notes (status_text)."""
    status: int
    valid: bool
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class FilterCounts:
    """What the estimator's loop counted about the filter (the ``ekf`` diagnostic)."""
    nan_guard_hits: int
    filter_resets: int
    current_source: str
    current_from_model_samples: int


def output_status(t: float, t_valid_s: float, notes: list[str], current_source: str,
                  filt: PackFilter, inputs: EstimatorInputs,
                  faults: FaultDetector) -> OutputStatus:
    """Status code, validity and notes of the outputs at ``t`` (``t_valid_s``: the stamp of
    the last valid voltage; ``notes``: this sample's)."""
    E = Endurance   # its STATUS_* codes
    sample_notes, notes = bool(notes), list(notes)
    e, p, batt_in = filt.ekf, filt.p, inputs.batt_in
    if not e.initialized:
        return OutputStatus(E.STATUS_INITIALIZING, False,
                            notes + ["waiting for a first valid sample"])
    if filt.anchor.from_voltage and t <= filt.anchor.since_s:   # issue 27, item 2
        return OutputStatus(E.STATUS_INITIALIZING, False, notes + [
            "initialised from this voltage: one voltage is not an estimate yet"])
    if t - t_valid_s > inputs.stale_timeout_s():
        return OutputStatus(E.STATUS_STALE, False, notes + [
            f"no valid battery sample for {t - t_valid_s:.1f} s"])
    if batt_in.is_stale(inputs.arrival_s):
        return OutputStatus(E.STATUS_STALE, False, notes + [
            f"battery input stale ({batt_in.silence_s(inputs.arrival_s):.2f} s > "
            f"{batt_in.stale_factor:g} x {batt_in.period_s:.3g} s)"])
    if faults.pack_fault:
        return OutputStatus(E.STATUS_DEGRADED, False, notes + [
            f"pack fault: {faults.pack_fault}"])
    sigma = filt.soc_sigma()
    if sigma > p.max_valid_soc_std:
        if e.mismatch_held:   # widened by a model mismatch, not converging
            return OutputStatus(E.STATUS_DEGRADED, False, notes + [
                f"model mismatch: {e.mismatch_text} (peak NIS "
                f"{e.monitor.peak_nis_mean:.1f}, threshold "
                f"{filt.cfg.nis_mismatch_threshold:g}): SOC sigma {sigma:.3f} > "
                f"{p.max_valid_soc_std:g}, not valid"])
        return OutputStatus(E.STATUS_INITIALIZING, False, notes + [
            f"converging (SOC sigma {sigma:.3f})"])
    status = E.STATUS_OK
    anchor_note = filt.anchor.note(t)   # not OK until a rest voltage confirmed it
    if anchor_note:
        notes.append(anchor_note)
        status = E.STATUS_DEGRADED
    if faults.voltage_offset_v:
        notes.append(f"voltage offset +{faults.voltage_offset_v:.2f} V found (above the "
                     "full-charge OCV): subtracted, pack assumed full at that sample")
        status = E.STATUS_DEGRADED
    if e.model_mismatch:
        notes.append(f"model mismatch: {e.mismatch_text} (NIS threshold "
                     f"{filt.cfg.nis_mismatch_threshold:g}); SOC sigma inflated")
        status = E.STATUS_DEGRADED
    if current_source == "model":
        notes.append(f"current from model ({inputs.current_note or 'not measured'})"
                     + ("" if inputs.trust.trusted else
                        "; an unverified model: SOC sigma grows with its stated uncertainty"))
        status = E.STATUS_DEGRADED
    if sample_notes:
        status = E.STATUS_DEGRADED
    return OutputStatus(status, True, notes)


def ekf_diag(filt: PackFilter, counts: FilterCounts) -> DiagEntry:
    """The ``ekf`` entry of /diagnostics: SOC, innovation statistics, gate, resets, model
    mismatch, the adapted parameters and the pack."""
    e, cfg, adaptive = filt.ekf, filt.cfg, filt.adaptive
    emin = filt.covariance_min_eigenvalue()
    ekf_lvl = LEVEL_OK if e.initialized else LEVEL_WARN
    held = e.initialized and e.mismatch_held and \
        filt.soc_sigma() > filt.p.max_valid_soc_std   # what makes outputs not valid
    if counts.nan_guard_hits or e.model_mismatch or held:
        ekf_lvl = max(ekf_lvl, LEVEL_WARN)
    ekf_msg = f"SOC {e.soc:.3f} +/- {e.soc_sigma:.3f}" if e.initialized else "not initialised"
    if e.model_mismatch:
        ekf_msg += f"; model mismatch: {e.mismatch_text}"
    elif held:
        ekf_msg += (f"; model mismatch seen (peak NIS {e.monitor.peak_nis_mean:.1f}): "
                    "SOC sigma held")
    return DiagEntry("ekf", ekf_lvl, ekf_msg, {
        "soc": e.soc if e.initialized else NAN,
        "soc_std": e.soc_sigma if e.initialized else NAN,
        "innovation_v": e.innovation_v,
        "innovation_std_v": math.sqrt(e.innovation_var_v2) if e.innovation_var_v2 > 0 else NAN,
        "nis": e.nis, "gate_sigma": cfg.gate_sigma,
        "updates": e.n_updates, "gate_rejected": e.n_rejected,
        "gate_forced_accepts": e.n_forced,
        "covariance_min_eigenvalue_c2": emin,
        "filter_resets": counts.filter_resets,
        "current_source": counts.current_source or "none",
        "current_from_model_samples": counts.current_from_model_samples,
        "nis_mean": e.nis_mean, "model_mismatch": e.model_mismatch,
        "mismatch_soc_sigma": e.mismatch_soc_sigma,
        "mismatch_moved_soc": e.monitor.moved_soc,
        "consider_scale": NAN if adaptive else e.consider.scale,
        "adapt_parameters": adaptive,
        "capacity_ah": filt.capacity_ah,
        "resistance_scale": filt.resistance_scale,
        "voltage_bias_v": e.voltage_bias_v if adaptive and e.initialized else NAN,
        "measurement_noise_v": e.measurement_noise_v if adaptive
        else cfg.measurement_noise_v,
        "pack": filt.pack_text(),
    })


def assumptions_diag(filt: PackFilter) -> DiagEntry:
    """The ``assumptions`` entry of /diagnostics: the aircraft and the pack in use and where
    each value came from (parameter, aircraft file, detected, built-in default)."""
    pending = filt.cells_pending
    a = from_settings(filt.p, 0 if pending else filt.params.cells_series,
                      filt.params.capacity_ah, filt.pack_message,
                      detects_cells=pending or bool(filt.pack_message))
    return DiagEntry("assumptions", LEVEL_OK, f"aircraft {a.aircraft_line()}; pack "
                     f"{a.pack_line()}", a.values(run_only=True))
