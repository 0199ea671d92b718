"""The estimators compared, behind one interface (no ROS).

Every estimator gets the same prior knowledge of the pack: the nominal uav_prop circuit
(battery.yaml: usable capacity C_max = 26 400 C, its OCV curve, its resistances) and the
scenario's configured initial SOC. Each has

* ``step(current_a, voltage_v, dt_s) -> float``: consume one measured sample; return the
  one-step-ahead predicted terminal voltage [V] made *before* this sample's voltage was used
  (NaN when the estimator has no voltage model, or no update at this sample);
* ``soc`` [-], ``capacity_c`` [C] (usable capacity it believes in), ``updates`` (count of
  filter updates: 10 Hz except the ProgPy UKF at ``ukf_rate_hz``);
* ``operator_remaining_s(reserve_soc, power_w, current_a)``: the time remaining it would
  tell the operator. For the circuit-based estimators (ours, open loop, coulomb counting,
  ProgPy UKF) that is the estimator node's method: constant-power discharge of the circuit
  (``battery.endurance.endurance_quasi_steady``, the node's fast path) from the estimator's
  state at ``power_w`` = the node's endurance power
  (``forecast.endurance_power.EndurancePower``: filtered level-flight power at the present
  airspeed/altitude); PX4-style: its own
  (SOC - reserve) C / I_avg(50 s).
* ``nominal_state()``: (q_b, q_cp, q_cs) of the nominal circuit at its estimate (given to
  the powertrain's level-flight solve, as the node gives the filter's ``charges_c``).

Estimators:

``uav_prop_ekf``          BatteryEKF (filters/fixed.py), config/estimator.yaml as is.
``uav_prop_ekf_adaptive`` AdaptiveBatteryEKF (filters/adaptive.py) + bench.yaml section.
``paper_open_loop``       the paper's model open loop: the circuit integrated with the measured
                          current from the configured initial SOC (no voltage fusion).
``coulomb_counting``      SOC = SOC0 - integral(I dt)/C_max.
``px4_style``             PX4's algorithm (px4_style.py) with the nominal model's cell OCV curve.
``progpy_ukf``            ProgPy UnscentedKalmanFilter on ProgPy's BatteryCircuit configured
                          for the pack from battery.yaml (scenarios.progpy_params_from_pack:
                          the same prior knowledge as the EKF, mapped into ProgPy's
                          structure), at ``rate_hz`` with the mean measured current over the
                          interval and the latest voltage.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..battery.circuit import BatteryCircuit
from ..battery.chemistry import BatteryParams
from ..filters import AdaptiveBatteryEKF, AdaptiveConfig, BatteryEKF, EstimatorConfig
from ..battery.endurance import endurance_quasi_steady
from .px4_style import PX4StyleEstimator
from .scenarios import progpy_params_from_pack, progpy_qb_of_soc, progpy_soc

ESTIMATOR_NAMES = ("uav_prop_ekf", "uav_prop_ekf_adaptive", "paper_open_loop",
                   "coulomb_counting", "px4_style", "progpy_ukf")
NAN = math.nan


@dataclass(frozen=True)
class UkfSettings:
    """ProgPy UKF settings of its own (bench.yaml ``progpy_ukf``); its noise densities and
    initial SOC sigma are the EKF's (an EstimatorConfig: config/estimator.yaml)."""

    rate_hz: float = 1.0
    predict_dt_s: float = 0.5
    fast_tau_s: float = 1.0


class _Base:
    name = "?"
    has_voltage_model = True
    nominal_circuit: BatteryCircuit    # of the node's endurance prediction (build_estimators)

    def __init__(self):
        self.updates = 0

    @property
    def capacity_c(self) -> float:
        raise NotImplementedError

    def nominal_state(self):
        return tuple(self.nominal_circuit.initial_state(min(max(self.soc, 0.0), 1.0)))

    def operator_remaining_s(self, reserve_soc: float, power_w: float,
                             current_a: float) -> float:
        """Default: the node's constant-power discharge from a rested pack at this SOC."""
        return _qs(self.nominal_circuit, self.nominal_state(), power_w, reserve_soc)


