"""The reference implementation of the fixed-parameter filter on
``filterpy.kalman.ExtendedKalmanFilter`` (the same model and Joseph-form update as
:class:`~uav_prop_model.battery.ekf.BatteryEKF`): the test oracle of its Jacobians and numbers."""
from __future__ import annotations


import numpy as np

from .circuit import BatteryCircuit
from .endurance import endurance_quasi_steady
from .ekf import BatteryEKF
from .ekf_config import EstimatorConfig
from .jacobians import _iterated_linearization, _symmetrize_floor, step_and_jacobians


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
