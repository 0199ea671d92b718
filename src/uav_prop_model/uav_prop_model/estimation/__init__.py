"""ROS-free estimation: the estimator processor, plain samples in, plain records out.

:class:`EstimatorProcessor` (``estimator.py``) is what the estimator node, the bags' offline
runner and the bench run; the node only converts messages (``ros/estimator_node.py``).
It is a thin loop over parts it owns, each with its own state and a small public interface
(composed; no part reads another's private attributes, ``test/test_estimator_parts.py``):

* ``inputs.EstimatorInputs`` -- input rates, staleness, stamps and the clock, the
  propulsion model's latest sample, the current the filter is stepped with;
* ``fault_detector.FaultDetector`` -- current check, swap, voltage offset, pack fault;
* ``model_trust.ModelTrust`` -- the propulsion model's trust (its power vs the measured
  V x I) and the unmodelled load it learns;
* ``pack_filter.PackFilter`` -- the pack (nameplate, detected cells, powertrain) and the
  filter on it: predict/correct, get/set state, the guard, SOC sigma, endurance bounds;
* ``forecast_hook.PlanForecastHook`` -- the forecast along the plan;
* ``outputs.OutputBuilder`` -- endurance power and bounds, the output records, with
  ``status`` (the outputs' status and notes, the ``ekf`` diagnostic);
* ``state_persistence.StatePersistence`` -- the state file (save, load, resume).

Inputs: :mod:`.samples`; outputs: :mod:`.results`; parameters: :mod:`.estimator_params`
(``PARAMS``), the pack's :mod:`uav_prop_model.battery.pack_params`, the forecast's
:mod:`.forecast_hook`. Nothing here imports rclpy or a message package
(``test/test_estimation_ros_free.py``).
"""
from .estimator import NODE_NAME, PARAMS, EstimatorProcessor
from .results import (STATUS_DEGRADED, STATUS_INITIALIZING, STATUS_INVALID, STATUS_OK,
                      STATUS_STALE, BatteryStateEstimate, Endurance, FilterState, Forecast,
                      Outputs)
from .samples import (BatterySample, FlightSample, NavigationSample, PlanSample,
                      PropulsionSample)

__all__ = ["EstimatorProcessor", "PARAMS", "NODE_NAME", "BatterySample",
           "FlightSample", "PropulsionSample", "NavigationSample", "PlanSample", "FilterState",
           "Endurance", "BatteryStateEstimate", "Forecast", "Outputs", "STATUS_OK",
           "STATUS_INITIALIZING", "STATUS_DEGRADED", "STATUS_STALE", "STATUS_INVALID"]
