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
floats, the fast path) and :class:`FilterpyBatteryEKF` built on
``filterpy.kalman.ExtendedKalmanFilter`` (the reference; its ``update`` uses the same
Joseph form). ``python -m uav_prop_model.battery.ekf`` prints the timings of both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .circuit import BatteryCircuit
from .consider import ConsiderSensitivity
from ..config import ConfigError, ParamSpec, config_dir, load_params
from .endurance import endurance_quasi_steady, forward_endurance

__all__ = ["EstimatorConfig", "ESTIMATOR_SPECS", "BatteryEKF", "FilterpyBatteryEKF", "NisMonitor",
           "step_and_jacobians", "measurement_jacobian"]

ESTIMATOR_SPECS: dict[str, ParamSpec] = {
    "process_noise_soc_per_sqrt_s": ParamSpec("1/sqrt(s)", 0.0, 0.1, "SOC random-walk density"),
    "process_noise_vcp_v_per_sqrt_s": ParamSpec("V/sqrt(s)", 0.0, 1.0,
                                                "Rcp||Ccp voltage random-walk density"),
    "process_noise_vcs_v_per_sqrt_s": ParamSpec("V/sqrt(s)", 0.0, 1.0,
                                                "Rs||Cs voltage random-walk density"),
    "current_noise_a": ParamSpec("A", 0.0, 100.0, "1-sigma current-sensor noise"),
    "measurement_noise_v": ParamSpec("V", 1e-5, 10.0, "1-sigma terminal-voltage noise"),
    "gate_sigma": ParamSpec("-", 1.0, 1e6, "Mahalanobis gate on the voltage innovation"),
    "max_consecutive_rejections": ParamSpec("-", 1, 1e9, "forced accept after this many"),
    "rest_current_threshold_a": ParamSpec("A", 0.0, 100.0, "|I| below this is 'at rest'"),
    "initial_soc_sigma": ParamSpec("-", 1e-4, 2.0, "1-sigma of the initial SOC"),
    "initial_vcp_sigma_v": ParamSpec("V", 0.0, 10.0, "1-sigma of the initial Rcp||Ccp voltage"),
    "initial_vcs_sigma_v": ParamSpec("V", 0.0, 10.0, "1-sigma of the initial Rs||Cs voltage"),
    "min_soc_sigma": ParamSpec("-", 0.0, 0.1, "floor on the SOC 1-sigma"),
    "reserve_soc": ParamSpec("-", 0.0, 0.9, "SOC at which endurance/range are zero"),
    "bounds_k_sigma": ParamSpec("-", 0.0, 10.0, "k of the SOC -/+ k*sigma endurance bounds"),
    "update_iterations": ParamSpec("-", 1, 20, "max linearisations per update (1: plain EKF)"),
    "nis_window_s": ParamSpec("s", 0.1, 3600.0, "time constant of the running mean of the NIS"),
    "nis_mismatch_threshold": ParamSpec("-", 1.0, 1e6, "running-mean NIS above this: the "
                                        "model does not fit (covariance inflated, flagged)"),
    "mismatch_inflation_tau_s": ParamSpec("s", 0.1, 1e6, "e-folding time of the covariance "
                                          "inflation while the model does not fit"),
    "mismatch_max_soc_sigma": ParamSpec("-", 0.0, 1.0, "the inflation stops at this SOC sigma"),
    "mismatch_decay_tau_s": ParamSpec("s", 0.1, 1e6, "e-folding time of the SOC-sigma floor's "
                                      "decay once the model fits again"),
    "consider_resistance_rel_std": ParamSpec("-", 0.0, 5.0, "fixed filter: 1-sigma relative "
                                             "error of the configured pack resistance, a "
                                             "consider parameter (in sigma, not estimated)"),
    "consider_capacity_rel_std": ParamSpec("-", 0.0, 1.0, "fixed filter: 1-sigma relative error "
                                           "of the configured usable capacity, a consider "
                                           "parameter (in sigma, not estimated)"),
}


