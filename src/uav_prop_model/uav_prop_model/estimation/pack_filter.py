"""The estimator's filter part: the battery filter on its pack.

:class:`PackFilter` owns the pack (configured from the nameplate, its cell count detected at
the first rest voltage, the level-flight powertrain on the same pack) and the filter on it
(:class:`~uav_prop_model.filters.fixed.BatteryEKF`, or
:class:`~uav_prop_model.filters.adaptive.AdaptiveBatteryEKF` with ``adapt_parameters``). As
robot_localization's filter core: ``predict_over`` / ``correct``, ``get_state`` /
``set_state`` (the state file), the guard that says when the state or covariance broke, and
what the outputs need of the filter (published SOC sigma, endurance and its bounds). The
estimator's loop (:mod:`.estimator`) decides what to do with a broken filter or another pack.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.pack import PackError, cells_mismatch, detect_cells
from ..battery.pack_params import node_pack
from ..aircraft_file import load_aircraft
from ..filters.adaptive import ADAPTIVE_PARAMS, AdaptiveBatteryEKF, AdaptiveConfig
from ..filters.fixed import ESTIMATOR_PARAMS, BatteryEKF, EstimatorConfig
from ..propulsion.powertrain import Powertrain
from ..propulsion.vehicle import power_chain
from ..params import Settings
from .estimator_params import NODE_NAME
from .fault_checks import published_soc_sigma, soc_sigma_floor
from .weak_pack_check import knee_soc_sigma
from .input_checks import Limits, finite
from .reinit import GIVEN, LOADED, REST, STATE, Anchor
from .rest_capacity import RestToRestCapacity
from .samples import BatterySample
from .state_file import Snapshot, config_hash

NAN = math.nan
POWERTRAIN_FILES = ("aircraft.yaml", "propeller.yaml", "motor.yaml", "esc.yaml")
MAX_GAP_SUBSTEPS = 200       # an input gap is predicted in at most this many sub-steps
GAP_CURRENT_REL_STD = 0.1    # 1-sigma of the held current during a gap, relative
LONG_GAP_S = 60.0            # a gap this long may hide a landing: its load is unknown
RC_SETTLE_S = 60.0           # its last minute predicted with the current after it (RC states)


def min_eigenvalue(P) -> float:
    """Smallest eigenvalue of a symmetric 3x3 matrix [C^2] (numpy eigvalsh)."""
    return float(np.linalg.eigvalsh(np.asarray(P, dtype=float)).min())


def _clearly_pd(P) -> bool:
    """True only if the symmetric 3x3 P (lower triangle, what eigvalsh reads) is certainly
    positive definite *as eigvalsh sees it*: Sylvester's minors with margins such that
    lambda_min >= det/tr^2 > 1e-10 tr, far above eigvalsh's rounding (~1e-15 tr) and the
    minors' own. Otherwise (near-singular, badly scaled) the caller decides with the
    eigenvalues as before, so the decision is eigvalsh's without its ~20 us per sample."""
    a, b, c = P[0][0], P[1][1], P[2][2]
    d, e, f = P[1][0], P[2][0], P[2][1]
    tr = a + b + c
    if not (a > 0.0 and b > 0.0 and c > 0.0):
        return False
    m2 = a * b - d * d
    det = a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e)
    return m2 > 1e-10 * tr * tr and det > 1e-10 * tr * tr * tr


