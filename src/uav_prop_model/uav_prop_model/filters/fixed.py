r"""Extended Kalman filter of the battery state (SOC) on the equivalent circuit.

Model: state x = (q_b, q_cp, q_cs) [C] of the equivalent circuit
(:mod:`uav_prop_model.battery.circuit`), input the measured battery current I [A] (> 0
discharging), measurement the terminal voltage V_t = V_p(x) - I R_i [V]. The process model is
exactly the simulator's step, and it and its Jacobians F = df/dx, G = df/dI, H = dh/dx and the
consider sensitivities F_p come from the one kernel, :mod:`uav_prop_model.battery.kernel`
(there with the equations), at the configured pack's scales k_c = k_r = k_s = 1.

Filter
------
predict:  x <- f(x, I, dt);  P <- F P F^T + Q,
          Q = diag((s_soc C_max)^2, (s_vcp C_cp)^2, (s_vcs C_s)^2) dt + s_I^2 G G^T
update:   nu = V_meas - h(x, I);  S = H P H^T + R,  R = s_V^2 + (R_i s_I)^2
          gate: reject if |nu|/sqrt(S) > gate_sigma (counted; after
          ``max_consecutive_rejections`` in a row the next sample is accepted anyway)
          K = P H^T / S;  x <- x + K nu
          Iterated (Gauss-Newton) form, ``update_iterations`` > 1: H and h are re-linearised
          at x_i = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)) until q_b moves < 1e-9 C_max; the
          OCV curve is curved enough that a plain EKF overshoots a 30-point SOC error (to
          SOC > 1) and then becomes overconfident. With small innovations it stops after
          the second linearisation and equals the plain EKF to ~1e-9 C.
          P <- (I - K H) P (I - K H)^T + K R K^T          (Joseph form, as filterpy)
          P <- (P + P^T)/2, diagonal floored               (keeps P symmetric PD)
          q_b is bounded to SOC in [-0.1, 1.1] after every update; the published SOC is
          clipped to [0, 1].
consistency monitor (:class:`~.consistency.NisMonitor`, model-mismatch detection):
          nis_mean <- running mean of min(NIS, 4 gate^2) over ``nis_window_s`` (every
          voltage sample, gated ones included; NIS with the *base* R). Expected ~1 (less if
          the configured noise is conservative). nis_mean > ``nis_mismatch_threshold``: the
          model does not fit the pack -> ``model_mismatch`` (cleared below half the
          threshold), and while it lasts
            sigma_floor <- max(sigma_floor, sigma_SOC) exp(dt/mismatch_inflation_tau_s),
                           at most ``mismatch_max_soc_sigma``
            R <- R nis_mean      (covariance matching: the voltage is worth what it explains)
          once it fits again the floor decays: sigma_floor <- sigma_floor
          exp(-dt/mismatch_decay_tau_s). After every predict and update P_qb,qb >=
          (sigma_floor C_max)^2 (the other entries scaled with it, keeping correlations), so
          the voltage cannot make the SOC confident while the model is known not to fit:
          sigma grows honestly instead of a confident wrong SOC (the estimate is then
          flagged and, above the node's max_valid_soc_std, not valid).
outputs:  SOC = s0 + q_b/C_max (in [0, 1]),  sigma_SOC = sqrt(P_00)/C_max, NIS = nu^2/S.
consider terms (BatteryEKF only, :mod:`uav_prop_model.filters.consider`): the sensitivity M
          of the error to the pack's resistance and capacity errors is propagated with the
          gain above (the estimate is unchanged); sigma_SOC = sqrt(P_00 + (M V M^T)_00 +
          (moved_soc C_max)^2)/C_max, S and the NIS include (H M + H_p) V (H M + H_p)^T,
          and while a mismatch is flagged V grows by lambda^2 and the SOC the voltage moves
          is summed into moved_soc (NisMonitor.observe_correction).

Built on ``filterpy.kalman.ExtendedKalmanFilter`` through the core both filters share
(:class:`~.core.CircuitFilter`: filterpy holds x and P, does F P F^T + Q and the final
Joseph-form update; this class supplies the circuit step with its Jacobians, Q, R, the
iterated linearisation point and the consider terms).
"""
from __future__ import annotations

import math

import numpy as np

from ..battery.circuit import BatteryCircuit
from .consider import ConsiderSensitivity
from ..battery.endurance import endurance_quasi_steady, forward_endurance
from .settings import ESTIMATOR_PARAMS, EstimatorConfig
from .core import CircuitFilter
from ..battery.kernel import consider_step_jacobian, iterated_linearization, scaled_step_jacobians

