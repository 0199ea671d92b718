"""The one filter core of both battery filters, on ``filterpy.kalman.ExtendedKalmanFilter``.

:class:`CircuitFilter` owns the filterpy object (``kf``: x, P, F, Q and the update's buffers
live there and are written in place), the initial charges from a SOC or a voltage, the
innovation record with the Mahalanobis gate, the NIS consistency monitor with its SOC-sigma
floor, the covariance hygiene after an update (q_b bounded to SOC [-0.1, 1.1], P
symmetrised, its diagonal floored) and the public interface every caller uses:

* ``state``, ``covariance`` (copies of filterpy's x, P; ``STATE_NAMES`` give the units),
  ``charges_c`` / ``charge_covariance_c2`` (the (q_b, q_cp, q_cs) part: the state of the
  configured circuit at the estimated SOC), ``set_state(x, P)``;
* ``soc``, ``soc_sigma``, ``innovation_v``, ``innovation_var_v2``, ``nis``, ``nis_mean``,
  ``model_mismatch``, ``gate_sigma``, ``n_updates`` / ``n_rejected`` / ``n_forced``;
* ``predicted_voltage_v(current_a)`` (terminal voltage the filter predicts now),
  ``inflate_soc_variance(var_c2)``, ``reconfigure(config)`` (the settings a running filter
  takes: gate, reserve, bounds), ``initialize``, ``predict``, ``update``, ``step``.

A subclass supplies the model: ``N_STATES``, ``STATE_NAMES``, ``initialize``, ``predict``
(the nonlinear circuit step f and its Jacobian F written into ``kf.x_next`` / ``kf.F`` /
``kf.Q``, then :meth:`_predict_filterpy`), ``update`` (the linearisation point, then
:meth:`_update_joseph` and :meth:`_after_update`) and ``predicted_voltage_v``.
"""
from __future__ import annotations

import math
import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from ..battery.circuit import BatteryCircuit
from ..battery.kernel import joseph_scalar_update
from .settings import ESTIMATOR_PARAMS, EstimatorConfig
from .consistency import NisMonitor

__all__ = ["CircuitFilter"]


class _CircuitEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear circuit step as its prediction: filterpy's
    ``predict`` is x = F x + B u, so ``predict_x`` is overridden to take the step
    f(x, I, dt) the owner wrote into ``x_next`` (computed with F); P = F P F^T + Q is
    filterpy's own. The update of the scalar voltage is the kernel's Joseph form
    (:meth:`CircuitFilter._update_joseph`) on filterpy's x and P."""

    def __init__(self, dim_x: int):
        super().__init__(dim_x=dim_x, dim_z=1)
        self.x_next = np.zeros((dim_x, 1))

    def predict_x(self, u=0):
        self.x = self.x_next.copy()