def _qs(circuit: BatteryCircuit, state, power_w: float, reserve_soc: float) -> float:
    """Constant-power endurance [s] as the estimator node computes it (quasi-steady)."""
    if not (power_w > 0.0 and math.isfinite(power_w)):
        return math.nan
    return endurance_quasi_steady(circuit, [tuple(float(v) for v in state)], power_w,
                                  reserve_soc)[0].endurance_s


class _FilterEstimator(_Base):
    """An uav_prop filter (``self.f``) stepped on each sample; one-step voltage from the filter."""

    def _predicted_voltage_v(self, voltage_v: float) -> float:
        raise NotImplementedError

    def step(self, current_a, voltage_v, dt_s):
        f = self.f
        first = not f.initialized
        f.step(current_a, voltage_v, dt_s)
        if first:
            return NAN
        self.updates += 1
        return self._predicted_voltage_v(voltage_v)

    @property
    def soc(self):
        return self.f.soc


class UavPropEKF(_FilterEstimator):
    name = "uav_prop_ekf"

    def __init__(self, circuit: BatteryCircuit, cfg: EstimatorConfig, soc0: float):
        super().__init__()
        self.f = BatteryEKF(circuit, cfg, soc0=soc0)
        self.c = circuit

    def _predicted_voltage_v(self, voltage_v):
        return voltage_v - self.f.innovation_v

    @property
    def capacity_c(self):
        return self.c.capacity_c

    def nominal_state(self):
        return self.f.charges_c


class AdaptiveEKF(_FilterEstimator):
    name = "uav_prop_ekf_adaptive"

    def __init__(self, circuit, cfg: EstimatorConfig, acfg: AdaptiveConfig, soc0: float):
        super().__init__()
        self.f = AdaptiveBatteryEKF(circuit, cfg, acfg, soc0=soc0)
        self.c = circuit

    def _predicted_voltage_v(self, voltage_v):
        return self.f.last_predicted_voltage_v

    @property
    def capacity_c(self):
        return self.f.usable_capacity_c

    def nominal_state(self):
        return self.f.charges_c

    def operator_remaining_s(self, reserve_soc, power_w, current_a):
        # the filter's aged circuit (cached); its state is the pack's real charges (q_b = k_c u)
        return _qs(self.f.aged_circuit(), self.f.charge_state, power_w, reserve_soc)


class OpenLoop(_Base):
    name = "paper_open_loop"

    def __init__(self, circuit: BatteryCircuit, soc0: float):
        super().__init__()
        self.c = circuit
        self.x = tuple(circuit.initial_state(soc0))

    def step(self, current_a, voltage_v, dt_s):
        if self.updates == 0 and not hasattr(self, "_started"):
            self._started = True
            return NAN
        c = self.c
        self.x = c.step_scalar(*self.x, current_a, dt_s)
        self.updates += 1
        return c.terminal_voltage_v(self.x, current_a)

    @property
    def soc(self):
        return self.c.soc_at_charge(self.x[0])

    @property
    def capacity_c(self):
        return self.c.capacity_c

    def nominal_state(self):
        return self.x


class CoulombCounter(_Base):
    name = "coulomb_counting"
    has_voltage_model = False

    def __init__(self, capacity_c: float, soc0: float):
        super().__init__()
        self._cap = float(capacity_c)
        self._soc = float(soc0)
        self._started = False

    def step(self, current_a, voltage_v, dt_s):
        if not self._started:
            self._started = True
            return NAN
        self._soc -= current_a * dt_s / self._cap
        self.updates += 1
        return NAN

    @property
    def soc(self):
        return self._soc

    @property
    def capacity_c(self):
        return self._cap


class PX4Style(_Base):
    name = "px4_style"

    def __init__(self, circuit: BatteryCircuit):
        super().__init__()
        n = circuit.params.cells_series
        socs = np.linspace(0.0, 1.0, 201)
        ocv = np.array([circuit.ocv_at_soc_v(s) for s in socs]) / n
        self.f = PX4StyleEstimator(n, circuit.capacity_c, ocv, socs)

    def step(self, current_a, voltage_v, dt_s):
        first = not self.f.initialized
        v = self.f.step(current_a, voltage_v, dt_s)
        if not first:
            self.updates += 1
        return v

    @property
    def soc(self):
        return self.f.soc

    @property
    def capacity_c(self):
        return self.f.capacity_c

    def operator_remaining_s(self, reserve_soc, power_w, current_a):
        return self.f.time_remaining_s(reserve_soc)