__all__ = ["EstimatorConfig", "ESTIMATOR_PARAMS", "BatteryEKF"]


# ---- the fixed-parameter filter ---------------------------------------------------------------
class BatteryEKF(CircuitFilter):
    """3-state EKF of the battery charges (q_b, q_cp, q_cs) [C]; SOC with sigma (noise and
    the consider parameters), innovation, NIS, gating; interface of
    :class:`~.core.CircuitFilter`.

    Usage per sample (e.g. 10 Hz): ``ekf.step(current_a, voltage_v, dt_s)``; the first call
    initialises the state (see :meth:`initialize`) and does no predict.
    """

    def __init__(self, circuit: BatteryCircuit, config: EstimatorConfig | None = None,
                 soc0: float | None = None):
        super().__init__(circuit, config, soc0)
        cfg, c = self.config, circuit
        self._r_meas = cfg.measurement_noise_v ** 2 + (c.r_i_ohm * cfg.current_noise_a) ** 2
        self._qcp_density = cfg.process_noise_vcp_v_per_sqrt_s ** 2
        self.consider = ConsiderSensitivity(cfg.consider_resistance_rel_std,
                                            cfg.consider_capacity_rel_std)

    # -- initialisation --
    def initialize(self, voltage_v: float, current_a: float, soc: float | None = None) -> None:
        """Set x, P from a given SOC, else from the voltage (see ``_initial_charges``)."""
        _, qb, qcp, qcs, ccp = self._initial_charges(voltage_v, current_a, soc)
        self.set_state((qb, qcp, qcs), np.diag(self._initial_variances(ccp)))

    def _reset_extra(self) -> None:
        self.consider.reset()

    # -- filter --
    def process_noise(self, soc: float, G, dt_s: float) -> tuple:
        """Q for one step of dt_s [s] at ``soc`` (G = df/dI), row-major as 9 floats [C^2]."""
        qcp = self._qcp_density * self.circuit.polarization_capacitance_f(soc) ** 2
        vi = self._var_i
        g0, g1, g2 = G
        return (self._qsoc * dt_s + vi * g0 * g0, vi * g0 * g1, vi * g0 * g2,
                vi * g1 * g0, qcp * dt_s + vi * g1 * g1, vi * g1 * g2,
                vi * g2 * g0, vi * g2 * g1, self._qcs * dt_s + vi * g2 * g2)

    def predict(self, current_a: float, dt_s: float) -> None:
        """x <- f(x, I, dt); P <- F P F^T + Q (filterpy's predict)."""
        kf = self.kf
        qb, qcp, qcs = kf.x.ravel().tolist()
        xn, F, G, Fk = scaled_step_jacobians(self.circuit, qb, qcp, qcs, current_a, dt_s)
        if self.consider.active:
            self.consider.predict(F, consider_step_jacobian(Fk))
        kf.x_next[:, 0] = xn
        kf.F.flat[:] = F[0] + F[1] + F[2]                # filterpy's F and Q, in place
        kf.Q.flat[:] = self.process_noise(self.circuit.soc_at_charge(qb), G, dt_s)
        self._predict_filterpy(dt_s)

    @property
    def mismatch_held(self) -> bool:
        return super().mismatch_held or self.consider.scale > 1.0 or \
            self.monitor.moved_soc != 0.0

    def uncertainty_state(self) -> dict:
        """What the published sigma holds beyond P, for a state file: the consider terms
        (M, lambda) and the mismatch evidence (moved SOC, SOC-sigma floor)."""
        mon = self.monitor
        return {"consider": self.consider.as_dict(), "mismatch_moved_soc": mon.moved_soc,
                "mismatch_soc_sigma_floor": mon.sigma_floor}

    def restore_uncertainty(self, d) -> str:
        """Restore :meth:`uncertainty_state` (after :meth:`set_state`); '' when done, else
        why it was ignored (then the sigma is P's and the consider terms restart at 0)."""
        if not isinstance(d, dict):
            return "no uncertainty state"
        why = self.consider.restore(d.get("consider"))
        if why:
            return why
        try:
            moved = float(d["mismatch_moved_soc"])
            floor = float(d["mismatch_soc_sigma_floor"])
        except (TypeError, KeyError, ValueError) as exc:
            return f"mismatch state malformed ({type(exc).__name__}: {exc})"
        if not (math.isfinite(moved) and abs(moved) <= 2.0 and 0.0 <= floor <= 1.0):
            return "mismatch state out of range"
        self.monitor.moved_soc, self.monitor.sigma_floor = moved, floor
        return ""

    def _advance_floor(self, dt_s: float) -> None:
        """The shared SOC-sigma floor, the decay of the SOC the voltage moved, then the
        consider scale lambda (battery_consider); each only where it can change."""
        mon = self.monitor
        if mon.mismatch or mon.sigma_floor > 0.0:
            CircuitFilter._advance_floor(self, dt_s)
        if mon.moved_soc != 0.0:
            mon.decay_moved(dt_s)
        if self.consider.active and (mon.mismatch or self.consider.scale != 1.0):
            self.consider.advance(mon.mismatch, self.soc_sigma, self._sig_cap, dt_s,
                                  mon.inflation_tau_s, mon.decay_tau_s)

    def update(self, voltage_v: float, current_a: float) -> bool:
        """Measurement update with the terminal voltage; returns False if gated out."""
        kf, c = self.kf, self.circuit
        x0 = kf.x.ravel().tolist()
        mon = self.monitor
        R = self._r_meas * mon.r_scale
        nu0, S0, _, H, hlin = iterated_linearization(
            c, x0, kf.P.tolist(), voltage_v, current_a, R, self._n_iter)
        con = self.consider
        if con.active:   # the innovation's variance includes the consider parameters'
            g, var_c = con.innovation(H, -current_a * c.r_i_ohm)
            S0 += var_c
        if not self._gate(nu0, S0, R, self._r_meas):
            return False
        K = self._update_joseph(np.array(H), voltage_v - hlin, R)
        if con.active:
            con.update(K.tolist(), g)
        qb = self._after_update()
        mon.observe_correction((qb - x0[0]) / c.capacity_c)
        return True

    def predicted_voltage_v(self, current_a: float) -> float:
        """V_t = V_p(x) - I R_i [V] at the state now for ``current_a`` [A]."""
        return self.circuit.terminal_voltage_v(self.charges_c, current_a)

    # -- outputs --
    @property
    def qb_sigma_c(self) -> float:
        """1-sigma of q_b [C]: the filter's P_qb,qb, the consider parameters' variance
        (M V M^T)_00 (battery_consider) and, after a model mismatch, the SOC the voltage
        moved while the model did not fit (NisMonitor.moved_soc, decaying once it fits):
        the voltage of such a pack cannot be told from a SOC change, so the estimate is that
        uncertain."""
        mv = self.monitor.moved_soc * self.circuit.capacity_c
        return math.sqrt(max(float(self.kf.P[0, 0]) + self.consider.qb_var() + mv * mv, 0.0))

    @property
    def soc_sigma(self) -> float:
        """sigma_SOC = qb_sigma_c / C_max (noise and the consider parameters)."""
        return self.qb_sigma_c / self.circuit.capacity_c

    def endurance_bounds(self, power_w: float, reserve_soc: float | None = None,
                         k_sigma: float | None = None, **kwargs) -> tuple[float, float, float]:
        """(estimate, lower, upper) endurance [s] at constant ``power_w`` [W].

        Constant-power discharge from the estimated state and from the state with q_b
        shifted by -/+ k sigma_qb (SOC -/+ k sigma_SOC, clipped to [0, 1]); the RC charges
        are kept. All three from one quasi-steady evaluation (:func:`endurance_quasi_steady`,
        the fast path of the forward simulation, within 0.5 % or 5 s of it; it falls back to
        the simulation where its approximation does not hold). Step-control keywords of
        :func:`forward_endurance` (``dsoc_per_step``, ``dt_min_s``, ``dt_max_s``) select the
        forward simulation itself. k defaults to ``bounds_k_sigma`` (2: ~95 % two-sided for a
        Gaussian SOC error). Only the SOC uncertainty is reflected, not that of the load.
        """
        cfg, c = self.config, self.circuit
        res = cfg.reserve_soc if reserve_soc is None else reserve_soc
        k = cfg.bounds_k_sigma if k_sigma is None else k_sigma
        qb, qcp, qcs = self.charges_c
        dq = k * self.qb_sigma_c
        lo_q, hi_q = c.charge_at_soc(0.0), c.charge_at_soc(1.0)
        states = [(min(max(q, lo_q), hi_q), qcp, qcs) for q in (qb, qb - dq, qb + dq)]
        if kwargs.keys() <= {"v_cutoff_v", "horizon_s"}:
            out = [r.endurance_s for r in endurance_quasi_steady(c, states, power_w, res,
                                                                  **kwargs)]
        else:
            out = [forward_endurance(c, x, power_w, res, **kwargs).endurance_s for x in states]
        return out[0], out[1], out[2]