class CircuitFilter:
    """Common core of :class:`~.fixed.BatteryEKF` and :class:`~.adaptive.AdaptiveBatteryEKF`
    (see the module docstring)."""

    N_STATES = 3
    STATE_NAMES: tuple[str, ...] = ("qb_c", "qcp_c", "qcs_c")

    def __init__(self, circuit: BatteryCircuit, config: EstimatorConfig | None,
                 soc0: float | None):
        n = self.N_STATES
        self.circuit = circuit
        self.config = config if config is not None else EstimatorConfig()
        self._soc0 = soc0
        self.initialized = False
        self.innovation_v = 0.0
        self.innovation_var_v2 = 0.0
        self.nis = 0.0
        self.n_updates = self.n_rejected = self.n_forced = 0
        self._consecutive_rej = 0
        cfg, c = self.config, circuit
        self._var_i = cfg.current_noise_a ** 2
        self._qsoc = (cfg.process_noise_soc_per_sqrt_s * c.capacity_c) ** 2
        self._qcs = (cfg.process_noise_vcs_v_per_sqrt_s * c.c_s_f) ** 2
        self.monitor = NisMonitor(cfg)
        self.set_gate(cfg.gate_sigma)
        self._sig_cap = cfg.mismatch_max_soc_sigma
        self._dt_last = 0.0
        self._n_iter = max(1, int(cfg.update_iterations))
        # the state is bounded to SOC [-0.1, 1.1] (a margin: a filter clipped exactly at a
        # bound cannot absorb its own overshoot and turns inconsistent); published [0, 1]
        self._qb_lo, self._qb_hi = c.charge_at_soc(-0.1), c.charge_at_soc(1.1)
        # the floor of P after an update, as a matrix for one np.maximum: diagonal q_b's from
        # min_soc_sigma, 1e-12 C^2 (or its unit^2) elsewhere; -inf off the diagonal
        self._p_floor = np.full((n, n), -np.inf)
        np.fill_diagonal(self._p_floor, 1e-12)
        self._p_floor[0, 0] = (cfg.min_soc_sigma * c.capacity_c) ** 2
        self.kf = _CircuitEKF(n)        # filterpy holds x and P

    # ---- public interface -------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """The state x (``N_STATES``,), units in ``STATE_NAMES`` (a copy of filterpy's x)."""
        return self.kf.x[:, 0].copy()

    @property
    def covariance(self) -> np.ndarray:
        """The covariance P of x (a copy of filterpy's P)."""
        return self.kf.P.copy()

    @property
    def charges_c(self) -> tuple[float, float, float]:
        """(q_b, q_cp, q_cs) [C]: the state of the *configured* circuit at the estimated SOC
        (what the powertrain's level-flight solve and the endurance of that circuit take)."""
        qb, qcp, qcs = self.kf.x.ravel().tolist()[:3]
        return (qb, qcp, qcs)

    @property
    def charge_covariance_c2(self) -> np.ndarray:
        """The (q_b, q_cp, q_cs) block of P [C^2] (a copy)."""
        return self.kf.P[:3, :3].copy()

    def set_state(self, x, P) -> None:
        """Set x (``N_STATES``, units in ``STATE_NAMES``) and P directly (a resumed state
        file, a test); the filter counts as initialised."""
        n = self.N_STATES
        xa = np.array([float(v) for v in x], dtype=float).reshape(n, 1)
        Pa = np.array(P, dtype=float)
        if Pa.shape != (n, n):
            raise ValueError(f"covariance of shape {Pa.shape}, expected ({n}, {n})")
        self.kf.x = xa
        self.kf.P = Pa
        self._reset_extra()
        self.initialized = True

    def _reset_extra(self) -> None:
        """What a subclass holds beyond x and P, reset with a new state."""

    def inflate_soc_variance(self, var_c2: float) -> None:
        """Add ``var_c2`` [C^2] to the variance of q_b (the SOC sigma times C_max, squared):
        an uncertainty the model's inputs did not carry (an input gap, a fault)."""
        self.kf.P[0, 0] += float(var_c2)

    @property
    def gate_sigma(self) -> float:
        """The Mahalanobis gate on the voltage innovation [sigma]."""
        return math.sqrt(self._gate2)

    def set_gate(self, gate_sigma: float) -> None:
        """Innovation gate (NIS > gate_sigma^2 rejected) and the NIS monitor's clip,
        together: at construction and on a runtime change."""
        self._gate2 = gate_sigma ** 2
        self.monitor.set_gate(gate_sigma)

    def reconfigure(self, config: EstimatorConfig) -> None:
        """Take new settings while running: only the ``runtime_changeable`` ones (gate,
        reserve SOC, k of the bounds) may differ from the filter's; anything else needs a new
        filter (ValueError naming the settings)."""
        fixed = [name for name, param in ESTIMATOR_PARAMS.items()
                 if not param.runtime_changeable
                 and getattr(config, name) != getattr(self.config, name)]
        if fixed:
            raise ValueError(f"filter settings {fixed} cannot change while running")
        self.config = config
        self.set_gate(config.gate_sigma)

    def predicted_voltage_v(self, current_a: float) -> float:
        """Terminal voltage [V] the filter predicts for ``current_a`` [A] at its state now."""
        raise NotImplementedError

    @property
    def soc(self) -> float:
        """Published SOC = s0 + x_0/C_max, clipped to [0, 1]."""
        return min(max(self.circuit.soc_at_charge(float(self.kf.x[0, 0])), 0.0), 1.0)

    @property
    def soc_sigma(self) -> float:
        """sigma_SOC = sqrt(P_00) / C_max."""
        return self._p_soc_sigma()

    def step(self, current_a: float, voltage_v: float, dt_s: float) -> bool:
        """One sample: predict over dt_s [s] with current_a [A], then update with voltage_v
        [V]; the first call initialises (no predict). False if the voltage was gated out."""
        if not self.initialized:
            self.initialize(voltage_v, current_a)
            return True
        self.predict(current_a, dt_s)
        return self.update(voltage_v, current_a)

    @property
    def nis_mean(self) -> float:
        return self.monitor.nis_mean

    @property
    def model_mismatch(self) -> bool:
        return self.monitor.mismatch

    @property
    def mismatch_text(self) -> str:
        """What the model-mismatch decision rests on, for the status text."""
        mon = self.monitor
        parts = [f"NIS={mon.nis_mean:.1f}"] if mon.nis_mismatch or not (
            mon.parameter_reason or mon.calibration_reason) else []
        parts += [r for r in (mon.parameter_reason, mon.calibration_reason) if r]
        return ", ".join(parts)

    @property
    def calibration_fault(self) -> str:
        """'' or the sensor calibration fault the data contradict (the adaptive filter's
        calibration check, filters.calibration), for the ``faults`` diagnostic."""
        return self.monitor.calibration_reason

    @property
    def mismatch_soc_sigma(self) -> float:
        """The SOC sigma floor held because of model mismatch (0 when the model fits)."""
        return self.monitor.sigma_floor

    @property
    def mismatch_held(self) -> bool:
        """A model mismatch is flagged now, or the sigma it widened is still held (decaying)."""
        return self.monitor.mismatch or self.monitor.sigma_floor > 0.0

    # ---- initialisation ---------------------------------------------------------------------
    def _initial_charges(self, voltage_v: float, current_a: float, soc: float | None):
        """(SOC, q_b, q_cp, q_cs, C_cp(SOC)) from a given SOC, else from the voltage.

        |I| < rest_current_threshold_a: SOC = OCV^-1(V_t + I R_i) (rested, RC empty);
        otherwise SOC = OCV^-1(V_t + I (R_i + R_s + R_cp)) with the RC pairs at their
        steady state for I (a guess; the large initial sigma lets the filter correct it).
        """
        c, cfg = self.circuit, self.config
        soc = self._soc0 if soc is None else soc
        rested = abs(current_a) < cfg.rest_current_threshold_a
        if soc is None:
            r = c.r_i_ohm if rested else c.dc_resistance_ohm()
            soc = c.soc_from_rest_voltage(voltage_v + current_a * r)
        s = float(soc)
        ccp = c.polarization_capacitance_f(s)
        if rested:
            qcp = qcs = 0.0
        else:
            qcp = current_a * c.polarization_resistance_ohm(s) * ccp
            qcs = current_a * c.tau_s_s
        return s, c.charge_at_soc(s), qcp, qcs, ccp

    def _initial_variances(self, ccp: float) -> tuple[float, float, float]:
        """Initial variances of (q_b, q_cp, q_cs) [C^2] (C_cp = ``ccp`` at the initial SOC)."""
        c, cfg = self.circuit, self.config
        return ((cfg.initial_soc_sigma * c.capacity_c) ** 2, (cfg.initial_vcp_sigma_v * ccp) ** 2,
                (cfg.initial_vcs_sigma_v * c.c_s_f) ** 2)

    # ---- the filterpy steps and what surrounds them -----------------------------------------
    def _predict_filterpy(self, dt_s: float) -> None:
        """filterpy's predict (x <- ``kf.x_next``, P <- F P F^T + Q), q_b bounded to SOC
        [-0.1, 1.1] as after an update (a gap predicted with a held current can draw more
        than the pack holds: carried on, the SOC-dependent R_cp overflowed into a NaN state),
        then the SOC-sigma floor."""
        self.kf.predict()
        self._bound_charge()
        self._dt_last = dt_s
        self._advance_floor(dt_s)

    def _gate(self, nu: float, S: float, R: float, r_base: float) -> bool:
        """Record the innovation ``nu`` (variance ``S``; ``R`` = ``r_base`` x the monitor's R
        scale), feed the NIS monitor, and gate: False if this update is to be skipped
        (NIS > gate_sigma^2, until max_consecutive_rejections in a row force one)."""
        self.innovation_v = nu
        self.innovation_var_v2 = S
        self.nis = nu * nu / S
        self.monitor.observe(nu * nu / (S - R + r_base), self._dt_last)
        self._dt_last = 0.0
        if self.nis > self._gate2:
            self._consecutive_rej += 1
            if self._consecutive_rej <= self.config.max_consecutive_rejections:
                self.n_rejected += 1
                return False
            self.n_forced += 1
        self._consecutive_rej = 0
        return True

    def _update_joseph(self, H: np.ndarray, nu: float, R: float, held=()) -> np.ndarray:
        """The update of the scalar voltage about the last linearisation point in Joseph form
        (:func:`~uav_prop_model.battery.kernel.joseph_scalar_update`; H: the row (N_STATES,),
        ``nu`` = z - the linearised prediction [V], R [V^2], the gains of ``held`` 0), written
        into filterpy's x and P; returns the gain K (N_STATES,)."""
        kf = self.kf
        x, kf.P, K = joseph_scalar_update(kf.P, H, nu, R, kf.x[:, 0], held)
        kf.x = x.reshape(self.N_STATES, 1)
        return K

    def _bound_charge(self) -> float:
        """q_b (x_0) bounded to SOC [-0.1, 1.1] in filterpy's x; returns it [C]."""
        x = self.kf.x
        qb = float(x[0, 0])
        if not self._qb_lo <= qb <= self._qb_hi:
            qb = min(max(qb, self._qb_lo), self._qb_hi)
            x[0, 0] = qb
        return qb

    def _after_update(self) -> float:
        """q_b bounded to SOC [-0.1, 1.1], P symmetrised with its diagonal floored, the
        mismatch floor applied; counts the update. Returns q_b [C]."""
        kf = self.kf
        qb = self._bound_charge()
        P = kf.P + kf.P.T
        P *= 0.5
        np.maximum(P, self._p_floor, out=P)      # the diagonal floored
        kf.P = P
        if self.monitor.sigma_floor > 0.0:
            self._apply_floor()
        self.n_updates += 1
        return qb

    # ---- consistency ------------------------------------------------------------------------
    def _advance_floor(self, dt_s: float) -> None:
        """After a predict over dt_s: move the mismatch SOC-sigma floor and apply it."""
        mon = self.monitor
        if mon.mismatch or mon.sigma_floor > 0.0:
            mon.advance_floor(self._p_soc_sigma(), dt_s, self._sig_cap)
            self._apply_floor()

    def _p_soc_sigma(self) -> float:
        """The SOC sigma held in P (which the floor acts on); :class:`~.fixed.BatteryEKF`
        publishes more (its consider terms)."""
        return math.sqrt(max(float(self.kf.P[0, 0]), 0.0)) / self.circuit.capacity_c

    def _apply_floor(self) -> None:
        """P_00 >= (sigma_floor C_max)^2; the row/column of x_0 scaled with it (keeping the
        correlations)."""
        P = self.kf.P
        fl = self.monitor.sigma_floor * self.circuit.capacity_c
        p00 = float(P[0, 0])
        if fl <= 0.0 or p00 >= fl * fl:
            return
        g = fl / math.sqrt(max(p00, 1e-30))
        P[0, :] *= g
        P[:, 0] *= g
        P[0, 0] = fl * fl
