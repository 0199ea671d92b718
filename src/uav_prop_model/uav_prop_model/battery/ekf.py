r"""Extended Kalman filter of the battery state (SOC) on the equivalent circuit.

Model (see :mod:`uav_prop_model.battery.circuit`): state x = (q_b, q_cp, q_cs) [C], input the
measured battery current I [A] (> 0 discharging), measurement the terminal voltage V_t [V].
The discrete process model is exactly the integrator the simulation uses,
x_{k+1} = f(x_k, I_k, dt) = :meth:`BatteryCircuit.step_scalar`, and the measurement is
h(x, I) = V_p(x) - I R_i.

Jacobians
---------
Notation: s = SOC = s0 + q_b/C_max (s0 = 1 - q_max/C_max); primes are d/ds;
C_b' = Cb1 + 2 Cb2 s + 3 Cb3 s^2, C_cp' = Ccp1 Ccp2 e^{Ccp2 s}, R_cp' = Rcp1 Rcp2 e^{Rcp2 s}.

*Measurement* (H = dh/dx, a 1x3 row)::

    V_p = q_b/C_b(s) - q_cp/C_cp(s) - q_cs/C_s
    H_0 = dV_p/dq_b  = 1/C_b - q_b C_b'/(C_b^2 C_max) + q_cp C_cp'/(C_cp^2 C_max)
    H_1 = dV_p/dq_cp = -1/C_cp
    H_2 = dV_p/dq_cs = -1/C_s

*Process* (F = df/dx). The step freezes i_b = I + V_p/R_p at the start and evaluates
tau_p = R_cp C_cp at the mid-step SOC s_m = s - i_b dt/(2 C_max)::

    q_b+  = q_b - i_b dt
    q_cp+ = a_p q_cp + b_p i_b,   a_p = exp(-dt/tau_p),  b_p = (1 - a_p) tau_p
    q_cs+ = a_s q_cs + b_s i_b,   a_s = exp(-dt/tau_s),  b_s = (1 - a_s) tau_s

With g = di_b/dx = H/R_p (the parasitic current is V_p/R_p) and
ds_m/dx = (e_0 - g dt/2)/C_max::

    F_0. = e_0 - dt g
    F_1. = a_p e_1 + b_p g + (dq_cp+/dtau_p) tau_p'(s_m) ds_m/dx
           dq_cp+/dtau_p = q_cp a_p dt/tau_p^2 + i_b (1 - a_p - a_p dt/tau_p)
           tau_p'(s)     = R_cp' C_cp + R_cp C_cp'
    F_2. = a_s e_2 + b_s g

*Input* (G = df/dI, used to map current-sensor noise into Q): since di_b/dI = 1 and
ds_m/dI = -dt/(2 C_max)::

    G = (-dt,  b_p - (dq_cp+/dtau_p) tau_p'(s_m) dt/(2 C_max),  b_s)

The Jacobians are checked against central finite differences in the tests.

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
consistency monitor (:class:`NisMonitor`, model-mismatch detection):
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
consider terms (BatteryEKF only, :mod:`uav_prop_model.battery.consider`): the sensitivity M
          of the error to the pack's resistance and capacity errors is propagated with the
          gain above (the estimate is unchanged); sigma_SOC = sqrt(P_00 + (M V M^T)_00 +
          (moved_soc C_max)^2)/C_max, S and the NIS include (H M + H_p) V (H M + H_p)^T,
          and while a mismatch is flagged V grows by lambda^2 and the SOC the voltage moves
          is summed into moved_soc (NisMonitor.observe_correction).

Two implementations give the same numbers: :class:`BatteryEKF` (hand-rolled on plain
floats, the fast path) and :class:`~.ekf_oracle.FilterpyBatteryEKF` built on
``filterpy.kalman.ExtendedKalmanFilter`` (the reference; its ``update`` uses the same
Joseph form; :mod:`.ekf_oracle`). ``python -m uav_prop_model.battery.ekf_oracle`` prints the
timings of both.
"""
from __future__ import annotations

