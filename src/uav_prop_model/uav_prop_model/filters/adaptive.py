r"""Adaptive battery EKF: joint SOC, usable-capacity and resistance estimation (aged packs).

An augmented-state extended Kalman filter built by composition on the same equivalent
circuit (:mod:`uav_prop_model.battery.circuit`) and the same base tuning
(:class:`~uav_prop_model.filters.settings.EstimatorConfig`) as
:class:`~uav_prop_model.filters.fixed.BatteryEKF`, on the same filter core
(:class:`~uav_prop_model.filters.core.CircuitFilter`: the filterpy object, the initial
charges, the innovation gate, the NIS monitor with its SOC-sigma floor, the public interface).

State (7)::

    x = [u, q_cp, q_cs, k_c, k_r, b_v, k_s]
        u          charge on Cb of the *unaged-equivalent* pack [C]: u = q_b / k_c, so
                   SOC = s0 + u/C_max exactly as BatteryEKF's q_b
        q_cp, q_cs charges on Ccp, Cs [C]                 (as BatteryEKF)
        k_c        usable-capacity scale [-]   (1 = the configured pack)
        k_r        resistance scale [-]         (1 = the configured pack)
        b_v        voltage bias [V]: what the circuit cannot explain and changes slowly --
                   the offset of the voltage sensor's calibration and the error of the
                   chemistry's OCV curve against this pack (prior sigma
                   ``initial_voltage_bias_sigma_per_cell_v`` x cells)
        k_s        slow-pair resistance scale [-] (1 = the configured R_s)

Ageing model (the parameters of the circuit as functions of the scales):

* capacity fade k_c: q_max, C_max and the storage capacitance C_b(SOC) all x k_c, so the
  open-circuit voltage as a function of SOC is unchanged and the real charge on Cb is
  q_b = k_c u (``charge_state``);
* resistance growth k_r: R_i and R_cp(SOC) x k_r (C_cp unchanged); R_p (self-discharge)
  unchanged;
* the slow pair k_s: R_s x k_s (C_s unchanged, so its time constant tau_s = k_s R_s C_s
  grows with it, ``BatteryParams.aged(k_c, k_r, k_s)``). One scale for all resistances
  (earlier versions: k_s = k_r) is the prior belief, not a constraint: k_r and k_s start at
  1 with the same prior sigma and a prior correlation ``resistance_scales_prior_correlation``
  (0.8; a pack's resistances grow together with ageing and cold, not exactly). Why apart,
  and the alternatives tried: ``docs/adaptive_filter.md``.

What the voltage cannot tell apart. At rest h = OCV(SOC) + b_v: one voltage cannot separate
SOC from the bias, so the SOC sigma does not fall below ~ sigma_b / (dOCV/dSOC) however long
the pack rests (an honest floor: a sensor offset or an OCV curve of another pack shifts the
rest-voltage SOC by that much). The two separate only through the coulombs drawn (SOC moves
by Delta Q / C, the bias does not) and the OCV slope changing with SOC. The voltage sensor's
*scale* error is not modelled apart: near one voltage it is an offset.

The scales are random walks, kept in their bounds by a projection along P (``scale_bounds``). k_c:
``process_noise_capacity_scale_per_sqrt_s`` (tiny: the capacity does not change in a flight).
k_r: the resistance of a real pack changes by tens of percent within minutes *as it warms*,
and what warms it is the Joule heat I^2 R, so the drift is a relative one driven by the load:
density ``process_noise_resistance_rel_per_sqrt_s_at_1c`` x k_r x |I|/I_1C (I_1C = C_max /
1 h of the configured pack; 0.006/sqrt(s) at 1C, so 0.03/sqrt(s) at the 5C of a multirotor's
hover and none at rest). Why load-driven: ``docs/adaptive_filter.md``. The prior
k_r = 1 +/- 1 covers a real pack of 2-3x the scaled paper pack's resistance. k_s walks the
same way (the same density, x k_s). Why u and not q_b: docs/adaptive_filter.md.

Model: the circuit's step and terminal voltage at the scales (k_c, k_r, k_s), the measurement
h = V_t + b_v; the scales and b_v are random walks. The equations and the Jacobians are those
of the one kernel both filters use, :mod:`uav_prop_model.battery.kernel`
(:func:`~uav_prop_model.battery.kernel.adaptive_step_and_jacobians`,
:func:`~uav_prop_model.battery.kernel.adaptive_measurement`).

Filter: as BatteryEKF, on the same core (gate with forced accept, NIS monitor, floors, u
bounded to SOC [-0.1, 1.1], published SOC clipped to [0, 1]), with

* Q: the charges' plus the scale and bias random walks (:meth:`process_noise`); dh/dk_r at the
  instrument current of :mod:`.current_instrument` (no errors-in-variables bias of k_r);
* R = s_V^2 + (k_r R_i s_I)^2 + (``load_model_sigma_rel`` x max(|I| R_DC, modelled sag))^2,
  R_DC = k_r (R_i + R_cp(0.5)) + k_s R_s, the sag of :meth:`modelled_sag_v` (why:
  ``docs/adaptive_filter.md``); s_V learnt from the innovations (:meth:`_learn_noise`);
* the iterated update of :func:`~uav_prop_model.battery.kernel.adaptive_iterated_linearization`
  (``update_iterations``; under a 1 % change of the gradient the plain update), a scalar Joseph
  update with gains held (:meth:`_held_gains`: k_c's at rest, u's under a flagged mismatch,
  both while the voltage is suspect), the resistance scales' mismatch flag, the SOC it takes
  back (:meth:`_hold_voltage_moved_soc`). filterpy (the core's ``kf``) holds x and P and does
  the covariance prediction F P F^T + Q.
"""
from __future__ import annotations

