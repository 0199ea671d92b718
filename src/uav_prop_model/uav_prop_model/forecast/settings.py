"""The forecast's settings (:class:`ForecastSettings`, ROS-free).

The ones the estimator node takes as parameters are declared here, once, under the
parameter's name (:func:`~uav_prop_model.params.setting`); ``estimation.forecast_hook``'s
``FORECAST_PARAMS`` takes them from here. The plan's own defaults are
:class:`~.plan.PlanDefaults`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..params import setting
from . import uncertainty as unc
from .load_forecast import LOAD_FORECASTS
from .plan import PlanDefaults

__all__ = ["ForecastSettings"]


@dataclass(frozen=True)
class ForecastSettings:
    """The settings of :class:`~.processor.ForecastProcessor` (module docstring)."""

    forecast_dt_s: float = setting(5.0, "integration step of the forecast along the plan", "s",
                                   0.5, 60.0)
    forecast_held_dt_s: float = setting(
        30.0, "integration step after the plan (and without a plan), where one flight "
        "condition is held until the reserve; a step that would pass the reserve or the "
        "cut-off is redone at forecast_dt_s, which locates it", "s", 0.5, 600.0)
    forecast_coverage: float = setting(unc.NOMINAL_COVERAGE, "nominal coverage of the forecast "
                                       "bounds (central interval)", "-", 0.5, 0.999)
    no_plan_forecast: str = setting(
        "higher", "load forecast without a plan (chosen on the bench, docs/bench.md): the "
        "higher of the mean since take-off and the 30 s low-passed draw (higher), mean since "
        "take-off, the last window_s, mean level-flight power + measured-minus-model bias "
        "(level), or the low-passed draw (recent)", choices=LOAD_FORECASTS)
    load_learn_s: float = setting(120.0, "flight time before the learnt load replaces the "
                                  "present power", "s", 0.0, 3600.0)
    load_bias_tau_s: float = setting(20.0, "time constant of the measured-minus-model power "
                                     "bias (an unmodelled payload shows within ~3x this)", "s",
                                     0.1, 600.0)
    wind_std_mps: float = setting(1.0, "1-sigma of each wind component when the navigation "
                                  "gives none (way-home bounds)", "m/s", 0.0, 50.0)
    window_s: float = 600.0
    min_load_rel_sigma: float = 0.02
    horizon_s: float = 6 * 3600.0
    best_speeds_period_s: float = 10.0
    defaults: PlanDefaults = field(default_factory=PlanDefaults)

    def __post_init__(self):
        if self.no_plan_forecast not in LOAD_FORECASTS:
            raise ValueError(f"no_plan_forecast must be one of {LOAD_FORECASTS}, got "
                             f"{self.no_plan_forecast!r}")