@dataclass(frozen=True)
class EstimatorConfig:
    """EKF tuning (see config/estimator.yaml for meaning and units of every field)."""

    process_noise_soc_per_sqrt_s: float = 2.0e-5
    process_noise_vcp_v_per_sqrt_s: float = 1.0e-3
    process_noise_vcs_v_per_sqrt_s: float = 2.0e-3
    current_noise_a: float = 0.1
    measurement_noise_v: float = 0.01
    gate_sigma: float = 5.0
    max_consecutive_rejections: int = 50
    rest_current_threshold_a: float = 0.5
    initial_soc_sigma: float = 0.35
    initial_vcp_sigma_v: float = 0.02
    initial_vcs_sigma_v: float = 0.1
    min_soc_sigma: float = 1.0e-4
    reserve_soc: float = 0.2
    bounds_k_sigma: float = 2.0
    update_iterations: int = 5
    nis_window_s: float = 30.0
    nis_mismatch_threshold: float = 8.0
    mismatch_inflation_tau_s: float = 10.0
    mismatch_max_soc_sigma: float = 0.5
    mismatch_decay_tau_s: float = 3600.0
    consider_resistance_rel_std: float = 0.3
    consider_capacity_rel_std: float = 0.1

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> "EstimatorConfig":
        """Load the ``estimator:`` section (default ``config_dir()/estimator.yaml``)."""
        path = Path(path) if path is not None else config_dir() / "estimator.yaml"
        vals = load_params(path, ESTIMATOR_SPECS, section="estimator")
        for key in ("max_consecutive_rejections", "update_iterations"):
            if vals[key] != int(vals[key]):
                raise ConfigError(f"{path} [estimator]: key '{key}' = {vals[key]!r} must be an "
                                  f"integer in {ESTIMATOR_SPECS[key].range_text()}")
            vals[key] = int(vals[key])
        return cls(**vals)

    @classmethod
    def from_dict(cls, values: dict) -> "EstimatorConfig":
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})


# ---- model functions with Jacobians (plain floats) -----------------------------------------
def _h_row(c: BatteryCircuit, qb: float, qcp: float, qcs: float):
    """(V_p, H_0, H_1, H_2) at the state."""
    cmax = c._cmax
    s = c._soc_off + qb / cmax
    cb = c._cb(s)
    dcb = c._dcb(s)
    ec = math.exp(c._ccp2 * s)
    ccp = c._ccp0 + c._ccp1 * ec
    dccp = c._ccp1 * c._ccp2 * ec
    vp = qb / cb - qcp / ccp - qcs / c._cs
    h0 = 1.0 / cb - qb * dcb / (cb * cb * cmax) + qcp * dccp / (ccp * ccp * cmax)
    return vp, h0, -1.0 / ccp, -1.0 / c._cs


def _step_jac(c: BatteryCircuit, qb: float, qcp: float, qcs: float, cur: float, dt: float):
    """Next state (3 floats), F (3x3 nested tuples), G (3 floats) and F_p (3x2: d/dp of the
    next state for the consider parameters p = (k_r - 1, k_c - 1), see
    :mod:`uav_prop_model.battery.consider`); see the module docstring."""
    cmax = c._cmax
    vp, h0, h1, h2 = _h_row(c, qb, qcp, qcs)
    irp = 1.0 / c._rp
    g0, g1, g2 = h0 * irp, h1 * irp, h2 * irp
    ib = cur + vp * irp
    sm = c._soc_off + qb / cmax - 0.5 * ib * dt / cmax
    er = math.exp(c._rcp2 * sm)
    rcp = c._rcp0 + c._rcp1 * er
    ec = math.exp(c._ccp2 * sm)
    ccp = c._ccp0 + c._ccp1 * ec
    taup = rcp * ccp
    dtaup = c._rcp1 * c._rcp2 * er * ccp + rcp * c._ccp1 * c._ccp2 * ec
    ap = math.exp(-dt / taup)
    bp = (1.0 - ap) * taup
    taus = c._tau_s
    as_ = math.exp(-dt / taus)
    bs = (1.0 - as_) * taus
    dq_dtau = qcp * ap * dt / (taup * taup) + ib * (1.0 - ap - ap * dt / taup)
    kk = dq_dtau * dtaup / cmax  # d q_cp+ / d(s_m * C_max)
    hdt = 0.5 * dt
    xn = (qb - ib * dt, ap * qcp + bp * ib, as_ * qcs + bs * ib)
    F = ((1.0 - dt * g0, -dt * g1, -dt * g2),
         (bp * g0 + kk * (1.0 - hdt * g0), ap + bp * g1 - kk * hdt * g1, bp * g2 - kk * hdt * g2),
         (bs * g0, bs * g1, as_ + bs * g2))
    G = (-dt, bp - kk * hdt, bs)
    dqs_dtau = qcs * as_ * dt / (taus * taus) + ib * (1.0 - as_ - as_ * dt / taus)
    ibdt = ib * dt
    Fp = ((0.0, ibdt), (dq_dtau * taup, kk * 0.5 * ibdt), (dqs_dtau * taus, 0.0))
    return xn, F, G, Fp