import math

import numpy as np

from .circuit import BatteryCircuit
from .consider import ConsiderSensitivity
from .endurance import endurance_quasi_steady, forward_endurance
from .ekf_config import ESTIMATOR_SPECS, EstimatorConfig
from .jacobians import (_iterated_linearization, _step_jac, _symmetrize_floor,
                        measurement_jacobian, step_and_jacobians)
from .nis_monitor import NisMonitor

__all__ = ["EstimatorConfig", "ESTIMATOR_SPECS", "BatteryEKF", "NisMonitor",
           "step_and_jacobians", "measurement_jacobian"]


# ---- what BatteryEKF and AdaptiveBatteryEKF share ----------------------------------------------
class _FilterCommon:
    """The parts of :class:`BatteryEKF` and
    :class:`~uav_prop_model.battery.ekf_adaptive.AdaptiveBatteryEKF` that are the same logic:
    the constants derived from :class:`EstimatorConfig`, the initial charges, the innovation
    record and NIS gate, and the NIS monitor with its SOC-sigma floor.

    A subclass provides ``soc_sigma`` and ``_apply_floor`` (which use its own storage of P).
    """

    def _init_common(self, circuit: BatteryCircuit, config: EstimatorConfig | None,
                     soc0: float | None) -> None:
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
        self._qsoc = (cfg.process_noise_soc_per_sqrt_s * c._cmax) ** 2
        self._qcs = (cfg.process_noise_vcs_v_per_sqrt_s * c._cs) ** 2
        self.monitor = NisMonitor(cfg)
        self.set_gate(cfg.gate_sigma)
        self._sig_cap = cfg.mismatch_max_soc_sigma
        self._dt_last = 0.0
        # the state is bounded to SOC [-0.1, 1.1] (a margin: a filter clipped exactly at a
        # bound cannot absorb its own overshoot and turns inconsistent); published [0, 1]
        self._qb_lo, self._qb_hi = c._qb_of_soc(-0.1), c._qb_of_soc(1.1)

    def set_gate(self, gate_sigma: float) -> None:
        """Innovation gate (NIS > gate_sigma^2 rejected) and the NIS monitor's clip,
        together: at construction and on a runtime change."""
        self._gate2 = gate_sigma ** 2
        self.monitor.set_gate(gate_sigma)

    # -- initialisation --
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
            r = c._ri if rested else c.dc_resistance_ohm()
            soc = c.soc_from_rest_voltage(voltage_v + current_a * r)
        s = float(soc)
        ccp = c._ccp(s)
        if rested:
            qcp = qcs = 0.0
        else:
            qcp = current_a * c._rcp(s) * ccp
            qcs = current_a * c._tau_s
        return s, c._qb_of_soc(s), qcp, qcs, ccp

    def _initial_variances(self, ccp: float) -> tuple[float, float, float]:
        """Initial variances of (q_b, q_cp, q_cs) [C^2] (C_cp = ``ccp`` at the initial SOC)."""
        c, cfg = self.circuit, self.config
        return ((cfg.initial_soc_sigma * c._cmax) ** 2, (cfg.initial_vcp_sigma_v * ccp) ** 2,
                (cfg.initial_vcs_sigma_v * c._cs) ** 2)

    # -- innovation and gate --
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

    # -- consistency --
    def _advance_floor(self, dt_s: float) -> None:
        """After a predict over dt_s: move the mismatch SOC-sigma floor and apply it."""
        mon = self.monitor
        if mon.mismatch or mon.sigma_floor > 0.0:
            mon.advance_floor(self._p_soc_sigma(), dt_s, self._sig_cap)
            self._apply_floor()

    def _p_soc_sigma(self) -> float:
        """The SOC sigma held in P (which the floor acts on); :class:`BatteryEKF` publishes
        more (its consider terms)."""
        return self.soc_sigma

    def _floor_gain(self, p_qb: float) -> tuple[float, float | None]:
        """(f, g): f = sigma_floor C_max [C]; g = f / sqrt(P_qb,qb), the factor for the q_b
        row/column of P, or None where the floor is 0 or P_qb,qb already >= f^2."""
        fl = self.monitor.sigma_floor * self.circuit._cmax
        if fl <= 0.0 or p_qb >= fl * fl:
            return fl, None
        return fl, fl / math.sqrt(max(p_qb, 1e-30))

    @property
    def nis_mean(self) -> float:
        return self.monitor.nis_mean

    @property
    def model_mismatch(self) -> bool:
        return self.monitor.mismatch

    @property
    def mismatch_soc_sigma(self) -> float:
        """The SOC sigma floor held because of model mismatch (0 when the model fits)."""
        return self.monitor.sigma_floor

    @property
    def mismatch_held(self) -> bool:
        """A model mismatch is flagged now, or the sigma it widened is still held (decaying)."""
        return self.monitor.mismatch or self.monitor.sigma_floor > 0.0


