"""The whole estimator (``EstimatorProcessor`` at the node's defaults) on bench scenarios,
with the propulsion model beside it (issue 23: a payload the model does not know).

    python -m uav_prop_model.bench.processor_scenarios [SCENARIO ...]
        (default: dynamic_payload_step dynamic_nominal)

The bench's truth and measured samples (:func:`.scenarios.simulate_truth`: the truth pack,
sensor noise, an unplanned payload switched on in the truth only) go in as BatteryState
samples; the propulsion model's prediction is the nominal mission profile's (the paper's
chain, no payload), as the propulsion node would publish it. Unlike ``python -m
uav_prop_model.bench`` (the bare filters on the measured current), this runs the current
check, the model trust and the outputs. Scored on the valid outputs from ``SCORE_FROM_S``:
SOC RMSE [points], the fraction within 2 sigma of the true SOC, and the samples stepped with
the model current.
"""
from __future__ import annotations

import math
import sys

import numpy as np

SCORE_FROM_S = 300.0
TARGETS = {"dynamic_payload_step": {"soc_rmse_points": 1.0, "within_2_sigma": 0.90}}


def run(name: str) -> dict:
    from ..battery.chemistry import BatteryParams
    from ..estimation import BatterySample, EstimatorProcessor, FlightSample, PropulsionSample
    from ..propulsion.powertrain import Powertrain
    from .scenarios import all_scenarios, mission_profile, plan_scenarios, simulate_truth

    scn = next((s for s in all_scenarios() + plan_scenarios() if s.name == name), None)
    if scn is None:
        raise ValueError(f"unknown scenario {name!r}")
    prof = mission_profile(scn.mission, powertrain=Powertrain.from_config())
    d = simulate_truth(scn, BatteryParams.from_yaml(), prof)
    est = EstimatorProcessor({"initial_soc": scn.assumed_soc0})
    last = len(prof["power_w"]) - 1
    err, inside, on_model = [], 0, 0
    for k, t in enumerate(d["t_s"]):
        j = min(k, last)
        est.on_propulsion(PropulsionSample(t, True, float(prof["current_a"][j]),
                                           float(prof["power_w"][j]),
                                           FlightSample(float(prof["airspeed_mps"][j]), 0.0,
                                                        float(prof["altitude_m"][j]))), t)
        out = est.on_battery(BatterySample.discharging(t, float(d["voltage_meas_v"][k]),
                                                       float(d["current_meas_a"][k])), t)
        on_model += out.estimator_state.current_source == "model"
        e = out.endurance
        if e is not None and e.valid and t >= SCORE_FROM_S:
            x = e.soc - float(d["soc_true"][k])
            err.append(x)
            inside += abs(x) <= 2.0 * e.soc_std
    e = np.array(err)
    trust = {x.name: x for x in est.diagnostics(float(d["t_s"][-1]))}.get("model")
    return {"scenario": name, "description": scn.description,
            "soc_rmse_points": 100.0 * math.sqrt(float(np.mean(e ** 2))) if e.size else math.nan,
            "within_2_sigma": inside / e.size if e.size else math.nan,
            "valid_outputs": int(e.size), "samples_on_model_current": int(on_model),
            "model_diagnostic": trust.message if trust is not None else ""}


def main(argv: list[str] | None = None) -> int:
    names = (sys.argv[1:] if argv is None else argv) or ["dynamic_payload_step",
                                                         "dynamic_nominal"]
    for n in names:
        r = run(n)
        tgt = TARGETS.get(n, {})
        print(f"{n}: SOC RMSE {r['soc_rmse_points']:.2f} points"
              f"{' (target <= %g)' % tgt['soc_rmse_points'] if tgt else ''}, within 2 sigma "
              f"{r['within_2_sigma']:.3f}{' (target >= %g)' % tgt['within_2_sigma'] if tgt else ''}"
              f", valid outputs {r['valid_outputs']}, samples on the model current "
              f"{r['samples_on_model_current']}; model: {r['model_diagnostic']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
