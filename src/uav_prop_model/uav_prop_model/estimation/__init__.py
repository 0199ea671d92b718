"""ROS-free estimation: the estimator processor, plain samples in, plain records out.

:class:`EstimatorProcessor` (``estimator.py`` and its parts ``estimator_*.py``) is what the
estimator node, the bag runner, the benchmark and the tools run; the node only converts
messages (``ros/estimator_node.py``). Inputs: :mod:`.samples`; outputs: :mod:`.results`;
parameters: :mod:`.estimator_params` (``PARAMS``), the pack's
:mod:`uav_prop_model.battery.pack_params`, the forecast's :mod:`.forecast_hook`. Nothing here imports rclpy or a message package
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
