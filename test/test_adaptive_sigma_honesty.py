"""Issue 12, honest sigma of the default (adaptive) filter on bench scenarios it used to fail.

Each test runs one full bench scenario (simulated truth with its own pack and sensors) through
``tools.sigma_coverage`` and asks the promise of the published sigma: |SOC error| <= 2 sigma in
>= 90 % of the outputs.

* docile_soc_plus30 (pack at 0.7, configured full) and docile_sensor_noise_bias (+0.3 A current
  bias): with a constant k_r random walk (0.03/sqrt(s)) k_r wandered by +/-0.3 per 100 s of a
  0.5C loiter, where the sag hardly tells it from SOC; at low SOC (R_cp(SOC) climbing) it ran
  to its lower clip and SOC took the rest: 85 % and 77 % of outputs within 2 sigma. The walk
  now scales with the load (Joule heat), battery_ekf_adaptive.process_noise.
"""
import numpy as np
import pytest

from uav_prop_model.battery import BatteryCircuit, BatteryParams
from uav_prop_model.battery_ekf_adaptive import AdaptiveBatteryEKF
from uav_prop_model.tools.sigma_coverage import TARGET, run

ADAPTIVE = "uav_prop_ekf_adaptive"


@pytest.mark.parametrize("scenario", ["docile_soc_plus30", "docile_sensor_noise_bias"])
def test_published_sigma_is_honest(scenario):
    res = run(only=scenario, log=lambda *_: None, filters=(ADAPTIVE,))[scenario][ADAPTIVE]["published"]
    assert res["within_2sigma"] >= TARGET, res


def test_resistance_walk_follows_the_load():
    """No resistance drift at rest, 1C -> the configured density, 5C -> 5x (relative to k_r)."""
    f = AdaptiveBatteryEKF(BatteryCircuit(BatteryParams()))
    f.initialize(12.3, 0.0)
    f.x[4] = 2.0
    G = np.zeros(6)
    i_1c = f.circuit._cmax / 3600.0
    q = [f.process_noise(G, 1.0, cur)[4, 4] for cur in (0.0, i_1c, 5 * i_1c)]
    d = f.adaptive.process_noise_resistance_rel_per_sqrt_s_at_1c
    assert q[0] == 0.0
    assert q[1] == pytest.approx((d * 2.0) ** 2)
    assert q[2] == pytest.approx(25 * q[1])
