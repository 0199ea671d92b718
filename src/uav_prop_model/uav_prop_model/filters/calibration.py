"""What the adaptive filter's learnt parameters say about the pack and the sensors' calibration
(issue 27, "what the voltage cannot tell apart is in the sigma"; docs/adaptive_filter.md).

The adaptive filter (:mod:`.adaptive`) learns a usable-capacity scale k_c from the SOC change
per coulomb drawn, resistance scales k_r, k_s and a voltage bias b_v. At one operating point
the voltage cannot tell an offset from a SOC, and over a flight a voltage offset, a slow drift,
a wrong capacity and a current-scale error all show first as a k_c away from 1: the charge
drawn moves the voltage by another amount than the OCV curve at the estimated SOC says. What
the data can contradict is checked here, on the filter's state after every update:

* :func:`resistance_mismatch` -- k_r or k_s more than ``resistance_scale_mismatch_sigma`` prior
  sigmas from 1: the circuit's form does not describe the pack (the NIS monitor's
  ``parameter_reason``; the filter then holds the SOC the voltage moved).
* :class:`CalibrationCheck` -- the sensors' calibration (``NisMonitor.calibration_reason``,
  latched until the filter starts over -- a resume from the state file keeps it; status
  DEGRADED, the ``faults`` diagnostic names it):

  - **capacity below the nameplate**: k_c < 1 - ``capacity_scale_plausible_rel`` and the
    flight's data alone 3 sigma below 1 (:meth:`CalibrationCheck._data_z`): an aged pack or a
    wrong label (or a current sensor reading low). The SOC sigma needs nothing more: k_c is a
    state, its uncertainty is in P.
  - **more charge than the pack holds**: k_c > 1 + ``capacity_scale_plausible_rel`` and the
    data 3 sigma above 1, or k_c at its clip: a current sensor reading high -- or a voltage
    offset or drift, which the voltage cannot tell from a SOC (an offset of 0.3 V at 70 %
    reads as 83 % and then as a larger capacity). Which one, the data of one flight does not
    say, so from then on the SOC sigma holds a voltage calibration fault of
    ``calibration_fault_voltage_rel`` x the pack's nominal voltage as the SOC shift of the OCV
    curve (:meth:`CalibrationCheck.soc_sigma_floor`).
  - **voltage drift**: over ``drift_window_s`` of sustained discharge (at least
    ``drift_min_drawn_soc`` of the capacity drawn) the SOC estimate fell by less than
    ``drift_max_fall_share`` of the charge drawn (the voltage rose or held while the current
    drew), and that for ``drift_persist_s`` on end (a load step's transient of the sag model
    moves the SOC estimate for a few seconds, a drift for as long as it lasts): a drift is a
    fault to detect, not a capacity to learn. The SOC sigma then holds the calibration fault
    as above.

  Once the voltage is suspect (either test), the filter stops reading the SOC from it
  (:meth:`CalibrationCheck.bias_walk_var`: the voltage bias b_v walks at
  ``suspect_voltage_bias_walk_v_per_sqrt_s``, so a drifting voltage moves b_v, not the SOC,
  and the SOC follows the charge drawn), and k_c goes back to the nameplate's 1 +/- its prior
  (:func:`.scale_bounds.restore_scale_prior`): the k_c that tripped the test was learnt from
  the suspect voltage. If the current was the sensor reading high instead, the count at the
  nameplate falls too fast: the SOC errs low, on the safe side, inside the calibration fault's
  sigma.
"""
from __future__ import annotations

import math
from collections import deque

__all__ = ["CalibrationCheck", "resistance_mismatch"]

CONVERGED_SOC_SIGMA = 0.05   # the drift test starts once P's SOC sigma is below this [-]
# the capacity tests judge the data alone once they carry at least a quarter of the prior's
# information: dividing the prior out multiplies the posterior's z by sqrt(1 + info0/info),
# at most sqrt(5) there, so the posterior must itself stand >= 1.34 sigma from 1
DATA_MIN_INFORMATION = 0.25