def step_and_jacobians(circuit: BatteryCircuit, x, current_a: float, dt_s: float):
    """(x_next, F, G) as numpy arrays: f(x, I, dt), df/dx (3x3), df/dI (3,)."""
    xn, F, G, _ = _step_jac(circuit, float(x[0]), float(x[1]), float(x[2]), float(current_a),
                            float(dt_s))
    return np.array(xn), np.array(F), np.array(G)


def consider_jacobians(circuit: BatteryCircuit, x, current_a: float, dt_s: float):
    """(F_p, H_p): d f/dp (3x2) [C] and d V_t/dp (2,) [V] for the consider parameters
    p = (k_r - 1, k_c - 1) at p = 0 (:mod:`uav_prop_model.battery.consider`)."""
    *_, Fp = _step_jac(circuit, float(x[0]), float(x[1]), float(x[2]), float(current_a),
                       float(dt_s))
    return np.array(Fp), np.array([-float(current_a) * circuit._ri, 0.0])


def measurement_jacobian(circuit: BatteryCircuit, x) -> np.ndarray:
    """H = dV_t/dx (1x3) [V/C]; independent of the current."""
    _, h0, h1, h2 = _h_row(circuit, float(x[0]), float(x[1]), float(x[2]))
    return np.array([[h0, h1, h2]])


# ---- consistency monitor -----------------------------------------------------------------------
class NisMonitor:
    """Running mean of the voltage NIS and the model-mismatch decision (see module docstring).

    ``observe(nis, dt_s)`` per voltage sample; ``nis_mean``, ``mismatch``, ``r_scale`` (factor
    on R while mismatched) and ``p_growth(dt_s)`` (factor on P for this step, 1 if fitting).
    """

    def __init__(self, cfg: EstimatorConfig):
        self.window_s = float(cfg.nis_window_s)
        self.threshold = float(cfg.nis_mismatch_threshold)
        self.tau_s = float(cfg.mismatch_inflation_tau_s)
        self.decay_s = float(cfg.mismatch_decay_tau_s)
        self.cap = 4.0 * cfg.gate_sigma ** 2
        self.reset()

    def reset(self) -> None:
        self.nis_mean = 1.0
        self.mismatch = False
        self.mismatch_samples = 0
        self.peak_nis_mean = 0.0    # largest running mean while mismatched
        self.sigma_floor = 0.0      # SOC sigma floor from model mismatch [-]
        self.moved_soc = 0.0        # net SOC the voltage updates moved while mismatched [-]

    def observe_correction(self, dsoc: float) -> None:
        """The SOC change [-] one voltage update made: summed while the model does not fit,
        it is how far the voltage of a pack the model does not describe has moved the SOC
        away from the charge count -- the size of the mismatch's effect on the SOC."""
        if self.mismatch:
            self.moved_soc += dsoc

    def decay_moved(self, dt_s: float) -> None:
        """Once the model fits again, ``moved_soc`` decays with mismatch_decay_tau_s."""
        if not self.mismatch and self.moved_soc != 0.0:
            self.moved_soc *= math.exp(-max(dt_s, 0.0) / self.decay_s)
            if abs(self.moved_soc) < 1e-6:
                self.moved_soc = 0.0

    def observe(self, nis: float, dt_s: float) -> None:
        if not math.isfinite(nis):
            return
        a = min(1.0, max(dt_s, 0.0) / self.window_s) if dt_s > 0.0 else 0.0
        self.nis_mean += a * (min(nis, self.cap) - self.nis_mean)
        if self.nis_mean > self.threshold:
            self.mismatch = True
        elif self.nis_mean < 0.5 * self.threshold:
            self.mismatch = False
        if self.mismatch:
            self.mismatch_samples += 1
            self.peak_nis_mean = max(self.peak_nis_mean, self.nis_mean)

    @property
    def r_scale(self) -> float:
        return max(1.0, self.nis_mean) if self.mismatch else 1.0

    def advance_floor(self, soc_sigma: float, dt_s: float, cap: float) -> float:
        """Grow (mismatch) or decay (fit) the SOC sigma floor over dt_s; returns it."""
        dt = max(dt_s, 0.0)
        if self.mismatch:
            self.sigma_floor = min(cap, max(self.sigma_floor, soc_sigma)
                                   * math.exp(dt / self.tau_s))
        elif self.sigma_floor > 0.0:
            self.sigma_floor *= math.exp(-dt / self.decay_s)
            if self.sigma_floor < 1e-6:
                self.sigma_floor = 0.0
        return self.sigma_floor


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
        self._gate2 = cfg.gate_sigma ** 2
        self.monitor = NisMonitor(cfg)
        self._sig_cap = cfg.mismatch_max_soc_sigma
        self._dt_last = 0.0
        # the state is bounded to SOC [-0.1, 1.1] (a margin: a filter clipped exactly at a
        # bound cannot absorb its own overshoot and turns inconsistent); published [0, 1]
        self._qb_lo, self._qb_hi = c._qb_of_soc(-0.1), c._qb_of_soc(1.1)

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