# ---- the fast hand-rolled filter -------------------------------------------------------------
class BatteryEKF(_FilterCommon):
    """3-state EKF of the battery charges; SOC with sigma, innovation, NIS, gating.

    Usage per sample (e.g. 10 Hz): ``ekf.step(current_a, voltage_v, dt_s)``; the first call
    initialises the state (see :meth:`initialize`) and does no predict.
    """

    def __init__(self, circuit: BatteryCircuit, config: EstimatorConfig | None = None,
                 soc0: float | None = None):
        self._init_common(circuit, config, soc0)
        self.x = np.zeros(3)
        self.P = np.zeros((3, 3))
        self._xs = (0.0, 0.0, 0.0)
        self._P = ((0.0,) * 3,) * 3
        cfg, c = self.config, circuit
        self._r_meas = cfg.measurement_noise_v ** 2 + (c._ri * cfg.current_noise_a) ** 2
        self._floor_qb = (cfg.min_soc_sigma * c._cmax) ** 2
        self._n_iter = int(cfg.update_iterations)
        self.consider = ConsiderSensitivity(cfg.consider_resistance_rel_std,
                                            cfg.consider_capacity_rel_std)

    # -- initialisation --
    def initialize(self, voltage_v: float, current_a: float, soc: float | None = None) -> None:
        """Set x, P from a given SOC, else from the voltage (see :meth:`_initial_charges`)."""
        _, qb, qcp, qcs, ccp = self._initial_charges(voltage_v, current_a, soc)
        v0, v1, v2 = self._initial_variances(ccp)
        self._xs = (qb, qcp, qcs)
        self._P = ((v0, 0.0, 0.0), (0.0, v1, 0.0), (0.0, 0.0, v2))
        self.consider.reset()
        self.initialized = True
        self._publish()

    def set_state(self, x, P) -> None:
        """Set the state [C] and covariance [C^2] directly."""
        self._xs = tuple(float(v) for v in x)
        self._P = tuple(tuple(float(v) for v in row) for row in np.asarray(P))
        self.consider.reset()
        self.initialized = True
        self._publish()

    def _publish(self) -> None:
        self.x = np.array(self._xs)
        self.P = np.array(self._P)

    # -- filter --
    def process_noise(self, soc: float, G, dt_s: float):
        """Q (3x3 nested tuples) for one step of dt_s [s]."""
        c, cfg = self.circuit, self.config
        qcp = (cfg.process_noise_vcp_v_per_sqrt_s * c._ccp(soc)) ** 2
        vi = self._var_i
        g0, g1, g2 = G
        return ((self._qsoc * dt_s + vi * g0 * g0, vi * g0 * g1, vi * g0 * g2),
                (vi * g1 * g0, qcp * dt_s + vi * g1 * g1, vi * g1 * g2),
                (vi * g2 * g0, vi * g2 * g1, self._qcs * dt_s + vi * g2 * g2))

    def predict(self, current_a: float, dt_s: float, publish: bool = True) -> None:
        """x <- f(x, I, dt); P <- F P F^T + Q."""
        qb, qcp, qcs = self._xs
        xn, F, G, Fp = _step_jac(self.circuit, qb, qcp, qcs, current_a, dt_s)
        if self.consider.active:
            self.consider.predict(F, Fp)
        Q = self.process_noise(self.circuit._soc_of_qb(qb), G, dt_s)
        P = self._P
        # FP = F P
        FP = tuple(tuple(Fr[0] * P[0][j] + Fr[1] * P[1][j] + Fr[2] * P[2][j] for j in range(3))
                   for Fr in F)
        self._P = tuple(tuple(FP[i][0] * F[j][0] + FP[i][1] * F[j][1] + FP[i][2] * F[j][2]
                              + Q[i][j] for j in range(3)) for i in range(3))
        self._xs = xn
        self._dt_last = dt_s
        self._advance_floor(dt_s)
        if publish:
            self._publish()

    def _apply_floor(self) -> None:
        """P_qb,qb >= (sigma_floor C_max)^2; the q_b row/column scaled with it."""
        P = self._P
        fl, g = self._floor_gain(P[0][0])
        if g is None:
            return
        self._P = ((fl * fl, P[0][1] * g, P[0][2] * g),
                   (P[1][0] * g, P[1][1], P[1][2]),
                   (P[2][0] * g, P[2][1], P[2][2]))

    @property
    def mismatch_held(self) -> bool:
        return super().mismatch_held or self.consider.scale > 1.0 or \
            self.monitor.moved_soc != 0.0

    def _p_soc_sigma(self) -> float:
        return math.sqrt(max(self._P[0][0], 0.0)) / self.circuit._cmax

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
        """The shared SOC-sigma floor, then the consider scale lambda (battery_consider)."""
        super()._advance_floor(dt_s)
        self.monitor.decay_moved(dt_s)
        if self.consider.active:
            mon = self.monitor
            self.consider.advance(mon.mismatch, self.soc_sigma, self._sig_cap, dt_s,
                                  mon.tau_s, mon.decay_s)

    def update(self, voltage_v: float, current_a: float, publish: bool = True) -> bool:
        """Measurement update with the terminal voltage; returns False if gated out."""
        P = self._P
        mon = self.monitor
        R = self._r_meas * mon.r_scale
        nu0, S0, xi, H, hlin = _iterated_linearization(
            self.circuit, self._xs, P, voltage_v, current_a, R, self._n_iter)
        con = self.consider
        if con.active:   # the innovation's variance includes the consider parameters'
            g, var_c = con.innovation(H, -current_a * self.circuit._ri)
            S0 += var_c
        if not self._gate(nu0, S0, R, self._r_meas):
            return False
        h0, h1, h2 = H
        p0 = P[0][0] * h0 + P[0][1] * h1 + P[0][2] * h2
        p1 = P[1][0] * h0 + P[1][1] * h1 + P[1][2] * h2
        p2 = P[2][0] * h0 + P[2][1] * h1 + P[2][2] * h2
        S = h0 * p0 + h1 * p1 + h2 * p2 + R
        nu = voltage_v - hlin
        K = (p0 / S, p1 / S, p2 / S)
        if con.active:
            con.update(K, g)
        qb0, qcp, qcs = self._xs
        qb = min(max(qb0 + K[0] * nu, self._qb_lo), self._qb_hi)   # SOC in [-0.1, 1.1]
        self._xs = (qb, qcp + K[1] * nu, qcs + K[2] * nu)
        mon.observe_correction((qb - qb0) / self.circuit._cmax)
        # Joseph form: A = I - K H;  P = A P A^T + R K K^T
        A = tuple(tuple((1.0 if i == j else 0.0) - K[i] * H[j] for j in range(3))
                  for i in range(3))
        AP = tuple(tuple(Ar[0] * P[0][j] + Ar[1] * P[1][j] + Ar[2] * P[2][j] for j in range(3))
                   for Ar in A)
        Pn = [[AP[i][0] * A[j][0] + AP[i][1] * A[j][1] + AP[i][2] * A[j][2] + R * K[i] * K[j]
               for j in range(3)] for i in range(3)]
        self._P = _symmetrize_floor(Pn, self._floor_qb)
        if mon.sigma_floor > 0.0:
            self._apply_floor()
        self.n_updates += 1
        if publish:
            self._publish()
        return True

    def step(self, current_a: float, voltage_v: float, dt_s: float) -> bool:
        """One sample: predict over dt_s with current_a, then update with voltage_v."""
        if not self.initialized:
            self.initialize(voltage_v, current_a)
            return True
        self.predict(current_a, dt_s, publish=False)
        ok = self.update(voltage_v, current_a, publish=False)
        self._publish()
        return ok

    # -- outputs --
    @property
    def soc(self) -> float:
        """Published SOC, clipped to [0, 1]."""
        return min(max(self.circuit._soc_of_qb(self._xs[0]), 0.0), 1.0)

    @property
    def qb_sigma_c(self) -> float:
        """1-sigma of q_b [C]: the filter's P_qb,qb, the consider parameters' variance
        (M V M^T)_00 (battery_consider) and, after a model mismatch, the SOC the voltage
        moved while the model did not fit (NisMonitor.moved_soc, decaying once it fits):
        the voltage of such a pack cannot be told from a SOC change, so the estimate is that
        uncertain."""
        mv = self.monitor.moved_soc * self.circuit._cmax
        return math.sqrt(max(self._P[0][0] + self.consider.qb_var() + mv * mv, 0.0))

    @property
    def soc_sigma(self) -> float:
        """sigma_SOC = qb_sigma_c / C_max (noise and the consider parameters)."""
        return self.qb_sigma_c / self.circuit._cmax

    def endurance_bounds(self, power_w: float, reserve_soc: float | None = None,
                         k_sigma: float | None = None, **kwargs) -> tuple[float, float, float]:
        """(estimate, lower, upper) endurance [s] at constant ``power_w`` [W].

        Constant-power discharge from the estimated state and from the state with q_b
        shifted by -/+ k sigma_qb (SOC -/+ k sigma_SOC, clipped to [0, 1]); the RC charges
        are kept. All three from one quasi-steady evaluation
        (:func:`~uav_prop_model.battery.endurance.endurance_quasi_steady`, the fast path of the forward
        simulation, within 0.5 % or 5 s of it; it falls back to the simulation where its
        approximation does not hold). Step-control keywords of :func:`forward_endurance`
        (``dsoc_per_step``, ``dt_min_s``, ``dt_max_s``) select the forward simulation itself.
        k defaults to ``bounds_k_sigma`` (2: ~95 % two-sided for a Gaussian SOC error). Only
        the SOC uncertainty is reflected, not that of the load.
        """
        cfg, c = self.config, self.circuit
        res = cfg.reserve_soc if reserve_soc is None else reserve_soc
        k = cfg.bounds_k_sigma if k_sigma is None else k_sigma
        qb, qcp, qcs = self._xs
        dq = k * self.qb_sigma_c
        lo_q, hi_q = c._qb_of_soc(0.0), c._qb_of_soc(1.0)
        states = [(min(max(q, lo_q), hi_q), qcp, qcs) for q in (qb, qb - dq, qb + dq)]
        if kwargs.keys() <= {"v_cutoff_v", "horizon_s"}:
            out = [r.endurance_s for r in endurance_quasi_steady(c, states, power_w, res,
                                                                  **kwargs)]
        else:
            out = [forward_endurance(c, x, power_w, res, **kwargs).endurance_s for x in states]
        return out[0], out[1], out[2]


# ---- filterpy reference ----------------------------------------------------------------------