def resistance_mismatch(a, mon, kr: float, ks: float) -> None:
    """Model mismatch while k_r or k_s is more than ``resistance_scale_mismatch_sigma`` of its
    prior sigmas from 1 (cleared 1 sigma inside), in ``mon`` (the NIS monitor). A pack of
    another form gets there by fitting its sag with resistances whose RC time constants are
    then wrong by as much, and its SOC error grows to 0.2 with a 0.03 sigma while the NIS stays
    ~0 (bench ``progpy_raw``, 6.7x the DC resistance: with one scale for all resistances k_r
    reached 10-13; the status names the scale that crossed). While it lasts the voltage is
    worth less in proportion (R x z^2: the SOC follows the charge drawn) and the SOC it moved
    is held in the sigma (AdaptiveBatteryEKF._hold_voltage_moved_soc)."""
    z, what, k, sig = max(
        (abs(kr - 1.0) / a.initial_resistance_scale_sigma, "resistance", kr,
         a.initial_resistance_scale_sigma),
        (abs(ks - 1.0) / a.initial_slow_resistance_scale_sigma, "slow-pair resistance", ks,
         a.initial_slow_resistance_scale_sigma))
    if z > a.resistance_scale_mismatch_sigma:
        mon.parameter_r_scale = z * z
        mon.parameter_reason = (
            f"{what} {k:.1f}x the configured pack's ({z:.0f} sigma outside the "
            f"prior 1 +/- {sig:g}; set pack_resistance_ohm)")
    elif mon.parameter_reason and z < a.resistance_scale_mismatch_sigma - 1.0:
        mon.parameter_reason = ""


