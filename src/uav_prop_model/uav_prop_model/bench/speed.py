"""Speed of the bench: one powertrain solve, one filter step, a mission through the filter
and through the estimator node's ROS-free processor."""
from __future__ import annotations

import statistics
import time

from ..battery.chemistry import BatteryParams
from ..battery.circuit import BatteryCircuit
from ..filters import BatteryEKF, EstimatorConfig
from .scenarios import DT_S


def _median_us(fn, number: int, repeat: int) -> float:
    fn()
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number * 1e6)
    return statistics.median(runs)


def measure_speed(params: BatteryParams, ekf_cfg: EstimatorConfig, adaptive_cfg,
                  docile_data: dict, quick: bool = False) -> dict:
    from ..propulsion.aerodynamics import FlightCondition
    from ..filters import AdaptiveBatteryEKF
    from ..propulsion.powertrain import Powertrain

    rep = 3 if quick else 7
    pt = Powertrain.from_config()
    x = pt.initial_state(0.8)
    fc = FlightCondition(14.0, 0.0, 304.8)
    solve_us = _median_us(lambda: pt.solve(fc, x), 300 if quick else 2000, rep)
    c = BatteryCircuit(params)
    ekf = BatteryEKF(c, ekf_cfg, soc0=0.8)
    ekf.initialize(11.8, 7.0)
    ekf_us = _median_us(lambda: ekf.step(7.0, 11.75, 0.1), 500 if quick else 5000, rep)
    aekf = AdaptiveBatteryEKF(c, ekf_cfg, adaptive_cfg, soc0=0.8)
    aekf.initialize(11.8, 7.0)
    aekf_us = _median_us(lambda: aekf.step(7.0, 11.75, 0.1), 300 if quick else 3000, rep)
    im, vm = docile_data["current_meas_a"].tolist(), docile_data["voltage_meas_v"].tolist()
    sim_s = (len(im) - 1) * DT_S

    def ekf_mission():
        f = BatteryEKF(c, ekf_cfg, soc0=1.0)
        st = f.step
        for k in range(len(im)):
            st(im[k], vm[k], DT_S)

    runs = []
    for _ in range(rep):
        t0 = time.perf_counter()
        ekf_mission()
        runs.append(time.perf_counter() - t0)
    x_rt_ekf = sim_s / statistics.median(runs)
    out = {"solve_us": solve_us, "ekf_us": ekf_us, "ekf_adaptive_us": aekf_us,
           "mission_x_realtime_battery_ekf": x_rt_ekf, "mission_sim_s": sim_s,
           "repeats": rep}
    proc = _processor_x_realtime(im, vm, min(rep, 3))
    out["mission_x_realtime_estimator_processor"] = proc
    out["mission_x_realtime"] = proc
    out["mission_x_realtime_code_path"] = "estimation.EstimatorProcessor.on_battery"
    return out


def _processor_x_realtime(im, vm, rep: int):
    """Docile mission through the estimator node's processor (ROS-free, as the node runs it
    minus the message conversions)."""
    from ..estimation import BatterySample, EstimatorProcessor

    msgs = [BatterySample.discharging(k * DT_S, float(vm[k]), float(im[k]))
            for k in range(len(im))]
    sim_s = (len(im) - 1) * DT_S
    runs = []
    for _ in range(rep):
        proc = EstimatorProcessor({"initial_soc": 1.0})
        on = proc.on_battery
        t0 = time.perf_counter()
        for k, m in enumerate(msgs):
            on(m, k * DT_S)
        runs.append(time.perf_counter() - t0)
    return sim_s / statistics.median(runs)