import math

import numpy as np

from ..battery.circuit import BatteryCircuit, aged_circuit as cached_aged_circuit
from .settings import EstimatorConfig
from .core import CircuitFilter
from ..battery.kernel import (adaptive_iterated_linearization, adaptive_step_rows,
                              adaptive_voltage, node_voltage_gradient)
from .adaptive_settings import ADAPTIVE_PARAMS, AdaptiveConfig
from .calibration import CalibrationCheck, resistance_mismatch
from .current_instrument import CurrentInstrument
from .scale_bounds import project_onto_bounds, restore_scale_prior

__all__ = ["AdaptiveConfig", "ADAPTIVE_PARAMS", "AdaptiveBatteryEKF"]


class AdaptiveBatteryEKF(CircuitFilter):
    """7-state EKF: SOC with sigma plus usable-capacity, resistance, slow-pair resistance
    scales and voltage bias. Interface of :class:`~uav_prop_model.filters.core.CircuitFilter`
    (as :class:`~uav_prop_model.filters.fixed.BatteryEKF`), plus ``capacity_scale``,
    ``resistance_scale``, ``slow_resistance_scale``, ``usable_capacity_c``, ``voltage_bias_v``,
    ``last_predicted_voltage_v`` (the one-step-ahead prediction of the last update),
    ``measurement_noise_v`` and the aged circuit for endurance (``aged_circuit``,
    ``charge_state``, ``endurance_model``).
    """

    N_STATES = 7
    no_sag_reason = ""      # set while the voltage does not sag (estimation/sag_check.py)
    STATE_NAMES = ("u_c", "qcp_c", "qcs_c", "capacity_scale", "resistance_scale",
                   "voltage_bias_v", "slow_resistance_scale")

    def __init__(self, circuit: BatteryCircuit, config: EstimatorConfig | None = None,
                 adaptive: AdaptiveConfig | None = None, soc0: float | None = None,
                 load_settled: bool = False):
        super().__init__(circuit, config, soc0)   # u is bounded as q_b: SOC [-0.1, 1.1]
        self.adaptive = adaptive if adaptive is not None else AdaptiveConfig()
        # a start under load after a load known to have been on (a re-initialisation in
        # flight): the RC pairs start at their steady state; else (a first start) unknown
        self.load_settled = bool(load_settled)
        self.last_predicted_voltage_v = math.nan
        cfg, a, c = self.config, self.adaptive, circuit
        self._var_v = cfg.measurement_noise_v ** 2
        self._qkc = a.process_noise_capacity_scale_per_sqrt_s ** 2
        self._qkr = a.process_noise_resistance_rel_per_sqrt_s_at_1c ** 2
        self._qbv = a.process_noise_voltage_bias_v_per_sqrt_s ** 2
        self._var_bv0 = (a.initial_voltage_bias_sigma_per_cell_v * c.params.cells_series) ** 2
        self._var_v_max = max(a.measurement_noise_max_v ** 2, self._var_v)
        self._noise_window_s = float(a.measurement_noise_window_s)
        self.measurement_var_v2 = self._var_v   # learnt voltage-noise variance [V^2]
        self._moved_recent = 0.0   # SOC the recent voltage updates moved [-]
        self._load_model_sigma_rel = a.load_model_sigma_rel
        self._r_slow = c.r_s_ohm                            # [ohm] the part k_s scales
        self._r_fast = c.dc_resistance_ohm() - self._r_slow  # [ohm] the part k_r scales
        self._rest_a = cfg.rest_current_threshold_a
        self._i_1c = c.capacity_c / 3600.0     # [A] 1C of the configured pack (C_max per hour)
        self.calibration = CalibrationCheck(a, c)   # what k_c and the drift say (calibration)
        self._instrument = CurrentInstrument(self._var_i)   # dh/dk_r's current (no EIV bias)
        self._bounds = ((3, a.capacity_scale_min, a.capacity_scale_max),
                        (4, a.resistance_scale_min, a.resistance_scale_max),
                        (6, a.resistance_scale_min, a.resistance_scale_max))

    def initialize(self, voltage_v: float, current_a: float, soc: float | None = None) -> None:
        """As BatteryEKF.initialize (given SOC, else from the voltage); k_c = k_r = 1, b_v = 0;
        P diagonal: the prior SOC is independent of the prior capacity, resistance and bias.
        Under load the SOC prior also holds what the unknown resistance does to the
        load-compensated voltage (sigma_kr x I R_DC through the OCV slope), and the RC pairs
        start at half their steady state for I with half of it as their sigma: how long the
        load has been on is not known (a take-off a moment ago: empty; a restart in flight:
        charged), and half +/- half covers both. Started at the steady state (as BatteryEKF),
        a start with empty pairs -- every bench truth starts so, ProgPy's too -- gave a first
        voltage 0.24 V above the prediction on ``progpy_raw``, and the first updates took it
        as a higher SOC at a lower resistance. With ``load_settled`` (the estimator
        re-initialises in flight, after it has seen the load: a current-sign fault) the pairs
        start at their steady state: half-charged pairs there walked k_r to its lower clip
        under the steady load and the SOC 10-25 points low (test_faults' sign flip)."""
        a, c = self.adaptive, self.circuit
        s, u, qcp, qcs, ccp = self._initial_charges(voltage_v, current_a, soc)
        var = list(self._initial_variances(ccp))
        loaded = abs(current_a) >= self._rest_a
        if loaded and not self.load_settled:
            qcp, qcs = 0.5 * qcp, 0.5 * qcs
            var[1] += qcp * qcp
            var[2] += qcs * qcs
        if soc is None and self._soc0 is None and loaded:
            dv = a.initial_resistance_scale_sigma * abs(current_a) * c.dc_resistance_ohm(s)
            slope = max(c.ocv_slope_v(s), 1e-6)
            var[0] += (dv / slope * c.capacity_c) ** 2
        P = np.diag([*var, a.initial_capacity_scale_sigma ** 2,
                     a.initial_resistance_scale_sigma ** 2, self._var_bv0,
                     a.initial_slow_resistance_scale_sigma ** 2])
        P[4, 6] = P[6, 4] = a.resistance_scales_prior_correlation * \
            a.initial_resistance_scale_sigma * a.initial_slow_resistance_scale_sigma
        self.set_state((u, qcp, qcs, 1.0, 1.0, 0.0, 1.0), P)
        self.measurement_var_v2 = self._var_v

    def predict(self, current_a: float, dt_s: float) -> None:
        """x <- f(x, I, dt) (the aged circuit's step); P <- F P F^T + Q (filterpy's). The
        kernel's rows of F (``kernel.adaptive_step_rows``) go into filterpy's F, whose rows
        3-6 (the random walks) stay its identity."""
        kf = self.kf
        current_a, dt_s = float(current_a), float(dt_s)
        x = kf.x.ravel().tolist()
        kf.x_next[:, 0], kf.F[:3], G = adaptive_step_rows(self.circuit, x, current_a, dt_s)
        self.process_noise(G, dt_s, current_a, kf.Q)
        self.calibration.on_predict(current_a, dt_s, x[3])
        self._predict_filterpy(dt_s)
        self.monitor.decay_moved(dt_s)
        self._moved_recent *= math.exp(-max(dt_s, 0.0) / self.monitor.decay_tau_s)

    def process_noise(self, G, dt_s: float, current_a: float = 0.0, Q=None) -> np.ndarray:
        """Q of one step of dt_s [s] at the measured current [A] (k_r's, k_s' walks scale
        with it), written into ``Q`` (predict: filterpy's) whose entries outside the charges'
        3x3 block and the diagonal stay 0 (G = df/dI: its last four are 0 in this model)."""
        Q = np.zeros((self.N_STATES, self.N_STATES)) if Q is None else Q
        u, _, _, _, kr, _, ks = self.kf.x.ravel().tolist()
        c, vi = self.circuit, self._var_i
        soc = min(max(c.soc_at_charge(u), 0.0), 1.0)
        qcp = (self.config.process_noise_vcp_v_per_sqrt_s *
               c.polarization_capacitance_f(soc)) ** 2
        g0, g1, g2 = G[:3]
        load = abs(current_a) / self._i_1c
        Q[:3, :3] = ((vi * (g0 * g0) + self._qsoc * dt_s, vi * (g0 * g1), vi * (g0 * g2)),
                     (vi * (g1 * g0), vi * (g1 * g1) + qcp * dt_s, vi * (g1 * g2)),
                     (vi * (g2 * g0), vi * (g2 * g1), vi * (g2 * g2) + self._qcs * dt_s))
        Q[3, 3], Q[5, 5] = self._qkc * dt_s, self.calibration.bias_walk_var(self._qbv) * dt_s
        Q[4, 4], Q[6, 6] = self._qkr * (load * kr) ** 2 * dt_s, self._qkr * (load * ks) ** 2 * dt_s
        return Q

    def update(self, voltage_v: float, current_a: float) -> bool:
        """Measurement update with the terminal voltage; returns False if gated out. Linearised
        on plain floats (the hot path): H = dh/dx = (H0, H1, H2, 0, -I R_i, 1, 0) at x_i, P H
        without its zero columns. Skipped under load while ``no_sag_reason`` (sag_check)."""
        c = self.circuit
        Pl = self.kf.P.tolist()
        x0 = self.kf.x.ravel().tolist()
        ri = c.r_i_ohm
        h4 = -self._instrument(current_a) * ri    # dh/dk_r, at the instrument current
        vp, h0, h1, h2 = node_voltage_gradient(c, x0[0], x0[1], x0[2])  # dh/dk_s = 0
        h = c.terminal_voltage_of_node_v(vp, current_a, x0[4]) + x0[5]
        self.last_predicted_voltage_v = h
        nu = voltage_v - h
        if self.no_sag_reason and abs(current_a) >= self._rest_a:
            return True         # a loaded voltage that does not sag says nothing
        PH = [r[0] * h0 + r[1] * h1 + r[2] * h2 + r[4] * h4 + r[5] for r in Pl]
        hph = h0 * PH[0] + h1 * PH[1] + h2 * PH[2] + h4 * PH[4] + PH[5]
        r_dc = x0[4] * self._r_fast + x0[6] * self._r_slow
        r_load = self._load_model_sigma_rel * max(abs(current_a) * r_dc,
                                                  abs(self.modelled_sag_v(current_a, x0)))
        r_base = self.measurement_var_v2 + (x0[4] * ri) ** 2 * self._var_i + r_load * r_load
        mon = self.monitor
        was_flagged = bool(mon.parameter_reason)
        R = r_base * mon.r_scale
        S = hph + R
        self._learn_noise(nu, hph)
        if not self._gate(nu, S, R, r_base):
            return False
        # iterated update: the last linearisation point's H and h (the kernel's)
        H, hlin = adaptive_iterated_linearization(c, x0, Pl, PH, S, nu, h, (h0, h1, h2, h4),
                                                  voltage_v, current_a, R, self._n_iter)
        rested, suspect = abs(current_a) < self._rest_a, self.calibration.voltage_suspect
        self._update_joseph(np.array(H), voltage_v - hlin, R,
                            self._held_gains(rested, was_flagged, suspect))
        self._after_update()
        a, x = self.adaptive, self.kf.x
        project_onto_bounds(x, self.kf.P, self._bounds)     # k_c, k_r, k_s: scale_bounds
        resistance_mismatch(a, self.monitor, float(x[4, 0]), float(x[6, 0]))
        self._check_calibration()
        self._hold_voltage_moved_soc(was_flagged,
                                     (float(x[0, 0]) - x0[0]) / c.capacity_c)
        return True

    def _reset_extra(self) -> None:
        """A new state (initialised, resumed): nothing moved by the voltage yet, nothing found
        by the calibration check."""
        self._moved_recent = 0.0
        self._instrument.reset()
        self.calibration.reset()
        self.monitor.calibration_reason = ""

    def _check_calibration(self) -> None:
        """The calibration check (filters.calibration) on the state after an update; what it
        found goes to the NIS monitor (status DEGRADED, named); a newly suspect voltage: k_c
        back to its prior."""
        x, P, cal = self.kf.x, self.kf.P, self.calibration
        was_suspect = cal.voltage_suspect
        cal.observe(self.circuit.soc_at_charge(float(x[0, 0])), self._p_soc_sigma(),
                    float(x[3, 0]), math.sqrt(max(float(P[3, 3]), 0.0)))
        if cal.voltage_suspect and not was_suspect:
            restore_scale_prior(self.kf, 3, self.adaptive.initial_capacity_scale_sigma)
        self.monitor.calibration_reason = cal.reason

    def _hold_voltage_moved_soc(self, was_flagged: bool, dsoc: float) -> None:
        """The SOC [-] the voltage updates moved recently (``_moved_recent``: summed, decaying
        with mismatch_decay_tau_s), held in the published sigma while a parameter flags a
        mismatch (``NisMonitor.moved_soc``, decaying once it clears): from the rising edge
        with what the recent updates moved, then everything they move until the flag clears.
        On the rising edge that recent SOC is also taken back out of u: it was moved by the
        voltage of a circuit now found not to describe the pack, so the SOC returns to what
        the charge drawn says, and the sigma still holds it (the voltage may have been
        right; numbers: ``docs/adaptive_filter.md``)."""
        self._moved_recent += dsoc
        mon = self.monitor
        if mon.parameter_reason:
            if was_flagged:
                mon.observe_correction(dsoc)
            else:
                mon.moved_soc = self._moved_recent
                self.kf.x[0, 0] -= self._moved_recent * self.circuit.capacity_c
                self._moved_recent = 0.0

    @property
    def soc_sigma(self) -> float:
        """sigma_SOC = sqrt(P_00 + (moved C_max)^2) / C_max: P's, and in quadrature the net SOC
        the voltage updates moved while a parameter flagged a model mismatch
        (``NisMonitor.moved_soc``): the voltage of a pack the circuit does not describe moved
        it, so it is not known better than that; and once the calibration check suspects the
        voltage (an offset or drift), the SOC equivalent of its calibration fault
        (``CalibrationCheck.soc_sigma_floor``)."""
        return math.hypot(self._p_soc_sigma(), self.monitor.moved_soc,
                          self.calibration.soc_sigma_floor(self.soc))

    def modelled_sag_v(self, current_a: float, x=None) -> float:
        """What the circuit puts between the OCV and the terminal voltage [V]: the ohmic drop
        I k_r R_i plus the polarisation its RC pairs hold, q_cp/C_cp + q_cs/C_s (I R_DC at
        a steady load; after a load drop it follows the pairs' relaxation, not the current);
        at the state now or ``x`` (7 floats)."""
        x = self.kf.x.ravel().tolist() if x is None else x
        vcp, vcs = self.circuit.branch_voltages_v(x)
        return current_a * x[4] * self.circuit.r_i_ohm + vcp + vcs

    @staticmethod
    def _held_gains(rested: bool, was_flagged: bool, suspect: bool) -> tuple:
        """The states whose gains are 0 in this update (a Schmidt, "consider", update). At
        rest (|I| < rest_current_threshold_a) k_c's and b_v's: k_c is learnt from charge drawn,
        none at rest; and a rest voltage OCV(SOC) + b_v cannot tell b_v from SOC (the EKF
        learnt it from its own jitter).

        Under load while a resistance scale flags a model mismatch
        (:func:`.calibration.resistance_mismatch`) u's gain too: the circuit's form does not
        describe this pack's sag, so its loaded voltage says nothing reliable about SOC, which then
        follows the charge drawn (P_uu grows with it); the voltage still moves the
        resistances, the pairs and b_v, and at rest it moves SOC again. Why both holds:
        ``docs/adaptive_filter.md``. While the calibration check suspects the voltage, u's and
        k_c's (:mod:`.calibration`: the SOC follows the charge drawn, b_v the voltage)."""
        return (3, 5) * rested + (0,) * (was_flagged and not rested) + (0, 3) * suspect

    def _learn_noise(self, nu: float, hph: float) -> None:
        """Covariance matching of the voltage noise: s_V^2 <- running mean of nu^2 - H P H^T
        over ``measurement_noise_window_s`` (of sample time), kept within
        [measurement_noise_v^2, measurement_noise_max_v^2]; the NIS-gated samples count too
        (capped at 25 s_V^2, so one outlier cannot blow R up)."""
        if self._noise_window_s <= 0.0 or not math.isfinite(nu):
            return
        dt = self._dt_last
        if dt <= 0.0:
            return
        a = min(1.0, dt / self._noise_window_s)
        r = self.measurement_var_v2
        sample = min(nu * nu - hph, 25.0 * r)
        r += a * (sample - r)
        self.measurement_var_v2 = min(max(r, self._var_v), self._var_v_max)

    @property
    def measurement_noise_v(self) -> float:
        """The voltage noise 1-sigma in use [V] (learnt, see :meth:`_learn_noise`)."""
        return math.sqrt(self.measurement_var_v2)

    @property
    def voltage_bias_v(self) -> float:
        """Estimated voltage bias b_v [V] (sensor offset + OCV-curve error)."""
        return float(self.kf.x[5, 0])

    # -- outputs --
    @property
    def capacity_scale(self) -> float:
        """k_c [-], the usable capacity against the configured pack's."""
        return float(self.kf.x[3, 0])

    @property
    def resistance_scale(self) -> float:
        """k_r [-], the resistance against the configured pack's."""
        return float(self.kf.x[4, 0])

    @property
    def slow_resistance_scale(self) -> float:
        """k_s [-], the slow RC pair's resistance against the configured one (tau k_s R_s C_s)."""
        return float(self.kf.x[6, 0])

    @property
    def usable_capacity_c(self) -> float:
        """Estimated C_max of the pack [C] = k_c C_max."""
        return self.capacity_scale * self.circuit.capacity_c

    @property
    def charge_state(self) -> tuple[float, float, float]:
        """(q_b, q_cp, q_cs) [C] of the aged pack (q_b = k_c u): BatteryCircuit(aged params)'s."""
        u, qcp, qcs = self.charges_c
        return (u * self.capacity_scale, qcp, qcs)

    def predicted_voltage_v(self, current_a: float) -> float:
        """h(x, I) = V_p(u, ...) - I k_r R_i + b_v [V] at the state now for ``current_a`` [A]."""
        return adaptive_voltage(self.circuit, self.kf.x.ravel().tolist(), current_a)

    def aged_circuit(self) -> BatteryCircuit:
        """BatteryCircuit of the pack at the estimated (k_c, k_r, k_s), cached (rounded 1e-3)."""
        return cached_aged_circuit(self.circuit.params, *(round(float(self.kf.x[i, 0]), 3)
                                                          for i in (3, 4, 6)))

    def endurance_model(self) -> tuple[BatteryCircuit, tuple[float, float, float], float]:
        """(aged circuit, its state (q_b, q_cp, q_cs), sigma of q_b [C]) for endurance: P's,
        and the voltage calibration fault the calibration check holds (the endurance bounds
        cover what the SOC sigma does)."""
        sig_u = math.hypot(math.sqrt(max(float(self.kf.P[0, 0]), 0.0)),
                           self.calibration.soc_sigma_floor(self.soc) * self.circuit.capacity_c)
        return (self.aged_circuit(), self.charge_state, sig_u * self.capacity_scale)