class PackFilter:
    """The pack (nameplate, detected cells) and the battery filter on it."""

    def __init__(self, p: Settings):
        self.p = p      # the estimator's settings (set_params hands a new one)
        self.cfg = EstimatorConfig.from_dict({k: p[k] for k in ESTIMATOR_PARAMS})
        self.adaptive = bool(p.adapt_parameters)
        self.acfg = AdaptiveConfig.from_mapping({k: p[k] for k in ADAPTIVE_PARAMS}, NODE_NAME)
        self.cells_pending = p.pack_cells_series == 0   # detect at the first rest
        self.pack_message = ""
        self.powertrain_message = ""
        self.configure_pack(None)
        self.reset()

    # ------------------------------------------------------------------ the pack
    def configure_pack(self, cells_series: int | None) -> None:
        """Everything of the filter that depends on the pack: the nameplate's circuit
        (``cells_series`` overrides a nameplate count of 0, once detected), the
        plausibility limits, the state-file hash."""
        self.params = node_pack(self.p, self.p.battery_file, cells_series)
        self.circuit = BatteryCircuit(self.params)
        self.capacity_nominal_ah = self.params.c_max_c / 3600.0
        self.limits = Limits(self.params.cells_series, self.p.min_cell_voltage_v,
                             self.p.max_cell_voltage_v, self.p.max_abs_current_a)
        self.cfg_hash = config_hash(self.params.as_dict(),
                                    {k: self.p[k] for k in ESTIMATOR_PARAMS
                                     if not ESTIMATOR_PARAMS[k].runtime_changeable},
                                    {"adapt_parameters": self.adaptive,
                                     **(self.acfg.as_dict() if self.adaptive else {})})

    def powertrain(self) -> Powertrain | None:
        """The level-flight powertrain on this pack; None (endurance from the filtered
        measured power, said in powertrain_message) only when an old-style ``config_dir``
        lacks the component files. A file that is there but broken refuses the start
        (ConfigError with the file and key): a typo must not silently turn the model off."""
        if not self.p.config_dir:       # the aircraft file (``aircraft``)
            self.powertrain_message = ""
            return power_chain(load_aircraft(self.p.aircraft), self.params)
        d = Path(self.p.config_dir)
        missing = [f for f in POWERTRAIN_FILES if not (d / f).is_file()]
        if missing:
            self.powertrain_message = (f"no {', '.join(missing)} in {d}: endurance from the "
                                       "filtered measured power")
            return None
        self.powertrain_message = ""
        return Powertrain.from_config(d, battery=self.params)

    def detect_cells(self, msg: BatterySample, notes: list[str]) -> int | None:
        """pack_cells_series 0: the cell count from the first voltage, at rest (|current| below
        rest_current_threshold_a, or not measured) as it is, under load compensated by
        |I| R_DC of the nameplate pack of that count; the count once known, else None and
        the reason in ``notes`` (the caller holds the sample back)."""
        v, i = float(msg.voltage_v), float(msg.current_a)
        if not finite(v):
            notes.append("waiting for a voltage to detect the cell count "
                         "(pack_cells_series 0)")
            return None
        measured = finite(i) and i != self.limits.ros_current_sentinel_a
        try:
            cells = detect_cells(v, self.p.pack_chemistry)
            if measured and abs(i) >= self.cfg.rest_current_threshold_a:
                r_dc = BatteryCircuit(node_pack(self.p, self.p.battery_file,
                                                cells)).dc_resistance_ohm()
                cells = detect_cells(v + abs(i) * r_dc, self.p.pack_chemistry)
        except PackError as exc:
            notes.append(f"pack misconfigured: {exc}")
            return None
        self.cells_pending = False
        self.pack_message = f"detected {cells}S from a rest voltage of {v:.2f} V"
        return cells

    def wrong_pack(self, voltage_v: float) -> str:
        """'' or why ``voltage_v`` looks like a pack of another cell count
        (pack.cells_mismatch)."""
        if finite(voltage_v) and voltage_v > 0.0:
            return cells_mismatch(voltage_v, self.params.cells_series)
        return ""

    def pack_text(self) -> str:
        """The pack in use, as the ``ekf`` diagnostic names it."""
        return (f"{self.params.cells_series}S {self.params.capacity_ah:g} Ah "
                f"{self.p.pack_chemistry}"
                + (f" ({self.pack_message})" if self.pack_message else ""))

    # ------------------------------------------------------------------ the filter
    def _make_filter(self, soc0: float | None, in_flight: bool = False):
        if self.adaptive:
            return AdaptiveBatteryEKF(self.circuit, self.cfg, self.acfg, soc0,
                                      load_settled=in_flight)
        return BatteryEKF(self.circuit, self.cfg, soc0)

    def reset(self) -> None:
        """A fresh filter: SOC from ``initial_soc`` (NaN: from the first voltage)."""
        soc0 = self.p.initial_soc
        self._soc_given = not math.isnan(soc0)
        self.ekf = self._make_filter(soc0 if self._soc_given else None)
        self._i_hold_a = NAN                     # current of the last predict step
        self._i_a = NAN                          # current of the last update
        self.anchor = Anchor()                   # what the SOC rests on (reinit.Anchor)
        self.rests = self._new_rests()

    def _new_rests(self) -> RestToRestCapacity:
        """The capacity between this filter's rests (rest_capacity; pack health)."""
        return RestToRestCapacity(self.cfg.rest_current_threshold_a,
                                  self.p.voltage_calibration_std_v, self.cfg.measurement_noise_v,
                                  self.acfg.initial_voltage_bias_sigma_per_cell_v)

    def restart(self, in_flight: bool, why: str = "re-initialised") -> None:
        """A new filter initialised from the next voltage; ``in_flight``: after the load has
        been seen (the adaptive filter's RC pairs then start settled under load); ``why``:
        the event, which the anchor names."""
        self.ekf = self._make_filter(None, in_flight)
        self._soc_given = False
        self.anchor.pending_why = why
        self.rests = self._new_rests()

    def reconfigure(self, changed: dict) -> None:
        """Runtime changes of the filter's settings (its ``runtime_changeable`` keys)."""
        self.cfg = replace(self.cfg, **{k: self.p[k] for k in ESTIMATOR_PARAMS if k in changed})
        self.ekf.reconfigure(self.cfg)

    @property
    def initialized(self) -> bool:
        return self.ekf.initialized

    @property
    def capacity_ah(self) -> float:
        """Usable capacity in use [Ah]: adapted (k_c C_max) when adapt_parameters."""
        if self.adaptive and self.ekf.initialized:
            return self.ekf.usable_capacity_c / 3600.0
        return self.capacity_nominal_ah

    @property
    def resistance_scale(self) -> float:
        return self.ekf.resistance_scale if self.adaptive and self.ekf.initialized else 1.0

    def predicted_voltage(self, current: float) -> float:
        """The filter's terminal voltage for ``current`` now [V] (NaN if not initialised)."""
        if not self.ekf.initialized:
            return NAN
        return self.ekf.predicted_voltage_v(current)

    def arbiter(self, voltage_v: float):
        """(innovation of ``voltage_v`` for a current: callable [V], the last innovation
        variance [V^2]) for the current check's voltage test; None before the filter can
        say (not initialised, no update yet)."""
        e = self.ekf
        if not e.initialized or not e.innovation_var_v2 > 0.0:
            return None
        return (lambda current_a: voltage_v - e.predicted_voltage_v(current_a),
                e.innovation_var_v2)

    def inflate_soc_variance(self, var_c2: float) -> None:
        self.ekf.inflate_soc_variance(var_c2)

    def initialize(self, voltage_v: float, current: float, t_s: float = NAN) -> None:
        """The filter from this sample (``initial_soc`` or the voltage); the anchor says
        which: a rest voltage is an OCV, a loaded voltage holds its sag's error in the
        sigma until a rest voltage confirms it."""
        self.ekf.initialize(voltage_v, current)
        if not self._soc_given:         # a given SOC is the operator's, not this voltage's
            self.ekf.update(voltage_v, current)
        self._i_a = current
        kind = GIVEN if self._soc_given else \
            REST if abs(current) < self.cfg.rest_current_threshold_a else LOADED
        self.anchor.started(kind, t_s)

    def prediction(self, current: float) -> tuple[float, float]:
        """(the terminal voltage the filter predicts for ``current`` [V], its 1-sigma as of
        the last update [V]); NaNs before the filter can say."""
        e = self.ekf
        if not e.initialized:
            return NAN, NAN
        var = e.innovation_var_v2
        return e.predicted_voltage_v(current), math.sqrt(var) if var > 0.0 else NAN

    def anchor_floor(self) -> float:
        """The SOC sigma a loaded anchor leaves now (reinit.Anchor.floor; 0 otherwise)."""
        e = self.ekf
        if not (self.anchor.loaded and e.initialized):
            return 0.0
        return self.anchor.floor(self.circuit, e.charges_c, e.soc, self._i_a,
                                 self.acfg.load_model_sigma_rel)

    def _earn_anchor(self, current: float) -> None:
        """A rest voltage after a loaded anchor (reinit.Anchor.maybe_earned): the loaded
        voltages' error (the floor of the last loaded sample) goes into the filter's SOC
        variance, so this rest voltage, independent of the sag, can correct the SOC."""
        e = self.ekf
        floor = self.anchor_floor()      # at the last sample's current
        if self.anchor.maybe_earned(self.circuit, e.charges_c, e.soc, current,
                                    self.acfg.load_model_sigma_rel,
                                    self.cfg.rest_current_threshold_a,
                                    max(self.p.voltage_calibration_std_v,
                                        self.cfg.measurement_noise_v)):
            e.inflate_soc_variance((floor * self.circuit.capacity_c) ** 2)

    def correct(self, voltage_v: float, current: float) -> tuple[bool, float]:
        """The voltage update: (False when the Mahalanobis gate rejected it, the terminal
        voltage the filter predicted for ``current`` before it [V]). The adaptive filter's
        update computes that prediction itself (``last_predicted_voltage_v``, the same
        floats as ``predicted_voltage``), so it is not computed twice."""
        e = self.ekf
        if self.anchor.loaded:
            self._earn_anchor(current)
        self._i_a = current
        if self.adaptive:
            ok = e.update(voltage_v, current)
            self.rests.observe(voltage_v, current, e)
            return ok, e.last_predicted_voltage_v
        v_pred = e.predicted_voltage_v(current)
        return e.update(voltage_v, current), v_pred

    def predict_over(self, dt: float, current: float, normal_dt_s: float) -> str:
        """Predict the filter over ``dt`` [s] since the last sample; '' or the gap's note.

        dt <= max_dt_s (or ``normal_dt_s``, a normal sample of a slower input): one step with
        this sample's current (as every sample). A longer gap (dropped best-effort samples, a
        sensor pause) is predicted over its whole length, so the charge drawn meanwhile is
        counted: ceil(dt / max_dt_s) sub-steps (at most MAX_GAP_SUBSTEPS, then longer ones)
        with the last used current held, the last one with this sample's current; the q_b
        variance grows by (GAP_CURRENT_REL_STD x |I_hold| x dt)^2 for the unknown current
        during the gap. Over a gap longer than LONG_GAP_S the load is unknown (the aircraft
        may have landed, or flown on): the current is taken as uniform in [0, I_max] (I_max
        = the larger of the last and this sample's discharge current), mean I_max/2,
        variance (I_max dt)^2/12, and its last RC_SETTLE_S with this sample's current (the
        RC polarisation then)."""
        e = self.ekf
        mx = self.p.max_dt_s
        if dt <= max(mx, normal_dt_s):   # a normal sample of this input
            e.predict(current, dt)
            self.rests.count(current, dt)
            self._i_hold_a = current
            return ""
        i_hold = self._i_hold_a if math.isfinite(self._i_hold_a) else current
        var = 0.0
        n = min(math.ceil(dt / mx - 1e-9), MAX_GAP_SUBSTEPS)
        h = dt / n
        k_now = n - 1            # sub-steps from here on with this sample's current
        if dt > LONG_GAP_S:
            i_max = max(i_hold, current, 0.0)
            i_hold = 0.5 * i_max
            var = (i_max * dt) ** 2 / 12.0
            # the polarisation at the end of the gap follows the load of its last minute:
            # this sample's (landed and still at rest, or flying again)
            k_now = max(0, n - math.ceil(RC_SETTLE_S / h))
        for k in range(n):
            e.predict(i_hold if k < k_now else current, h)
            self.rests.count(i_hold if k < k_now else current, h)
        var += (GAP_CURRENT_REL_STD * abs(i_hold) * dt) ** 2
        e.inflate_soc_variance(var)
        self._i_hold_a = current
        return f"gap {dt:.2f} s predicted in {n} steps with the last current {i_hold:.2f} A"

    def broken(self) -> str:
        """Why the filter is unusable ('' if it is fine): state finite, SOC sane and P
        symmetric positive definite."""
        e = self.ekf
        if not e.initialized:
            return ""
        P = e.charge_covariance_c2.tolist()
        vals = list(e.charges_c) + [v for row in P for v in row]
        if not math.isfinite(sum(vals)) and not all(math.isfinite(v) for v in vals):
            return "non-finite state/covariance"    # (a finite sum implies all finite)
        if not -0.2 <= e.soc <= 1.2:
            return f"SOC {e.soc:.3f} outside [-0.2, 1.2]"
        if not _clearly_pd(P) and min_eigenvalue(P) <= 0.0:
            return "covariance not positive definite"
        return ""

    def covariance_min_eigenvalue(self) -> float:
        return min_eigenvalue(self.ekf.charge_covariance_c2) if self.ekf.initialized else NAN

    # ------------------------------------------------------------------ what outputs need
    def soc_floor(self) -> float:
        """SOC sigma the voltage calibration uncertainty leaves (fault_checks.soc_sigma_floor)."""
        return math.hypot(soc_sigma_floor(self.circuit.ocv_at_soc_v, self.ekf.soc,
                                          self.p.voltage_calibration_std_v),
                          knee_soc_sigma(self.circuit.ocv_at_soc_v, self.ekf.soc,
                                         self.p.ocv_knee_soc_std))   # and the knee's

    def soc_sigma(self) -> float:
        """Published SOC sigma (fault_checks.published_soc_sigma, as bench.sigma_coverage
        measures)."""
        return published_soc_sigma(self.ekf, self.circuit.ocv_at_soc_v,
                                   self.p.voltage_calibration_std_v, self.p.ocv_knee_soc_std,
                                   self.anchor_floor())

    # ------------------------------------------------------------------ get / set state
    @property
    def n_states(self) -> int:
        return AdaptiveBatteryEKF.N_STATES if self.adaptive else 3

    def get_state(self, stamp_s: float | None, power_state: dict) -> Snapshot | None:
        """The state file's snapshot (None before the filter is initialised)."""
        e = self.ekf
        if not e.initialized:
            return None
        x, P = e.state.tolist(), e.covariance.tolist()   # N_STATES (STATE_NAMES) and P
        return Snapshot(self.cfg_hash, stamp_s if stamp_s is not None else NAN,
                        e.soc, x, P,
                        adapted={"capacity_ah": self.capacity_ah,
                                 "capacity_scale": self.capacity_ah / self.capacity_nominal_ah,
                                 "resistance_scale": self.resistance_scale},
                        extra={"power": power_state, "updates": e.n_updates,
                               "rejected": e.n_rejected, "rests": self.rests.get_state(),
                               **({"calibration": e.calibration.get_state()} if self.adaptive
                                  else {"uncertainty": e.uncertainty_state()})})

    def set_state(self, snap: Snapshot) -> str:
        """Resume from a snapshot; '' or why the fixed filter's uncertainty was not restored."""
        self.rests.set_state(snap.extra.get("rests"))
        if self.adaptive:
            ad = snap.adapted
            x = list(snap.x)
            x[3] = float(ad.get("capacity_scale", x[3]))
            x[4] = float(ad.get("resistance_scale", x[4]))
            self.ekf.set_state(x, snap.P)
            cal = self.ekf.calibration     # what the calibration check had found
            cal.set_state(snap.extra.get("calibration"))
            self.ekf.monitor.calibration_reason = cal.reason
            self.anchor.started(STATE, snap.stamp_s)
            return ""
        self.ekf.set_state(snap.x, snap.P)
        self.anchor.started(STATE, snap.stamp_s)
        return self.ekf.restore_uncertainty(snap.extra.get("uncertainty"))