def _iterated_linearization(c: BatteryCircuit, x0, P, z: float, cur: float, R: float,
                            n_iter: int):
    """Linearisation point of the (iterated) EKF update.

    Returns (nu0, S0, x_i, H_i, hlin): the prior innovation and its variance (used for
    gating and NIS), the final linearisation point x_i, H at x_i, and the linearised
    prediction hlin = h(x_i) + H_i (x0 - x_i) so that the update is x0 + K (z - hlin).
    Gauss-Newton: x_{i+1} = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)); stops after
    ``n_iter`` linearisations or when q_b moves less than 1e-9 C_max.
    """
    ri = c._ri
    tol = 1e-9 * c._cmax
    xi = x0
    nu0 = S0 = 0.0
    for it in range(n_iter):
        vp, h0, h1, h2 = _h_row(c, xi[0], xi[1], xi[2])
        hlin = vp - cur * ri + h0 * (x0[0] - xi[0]) + h1 * (x0[1] - xi[1]) + h2 * (x0[2] - xi[2])
        nu = z - hlin
        p0 = P[0][0] * h0 + P[0][1] * h1 + P[0][2] * h2
        p1 = P[1][0] * h0 + P[1][1] * h1 + P[1][2] * h2
        p2 = P[2][0] * h0 + P[2][1] * h1 + P[2][2] * h2
        S = h0 * p0 + h1 * p1 + h2 * p2 + R
        if it == 0:
            nu0, S0 = nu, S
        if it == n_iter - 1:
            break
        xn = (x0[0] + p0 / S * nu, x0[1] + p1 / S * nu, x0[2] + p2 / S * nu)
        if abs(xn[0] - xi[0]) < tol:
            break
        xi = xn
    return nu0, S0, xi, (h0, h1, h2), hlin


def _symmetrize_floor(P, floor_qb: float):
    p01 = 0.5 * (P[0][1] + P[1][0])
    p02 = 0.5 * (P[0][2] + P[2][0])
    p12 = 0.5 * (P[1][2] + P[2][1])
    return ((max(P[0][0], floor_qb), p01, p02),
            (p01, max(P[1][1], 1e-12), p12),
            (p02, p12, max(P[2][2], 1e-12)))