class CalibrationCheck:
    """The capacity and drift checks of the module docstring on one filter (``a``: its
    AdaptiveConfig, ``circuit``: the configured pack's BatteryCircuit)."""

    def __init__(self, a, circuit):
        self.a = a
        self.circuit = circuit
        self.fault_sigma_v = a.calibration_fault_voltage_rel * circuit.ocv_at_soc_v(0.5)
        self._suspect_walk_var = a.suspect_voltage_bias_walk_v_per_sqrt_s ** 2
        self.reset()

    def reset(self) -> None:
        """A new state (initialised, resumed): nothing found, no history."""
        self.reason = ""            # what was found ('' none); latched
        self.voltage_suspect = False   # the voltage's calibration held in the SOC sigma
        self.t_s = 0.0              # sample time summed over the predicts [s]
        self.drawn_soc = 0.0        # charge drawn / (k_c C_max), summed [-]
        self._hist: deque = deque()   # (t_s, soc estimate, drawn_soc) about once a second
        self._drift_since = math.nan  # since when the drift test's condition holds [s]

    def get_state(self) -> dict:
        """What was found, for the state file: a restart in the same flight keeps it (a
        calibration fault does not go away with the node)."""
        return {"reason": self.reason, "voltage_suspect": self.voltage_suspect}

    def set_state(self, saved) -> None:
        """Take back what :meth:`get_state` saved (anything malformed: nothing found)."""
        if isinstance(saved, dict) and isinstance(saved.get("reason"), str):
            self.reason = saved["reason"]
            self.voltage_suspect = bool(saved.get("voltage_suspect", False))

    def bias_walk_var(self, walk_var: float) -> float:
        """b_v's random-walk density^2 [V^2/s]: ``walk_var`` (the configured one), or while
        the voltage is suspect at least ``suspect_voltage_bias_walk_v_per_sqrt_s``^2."""
        return max(walk_var, self._suspect_walk_var) if self.voltage_suspect else walk_var

    def on_predict(self, current_a: float, dt_s: float, kc: float) -> None:
        """Count the sample time and the charge drawn (at the learnt capacity)."""
        if dt_s > 0.0:
            self.t_s += dt_s
            self.drawn_soc += current_a * dt_s / (max(kc, 1e-3) * self.circuit.capacity_c)

    def _flag(self, why: str, voltage: bool) -> None:
        if not self.reason:
            self.reason = why
        elif voltage and not self.voltage_suspect:
            self.reason = why + "; " + self.reason
        self.voltage_suspect = self.voltage_suspect or voltage

    def observe(self, soc: float, soc_sigma: float, kc: float, kc_sigma: float) -> None:
        """After an update: the estimated (unclipped) SOC, P's SOC sigma, k_c and its sigma."""
        a = self.a
        lim = a.capacity_scale_plausible_rel
        clipped = kc >= a.capacity_scale_max - 1e-6 or kc <= a.capacity_scale_min + 1e-6
        if not self.voltage_suspect and (clipped or (kc > 1.0 + lim and
                                                     self._data_z(kc, kc_sigma) > 3.0)):
            self._flag(f"calibration: usable capacity {kc:.2f}x the nameplate "
                       f"(+/- {kc_sigma:.2f}{', at its clip' if clipped else ''}): more charge "
                       "than the pack holds -- current sensor reading high, or a voltage "
                       "offset/drift (SOC sigma holds a voltage calibration fault)", True)
        elif not self.reason and kc < 1.0 - lim and self._data_z(kc, kc_sigma) < -3.0:
            self._flag(f"calibration: usable capacity {kc:.2f}x the nameplate "
                       f"(+/- {kc_sigma:.2f}): an aged pack or a wrong nameplate (or the "
                       "current reads low)", False)
        self._drift(soc, soc_sigma)

    def _data_z(self, kc: float, kc_sigma: float) -> float:
        """How many sigmas the flight's data alone put k_c from the nameplate's 1: the
        posterior with the prior 1 +/- initial_capacity_scale_sigma divided out. The
        posterior's own (k_c - 1) / sigma is shrunk towards that prior, which is the null
        tested, so it understated the evidence: a +0.3 V offset at 70 % was named after 514 s
        at a posterior 1.25 +/- 0.086 (2.9 sigma) that the data alone put 3.3 sigma out;
        now after 318 s (docs/adaptive_filter.md). 0 until the data carry a quarter of the
        prior's information (``DATA_MIN_INFORMATION``): a posterior that moved far with its
        sigma still near the prior's (k_c pulled through its correlation with the SOC while
        the filter converges) would divide out into a large, spurious z."""
        p0 = self.a.initial_capacity_scale_sigma
        info0, info_post = 1.0 / (p0 * p0), 1.0 / max(kc_sigma, 1e-9) ** 2
        info = info_post - info0
        if info < DATA_MIN_INFORMATION * info0:
            return 0.0
        mean = (kc * info_post - info0) / info
        return (mean - 1.0) * math.sqrt(info)

    def _drift(self, soc: float, soc_sigma: float) -> None:
        """The drift test of the module docstring on the once-a-second history."""
        a, h, t = self.a, self._hist, self.t_s
        if soc_sigma > CONVERGED_SOC_SIGMA:
            h.clear()
            self._drift_since = math.nan
            return
        if h and t - h[-1][0] < 1.0:
            return
        h.append((t, soc, self.drawn_soc))
        while t - h[0][0] > a.drift_window_s:
            h.popleft()
        t0, soc0, d0 = h[0]
        drawn, fell = self.drawn_soc - d0, soc0 - soc
        if self.voltage_suspect or t - t0 < 0.9 * a.drift_window_s or \
                drawn < a.drift_min_drawn_soc or fell >= a.drift_max_fall_share * drawn:
            self._drift_since = math.nan
            return
        if math.isnan(self._drift_since):
            self._drift_since = t
        if t - self._drift_since >= a.drift_persist_s:
            self._flag(f"voltage drift or offset: for {t - self._drift_since:.0f} s the SOC "
                       f"estimate fell {fell:+.3f} in {t - t0:.0f} s while the current drew "
                       f"{drawn:.3f} of the capacity (the voltage does not fall as the OCV "
                       "curve says under this discharge: a drifting or offset voltage sensor, "
                       "a pack whose OCV curve is not the configured one, or a SOC the voltage "
                       "keeps pulling against the charge count)", True)

    def soc_sigma_floor(self, soc: float) -> float:
        """The SOC sigma [-] a voltage calibration fault of ``fault_sigma_v`` leaves at ``soc``
        while the voltage is suspect (else 0): the larger SOC shift of the OCV curve moved by
        +/- ``fault_sigma_v`` (at most 0.5). Not sigma / slope at ``soc``: the true SOC is
        where the slope may be another (an offset read near the knee is a shift into the
        flat middle)."""
        if not self.voltage_suspect or self.fault_sigma_v <= 0.0:
            return 0.0
        c, dv = self.circuit, self.fault_sigma_v
        s = min(max(soc, 0.0), 1.0)
        v = c.ocv_at_soc_v(s)
        shift = max(abs(c.soc_from_rest_voltage(v + dv) - s),
                    abs(s - c.soc_from_rest_voltage(v - dv)))
        return min(shift, 0.5)
