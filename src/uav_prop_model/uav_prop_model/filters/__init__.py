"""The filters that estimate the battery's state from its measured voltage (ROS-free, filterpy).

* :mod:`.core`        -- :class:`CircuitFilter`: filterpy's EKF on the circuit, get/set state,
  ``predict``/``update``, the innovation gate, the covariance hygiene after an update.
* :mod:`.fixed`       -- :class:`BatteryEKF`: SOC and the RC voltages, the pack's parameters fixed
  (their uncertainty carried as a consider covariance, :mod:`.consider`).
* :mod:`.adaptive`    -- :class:`AdaptiveBatteryEKF`: also the capacity and resistance scales.
* :mod:`.settings`, :mod:`.adaptive_settings` -- the filters' tuning as typed settings.
* :mod:`.consistency` -- :class:`NisMonitor`: the innovations' consistency (NIS) over a window.

This package's names below are its public API; the estimator uses nothing else.
"""
from .adaptive import AdaptiveBatteryEKF
from .adaptive_settings import ADAPTIVE_PARAMS, AdaptiveConfig
from .consistency import NisMonitor
from .core import CircuitFilter
from .fixed import BatteryEKF
from .settings import ESTIMATOR_PARAMS, EstimatorConfig

__all__ = ["CircuitFilter", "BatteryEKF", "AdaptiveBatteryEKF", "EstimatorConfig",
           "AdaptiveConfig", "ESTIMATOR_PARAMS", "ADAPTIVE_PARAMS", "NisMonitor"]