# ---- filterpy reference ----------------------------------------------------------------------
class FilterpyBatteryEKF:
    """The same filter on ``filterpy.kalman.ExtendedKalmanFilter`` (reference/cross-check).

    filterpy's ``predict`` is linear (x = F x + B u); the nonlinear step is supplied by
    overriding ``predict_x``. ``update`` is filterpy's own (Joseph form). Gating and the
    symmetrise/floor hygiene are applied around it exactly as in :class:`BatteryEKF`.
    """

    def __init__(self, circuit: BatteryCircuit, config: EstimatorConfig | None = None):
        from filterpy.kalman import ExtendedKalmanFilter

        self.circuit = circuit
        self._twin = BatteryEKF(circuit, config)  # for Q, R, gate constants
        cfg = self._twin.config
        outer = self

        class _EKF(ExtendedKalmanFilter):
            def predict_x(self, u=0):
                self.x = outer._x_next.reshape(3, 1)

        self.kf = _EKF(dim_x=3, dim_z=1)
        self.kf.R = np.array([[self._twin._r_meas]])
        self._gate2 = cfg.gate_sigma ** 2
        self.config = cfg
        self.n_rejected = 0
        self._consecutive_rej = 0
        self.nis = 0.0

    def set_state(self, x, P) -> None:
        self.kf.x = np.asarray(x, float).reshape(3, 1).copy()
        self.kf.P = np.asarray(P, float).copy()

    @property
    def x(self) -> np.ndarray:
        return self.kf.x.ravel().copy()

    @property
    def P(self) -> np.ndarray:
        return self.kf.P.copy()

    @property
    def soc(self) -> float:
        return self.circuit._soc_of_qb(float(self.kf.x[0, 0]))

    def step(self, current_a: float, voltage_v: float, dt_s: float) -> bool:
        c = self.circuit
        x = self.kf.x.ravel()
        xn, F, G = step_and_jacobians(c, x, current_a, dt_s)
        self._x_next = xn
        self.kf.F = F
        self.kf.Q = np.array(self._twin.process_noise(c._soc_of_qb(float(x[0])), G, dt_s))
        self.kf.predict()
        x0 = tuple(float(v) for v in self.kf.x.ravel())
        P0 = self.kf.P.tolist()
        nu0, S0, _, Hi, hlin = _iterated_linearization(
            c, x0, P0, voltage_v, current_a, float(self.kf.R[0, 0]), self._twin._n_iter)
        self.nis = nu0 * nu0 / S0
        if self.nis > self._gate2:
            self._consecutive_rej += 1
            if self._consecutive_rej <= self.config.max_consecutive_rejections:
                self.n_rejected += 1
                return False
        self._consecutive_rej = 0
        H = np.array([Hi])
        # filterpy's own update (Joseph form) about the final linearisation point.
        self.kf.update(np.array([voltage_v]), lambda xx: H, lambda xx: np.array([[hlin]]))
        self.kf.P = np.array(_symmetrize_floor(self.kf.P.tolist(), self._twin._floor_qb))
        return True


def _benchmark() -> None:  # pragma: no cover
    import statistics
    import time

    from .circuit import BatteryParams
    from .endurance import forward_endurance as fe

    c = BatteryCircuit(BatteryParams.from_yaml())
    cfg = EstimatorConfig.from_yaml()

    def med(fn, n, reps=7):
        fn()
        runs = []
        for _ in range(reps):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            runs.append((time.perf_counter() - t0) / n * 1e6)
        return statistics.median(runs)

    x = c.initial_state(0.8)
    print(f"battery step (np array in/out)   : {med(lambda: c.step(x, 10.0, 0.1), 20000):7.2f} us")
    print(f"battery step_scalar (floats)     : "
          f"{med(lambda: c.step_scalar(2e4, 10.0, 50.0, 10.0, 0.1), 20000):7.2f} us")
    x1 = c.initial_state(1.0)
    print(f"forward_endurance SOC 1->0.2 100W: {med(lambda: fe(c, x1, 100.0), 300):7.1f} us")
    ekf = BatteryEKF(c, cfg, soc0=0.8)
    ekf.initialize(12.0, 0.0)
    ref = FilterpyBatteryEKF(c, cfg)
    ref.set_state(ekf.x, ekf.P)
    print(f"EKF hand-rolled predict+update   : "
          f"{med(lambda: ekf.step(10.0, 11.7, 0.1), 5000):7.1f} us")
    print(f"EKF filterpy    predict+update   : "
          f"{med(lambda: ref.step(10.0, 11.7, 0.1), 1000):7.1f} us")
    ekf.set_state(c.initial_state(0.8), np.diag([(0.01 * 2.64e4) ** 2, 1.0, 1.0]))
    print(f"EKF endurance_bounds (quasi-st.) : "
          f"{med(lambda: ekf.endurance_bounds(100.0), 200):7.1f} us")
    xs = [x1, x1 - np.array([500.0, 0.0, 0.0]), x1]
    print(f"3 x forward_endurance (reference): "
          f"{med(lambda: [fe(c, xx, 100.0) for xx in xs], 100):7.1f} us")
    print(f"endurance_quasi_steady, 3 states : "
          f"{med(lambda: endurance_quasi_steady(c, xs, 100.0), 300):7.1f} us")


if __name__ == "__main__":  # pragma: no cover
    _benchmark()
