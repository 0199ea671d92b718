"""Battery-sensor fault detection, ROS-free (docs/hardening.md, "Sensor faults").

Plain floats in, verdicts out; the estimator's part :class:`.fault_detector.FaultDetector` runs
them on each battery sample (the SOC sigma functions: :class:`.pack_filter.PackFilter`) and
the estimator's loop reacts (current source, re-initialisation, status).

* :class:`CurrentCheck` -- is the measured discharge current plausible?
  Against the propulsion model (when its prediction is fresh and the model predicts a real
  load): the measured current and V x I vs the predicted current and power, within
  ``max(abs_tol_a, rel_tol x |I_model|)``; a measured current that matches *minus* the model
  is a **sign flip**, one that matches neither is **implausible** (stuck at 0 A, wrong
  scale, dead sensor) -- but only when the independent measurement, the voltage, says so
  (issue 23: a model may be wrong, a payload unmodelled): the filter's predicted terminal
  voltage with the measured current must miss the measured voltage by ``voltage_k`` sigma
  (squared-error difference > voltage_k^2 x the innovation variance) more than with the
  alternative (the model's current, or -I). A stuck current while the pack sags under load
  is contradicted by the voltage; a real payload step is confirmed by it. Without the
  filter's prediction (not initialised) no current fault is found against the model.
  Without the model: a "charging" current sustained for
  ``sag_window_s`` while the voltage fell (a UAV in flight never charges; a charger raises
  the voltage or holds it) is a sign flip. Evidence must persist for ``window_s`` before a fault
  is declared and for ``window_s`` of agreement before it is cleared (no flapping).
* :class:`SwapDetector` -- battery swap / hot plug: ``present`` False -> True after it was
  True, a change of ``serial_number``, or a step of the voltage against the filter's
  prediction (beyond ``k_sigma`` of its sigma) that the current's change cannot explain.
* :func:`cell_count_check` -- a voltage (plus I R_i) that is below the configured pack's empty
  voltage per cell but a plausible charged voltage for fewer cells (3S in a 4S
  configuration), or a ``cell_voltage`` array of another length.
* :func:`full_charge_excess_v` -- a voltage (plus I R_i) above the pack's full-charge OCV is
  not a state of charge, it is a sensor offset (a LiPo cannot hold more than full): the
  excess is a lower bound of the voltage bias.
* :func:`soc_sigma_floor` -- the SOC uncertainty a voltage calibration uncertainty
  ``sigma_v`` leaves (sigma_v / dOCV/dSOC): a bias below the full-charge OCV is not
  observable from the voltage alone, so the published sigma must cover it.
* :func:`published_soc_sigma` -- the SOC sigma the estimator node publishes: the filter's own
  combined with that floor (one function for the node and for ``bench.sigma_coverage``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .weak_pack_check import knee_soc_sigma

__all__ = ["CurrentSettings", "CurrentVerdict", "CurrentCheck", "SwapDetector",
           "cell_count_check", "full_charge_excess_v", "soc_sigma_floor",
           "published_soc_sigma", "OK", "SIGN_FLIP", "IMPLAUSIBLE"]

OK = "ok"
SIGN_FLIP = "current sign flipped"
IMPLAUSIBLE = "current sensor implausible"


@dataclass(frozen=True)
class CurrentSettings:
    abs_tol_a: float = 3.0          # measured vs model current agreement, absolute part
    rel_tol: float = 0.5            # ... and relative to the model current
    min_model_current_a: float = 2.0  # model below this (idle, landed): no comparison
    window_s: float = 2.0           # evidence must persist this long (declare and clear)
    charge_current_a: float = 1.0   # model-free: "charging" harder than this for
    sag_window_s: float = 60.0      # this long while the voltage fell by more than
    sag_v: float = 0.005            # this (window means of its first and last tenth)
    voltage_k: float = 2.0          # the voltage must prefer the alternative current by this


@dataclass(frozen=True)
class CurrentVerdict:
    fault: str            # OK | SIGN_FLIP | IMPLAUSIBLE (declared, after the window)
    current_a: float      # the current to use (discharge positive); NaN = use the model
    note: str = ""        # what was found, with the numbers
    new: bool = False     # declared with this sample
    suspect: str = ""     # not (yet) declared, but this sample disagrees: why


class CurrentCheck:
    """Persistent plausibility of the measured discharge current (model sign: + discharging)."""

    def __init__(self, settings: CurrentSettings = CurrentSettings()):
        self.s = settings
        self.fault = OK
        self.detections = {SIGN_FLIP: 0, IMPLAUSIBLE: 0}
        self.first_detected_s = math.nan
        self.last_note = ""
        self._evidence = OK
        self._since = math.nan
        self._hist: list[list] = []     # 1 s bins [t0, sum V, n, max I] (model-free test)
        self._run = [0, 0]          # samples of the present evidence, confirmed by the voltage
        self._agrees = False        # this sample's current matched the model's as measured

    @property
    def quiet(self) -> bool:
        """No current fault declared and none suspected now."""
        return self.fault == OK and self._evidence == OK

    def reset(self) -> None:
        self.fault, self._evidence, self._since = OK, OK, math.nan
        self._run = [0, 0]          # samples of the present evidence, confirmed by the voltage
        self._agrees = False
        self._hist.clear()

    def _voltage_says(self, i: float, i_alt: float, arbiter) -> int:
        """+1: the voltage (``arbiter`` = (innovation of a current [V], its variance
        [V^2])) fits ``i_alt`` better than the measured ``i`` by voltage_k sigma (squared
        errors' difference > voltage_k^2 x variance), -1: ``i`` better by as much, 0:
        undecided (or no arbiter)."""
        if arbiter is None or not arbiter[1] > 0.0:
            return 0
        err_of, var = arbiter
        e_i, e_alt = err_of(i), err_of(i_alt)
        d = (e_i * e_i - e_alt * e_alt) / var
        k2 = self.s.voltage_k ** 2
        return 1 if d > k2 else -1 if d < -k2 else 0

    def _against_model(self, kind: str, what: str, i: float, i_alt: float, arbiter
                       ) -> tuple[str, str, bool]:
        """A disagreement with the model (``kind``): evidence only when the voltage confirms
        it (a run starts) or, undecided, while a run of it goes on; else OK."""
        says = self._voltage_says(i, i_alt, arbiter)
        if says > 0:
            return kind, what + ", confirmed by the voltage", True
        if says == 0 and self._evidence == kind:
            return kind, what + ", the voltage undecided", False
        return OK, what + ", not confirmed by the voltage", False

    def _classify(self, t: float, v: float, i: float, i_model: float | None,
                  p_model: float | None, arbiter=None) -> tuple[str, str, bool]:
        s = self.s
        self._agrees = False
        if i_model is not None and math.isfinite(i_model) and abs(i_model) >= \
                s.min_model_current_a:
            tol = max(s.abs_tol_a, s.rel_tol * abs(i_model))
            r, rf = i - i_model, -i - i_model
            p_txt, p_ok = "", True
            if p_model is not None and math.isfinite(p_model) and math.isfinite(v):
                # V x I vs the predicted battery power: the same tolerance in watts
                p_txt = f", V x I {v * i:.0f} W vs {p_model:.0f} W"
                p_ok = abs(v * i - p_model) <= tol * v
            what = f"measured {i:.2f} A vs model {i_model:.2f} A (tol {tol:.1f} A{p_txt})"
            self._agrees = abs(r) <= tol and p_ok
            if self._agrees:
                return OK, what, False
            if abs(rf) <= tol and abs(i) >= s.min_model_current_a:
                return self._against_model(SIGN_FLIP, what, i, -i, arbiter)
            return self._against_model(IMPLAUSIBLE, what, i, i_model, arbiter)
        # no usable model prediction: the sign against the voltage. One-second bins
        # [t0, sum V, n, max I]; "charging" in every bin of sag_window_s while the mean
        # voltage of the last bins fell below that of the first by sag_v: a charger raises
        # the voltage (or holds it, constant-voltage phase), a discharge read with the
        # wrong sign lowers it.
        h = self._hist
        if not h or t - h[-1][0] >= 1.0 or t < h[-1][0]:
            h.append([t, 0.0, 0, -math.inf])
        b = h[-1]
        b[1] += v
        b[2] += 1
        b[3] = max(b[3], i)
        while t - h[0][0] > s.sag_window_s:
            h.pop(0)
        if i >= -s.charge_current_a:
            return OK, "no model reference", False
        k = max(1, len(h) // 10)
        if len(h) >= 10 and t - h[0][0] >= 0.9 * s.sag_window_s and \
                max(x[3] for x in h) < -s.charge_current_a:
            v0 = sum(x[1] for x in h[:k]) / sum(x[2] for x in h[:k])
            v1 = sum(x[1] for x in h[-k:]) / sum(x[2] for x in h[-k:])
            if v1 < v0 - s.sag_v:
                return SIGN_FLIP, (f"measured 'charging' {-i:.2f} A for {t - h[0][0]:.0f} s "
                                   f"while the voltage fell {v0 - v1:.3f} V (no model)"), True
        return self._evidence, "no model reference", True

    def observe(self, t: float, voltage_v: float, current_a: float,
                model_current_a: float | None = None, model_power_w: float | None = None,
                arbiter=None) -> CurrentVerdict:
        """One sample (``current_a`` = measured discharge current, finite; ``arbiter`` =
        (the filter's voltage innovation for a current, callable [V], its variance [V^2]),
        None when the filter cannot say)."""
        ev, what, confirmed = self._classify(t, voltage_v, current_a, model_current_a,
                                             model_power_w, arbiter)
        if ev != self._evidence:
            self._evidence, self._since = ev, t
            self._run = [0, 0]
        self._run[0] += 1
        self._run[1] += confirmed
        held = t - self._since if math.isfinite(self._since) else 0.0
        # a fault is declared when the voltage confirmed it in most of the run's samples
        new = ev != self.fault and held >= self.s.window_s and \
            (ev == OK or 2 * self._run[1] >= self._run[0])
        if new:
            if ev != OK:
                self.detections[ev] += 1
                if math.isnan(self.first_detected_s):
                    self.first_detected_s = t
            self.fault = ev
        if self.fault != OK:
            self.last_note = f"{self.fault}: {what}"
        if self.fault == SIGN_FLIP and self._agrees:
            # the flip ends (a brief negative current: regeneration, or a reading the voltage
            # contradicted): the current agrees with the model as measured, -I would be the
            # wrong sign; the model's current until the agreement has lasted the window
            return CurrentVerdict(SIGN_FLIP, math.nan, f"{SIGN_FLIP} in doubt: {what} "
                                  "agrees again; using the model", new)
        if self.fault == SIGN_FLIP:
            return CurrentVerdict(SIGN_FLIP, -current_a, f"{self.last_note}; using -I", new)
        if self.fault == IMPLAUSIBLE:
            return CurrentVerdict(IMPLAUSIBLE, math.nan, f"{self.last_note}; using the model",
                                  new)
        return CurrentVerdict(OK, current_a, suspect=f"{ev}: {what}" if ev != OK else "")


SCATTER_WEIGHT = 0.02   # the swap detector's innovation scatter: a mean over ~50 samples


class SwapDetector:
    """Battery swap / hot plug from BatteryState ``present``, ``serial_number`` and a step of
    the voltage innovation (the measured voltage against the filter's prediction) at a
    steady current."""

    def __init__(self, cells_series: int, rest_current_a: float = 1.0,
                 step_v_per_cell: float = 0.1, confirm_samples: int = 5,
                 k_sigma: float = 3.0, confirm_s: float = 0.4, relax_s: float = 0.0):
        self.cells = int(cells_series)
        self.rest_current_a = float(rest_current_a)
        self.step_v = float(step_v_per_cell) * self.cells
        self.confirm_samples = int(confirm_samples)   # a one-sample glitch is not a swap
        self.k_sigma = float(k_sigma)
        self.confirm_s = float(confirm_s)   # ... and this long (stamps): rate-independent
        self._steps = self._off = 0        # samples confirming a step / off the prediction
        self._run = [math.nan, 0.0]        # (stamp of the step, sum of its innovations)
        self.relax_s = float(relax_s)      # a rise at rest this soon after a load: relaxation
        self._t_load = -math.inf           # stamp of the last loaded sample
        self._jumped = False
        self._fit = (math.nan, math.nan)   # (innovation [V], current [A]) of the last fit
        self._nu2 = math.nan               # the innovations' own mean square [V^2] (no step)
        self.swaps = 0
        self.last_reason = ""
        self._seen_present = False
        self._absent = False
        self._serial = ""

    @property
    def serial_number(self) -> str:
        """The pack's serial number as the battery monitor last gave it ('' if never)."""
        return self._serial

    def observe(self, voltage_v: float, discharge_current_a: float, predicted_v: float,
                present: bool = True, serial: str = "", predicted_std_v: float = math.nan,
                t_s: float = math.nan) -> str:
        """'' or why this sample belongs to another pack than the filter's state.

        ``predicted_v`` = the filter's terminal voltage for this current (NaN if unknown),
        ``predicted_std_v`` its 1-sigma (the innovation's, NaN: only the fixed step counts).
        A sample *fits* when its innovation is within ``k_sigma`` sigma and ``step_v_per_cell``
        x cells. Another pack is ``confirm_samples`` samples in a row that do not fit, one of
        the first ``confirm_samples`` off the prediction an innovation *step* from the last
        fit by as much, all at a current within ``rest_current_a`` of the last fit's (the
        current did not make the step: at rest on the ground, or in steady flight for a hot
        swap), for ``confirm_s`` of stamps ``t_s`` too (a fast input's samples are not
        evidence of their own), their mean still a step from the last fit. At rest within
        ``relax_s`` of the last loaded sample a rise is the pack relaxing (after a deep
        discharge faster and further than a circuit holds), not another pack. A slow drift of the innovation (a rested pack relaxing after a deep
        discharge, a model error) never steps, so it is not a swap; a swap on the ground to
        a pack of any SOC the prediction's sigma can tell apart is.
        ``present`` False after a True is reported as 'absent' (the caller rejects it)."""
        why = self._present_or_serial(present, serial)
        if why == "absent":
            return why
        if not why and self._innovation_steps(voltage_v, discharge_current_a, predicted_v,
                                              predicted_std_v, t_s):
            why = (f"voltage {voltage_v:.2f} V at {discharge_current_a:.2f} A vs "
                   f"{predicted_v:.2f} V predicted (+/- {predicted_std_v:.3f} V): a step of "
                   f"the innovation held for {self._steps} samples")
        if why:
            self._steps, self._off, self._jumped = 0, 0, False
            self._fit = (math.nan, math.nan)
            self.swaps += 1
            self.last_reason = why
        return why

    def _present_or_serial(self, present: bool, serial: str) -> str:
        why = ""
        if present:
            if self._absent:
                why = "battery 'present' false -> true (hot plug)"
            self._seen_present, self._absent = True, False
        elif self._seen_present:
            self._absent = True
            return "absent"
        if serial:
            if self._serial and serial != self._serial:
                why = f"serial number {self._serial!r} -> {serial!r}"
            self._serial = serial
        return why

    def _scatter(self, nu: float, tol: float) -> None:
        if math.isfinite(tol):   # (the filter's sigma known: not the first samples)
            self._nu2 = nu * nu if not self._nu2 >= 0.0 else \
                (1.0 - SCATTER_WEIGHT) * self._nu2 + SCATTER_WEIGHT * nu * nu

    def _innovation_steps(self, v: float, i: float, v_pred: float, std: float,
                          t_s: float) -> bool:
        """True when this sample confirms a step of the innovation (see observe)."""
        if not (math.isfinite(v_pred) and math.isfinite(i) and math.isfinite(v)):
            return False
        nu = v - v_pred
        rested = abs(i) < self.rest_current_a
        if not rested and math.isfinite(t_s):
            self._t_load = t_s
        relaxing = rested and t_s - self._t_load < self.relax_s    # (NaN stamps: False)
        # the innovations' own scatter, where the filter's sigma is smaller (a noisier
        # sensor than configured: 40 mV against 10 mV made five noise samples a 'step')
        tol = self.k_sigma * max(std, math.sqrt(self._nu2) if self._nu2 > 0.0 else 0.0) \
            if math.isfinite(std) and std > 0.0 else math.inf
        if abs(nu) <= min(tol, self.step_v):
            self._fit, self._steps, self._jumped, self._off = (nu, i), 0, False, 0
            self._scatter(nu, tol)
            return False
        nu_fit, i_fit = self._fit
        steady = abs(i - i_fit) < self.rest_current_a    # NaN (no fit yet): False
        if not self._jumped and self._off < self.confirm_samples and steady:
            # within the first samples off the prediction: did the innovation step?
            self._jumped = abs(nu - nu_fit) > min(tol, self.step_v) and \
                not (relaxing and nu > nu_fit)
            self._run = [t_s, 0.0]
        self._off += 1
        self._jumped = self._jumped and steady
        if not self._jumped:   # a step's own samples are not the scatter it is judged by
            self._scatter(nu, tol)
        self._steps = self._steps + 1 if self._jumped else 0
        self._run[1] += nu if self._jumped else 0.0
        t0, nu_sum = self._run
        held = not math.isfinite(t_s) or t_s - t0 >= self.confirm_s - 1e-6
        return self._steps >= self.confirm_samples and held and \
            abs(nu_sum / self._steps - nu_fit) > min(tol, self.step_v)


def cell_count_check(ocv_lower_v: float, cells_series: int, ocv_per_cell,
                     cell_voltages=(), empty_soc: float = 0.1) -> str:
    """'' or why the pack seems to have another cell count than configured.

    ``ocv_lower_v`` = V_t + I R_i, a lower bound of the pack's open-circuit voltage under any
    discharge from rest (the RC sag only adds); ``ocv_per_cell(soc)`` = the configured
    chemistry's OCV per cell. A pack below OCV(``empty_soc``) per configured cell but within
    [OCV(empty_soc), OCV(1) + 0.1 V] per cell for fewer cells is suspected of a cell-count
    mismatch (or is over-discharged: either way its SOC is not to be trusted). A
    ``cell_voltage`` array with another number of valid cells is direct evidence."""
    n_meas = sum(1 for c in cell_voltages if isinstance(c, float) and math.isfinite(c)
                 and c > 0.0)
    if n_meas and n_meas != cells_series:
        return f"BatteryState reports {n_meas} cell voltages, the pack is configured for " \
               f"{cells_series} cells"
    v = ocv_lower_v
    if not math.isfinite(v):
        return ""
    lo, hi = ocv_per_cell(empty_soc), ocv_per_cell(1.0) + 0.1
    if v / cells_series >= lo:
        return ""
    for n in range(cells_series - 1, 0, -1):
        if lo <= v / n <= hi:
            return (f"voltage {v:.2f} V = {v / cells_series:.2f} V/cell for the configured "
                    f"{cells_series} cells (empty), but {v / n:.2f} V/cell for {n} cells: "
                    "fewer cells than configured (or an over-discharged pack)")
    return ""


def full_charge_excess_v(ocv_lower_v: float, full_ocv_v: float, margin_v: float = 0.05
                         ) -> float:
    """Excess of ``ocv_lower_v`` (V_t + I R_i) over the full-charge OCV [V], 0 within
    ``margin_v``: a LiPo cannot hold more than full, so the excess is a lower bound of a
    positive voltage-sensor offset."""
    excess = ocv_lower_v - full_ocv_v
    return excess if math.isfinite(excess) and excess > margin_v else 0.0


def soc_sigma_floor(ocv_of_soc, soc: float, sigma_v: float, dsoc: float = 0.02,
                    cap: float = 0.5) -> float:
    """SOC sigma a voltage calibration uncertainty ``sigma_v`` [V] implies at ``soc``:
    sigma_v / (dOCV/dSOC) (central difference over +-``dsoc``), at most ``cap``."""
    if sigma_v <= 0.0 or not math.isfinite(soc):
        return 0.0
    s = min(max(soc, dsoc), 1.0 - dsoc)
    slope = (ocv_of_soc(s + dsoc) - ocv_of_soc(s - dsoc)) / (2.0 * dsoc)
    if not slope > 0.0:
        return cap
    return min(sigma_v / slope, cap)


def published_soc_sigma(filt, ocv_of_soc, calibration_std_v: float,
                        knee_soc_std: float = 0.0, anchor_floor: float = 0.0) -> float:
    """The SOC sigma the estimator node publishes (EnduranceEstimate.soc_std, the BatteryState
    estimate, the valid flag's test): the filter's own ``filt.soc_sigma`` -- which already holds
    its NIS-mismatch floor (filters.consistency.NisMonitor) and, for the fixed filter, its consider
    terms (battery_consider) -- in quadrature with the voltage-calibration floor
    :func:`soc_sigma_floor` at ``filt.soc``, the OCV knee's (weak_pack_check.knee_soc_sigma at
    ``knee_soc_std``) and a loaded anchor's ``anchor_floor`` (reinit.Anchor.floor)
    (independent error sources). PackFilter.soc_sigma and bench.sigma_coverage both call it."""
    return math.hypot(filt.soc_sigma, soc_sigma_floor(ocv_of_soc, filt.soc, calibration_std_v),
                      knee_soc_sigma(ocv_of_soc, filt.soc, knee_soc_std), anchor_floor)