class ProgPyUKF(_Base):
    name = "progpy_ukf"

    def __init__(self, settings: UkfSettings, soc0: float, pack: BatteryParams,
                 dt_sample_s: float = 0.1, noise: EstimatorConfig | None = None):
        super().__init__()
        from progpy.models import BatteryCircuit as PPBattery
        from progpy.state_estimators import UnscentedKalmanFilter
        from progpy.uncertain_data import MultivariateNormalDist

        s = settings
        self.s = s
        n = noise if noise is not None else EstimatorConfig()
        self.m = PPBattery(**progpy_params_from_pack(pack, s.fast_tau_s))
        p = self.m.parameters
        self._p = p
        x0 = {"tb": p["x0"]["tb"], "qb": progpy_qb_of_soc(p, soc0), "qcp": 0.0, "qcs": 0.0}
        cov = np.diag([1.0, (n.initial_soc_sigma * p["CMax"]) ** 2,
                       (0.02 * p["Ccp"]) ** 2, (0.1 * p["Cs"]) ** 2])
        h = s.predict_dt_s
        Q = np.diag([1e-4,
                     (n.process_noise_soc_per_sqrt_s * p["CMax"]) ** 2 * h
                     + (n.current_noise_a * h) ** 2,
                     (n.process_noise_vcp_v_per_sqrt_s * p["Ccp"]) ** 2 * h,
                     (n.process_noise_vcs_v_per_sqrt_s * p["Cs"]) ** 2 * h])
        # temperature is not measured: its pseudo-measurement gets a 100 K sigma (ignored)
        R = np.diag([1e4, n.measurement_noise_v ** 2])
        self.ukf = UnscentedKalmanFilter(self.m, MultivariateNormalDist(x0.keys(), list(x0.values()), cov),
                                         Q=Q, R=R, dt=float(h), t0=0.0)
        self._every = max(1, int(round(1.0 / (s.rate_hz * dt_sample_s))))
        self._k = 0
        self._i_sum = 0.0
        self._n = 0
        self._t = 0.0

    def step(self, current_a, voltage_v, dt_s):
        self._k += 1
        if self._k == 1:
            return NAN  # first sample initialises nothing further (x0 given)
        self._t += dt_s
        self._i_sum += current_a
        self._n += 1
        if self._n < self._every:
            return NAN
        i_mean = self._i_sum / self._n
        self._i_sum, self._n = 0.0, 0
        m = self.m
        u = m.InputContainer({"i": i_mean})
        z = m.OutputContainer({"t": float(self.ukf.filter.x[0]), "v": voltage_v})
        self.ukf.estimate(self._t, u, z)
        self.updates += 1
        return voltage_v - float(self.ukf.filter.y[1])

    @property
    def soc(self):
        return progpy_soc(self._p, float(self.ukf.filter.x[1]))

    @property
    def capacity_c(self):
        return float(self._p["CMax"])


def build_estimators(circuit: BatteryCircuit, ekf_cfg: EstimatorConfig,
                     adaptive_cfg: AdaptiveConfig, ukf: UkfSettings, soc0: float,
                     names=ESTIMATOR_NAMES) -> dict[str, _Base]:
    make = {
        "uav_prop_ekf": lambda: UavPropEKF(circuit, ekf_cfg, soc0),
        "uav_prop_ekf_adaptive": lambda: AdaptiveEKF(circuit, ekf_cfg, adaptive_cfg, soc0),
        "paper_open_loop": lambda: OpenLoop(circuit, soc0),
        "coulomb_counting": lambda: CoulombCounter(circuit.capacity_c, soc0),
        "px4_style": lambda: PX4Style(circuit),
        "progpy_ukf": lambda: ProgPyUKF(ukf, soc0, circuit.params, noise=ekf_cfg),
    }
    out = {n: make[n]() for n in names}
    for e in out.values():
        e.nominal_circuit = circuit
    return out
