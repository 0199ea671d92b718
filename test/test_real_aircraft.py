"""Issue 23 on real logs: a model that has not matched this aircraft's measurements must not
overrule them.

The real PX4 quadrotor log (../shared/data/autopilot, MIT) streamed as the MAVLink PX4 sends
(VFR_HUD with the ground speed as airspeed) through the bridge's core into the nodes'
processors, with the paper's fixed-wing model beside it: the measured current is used, the
SOC follows the coulomb count within 2 sigma, exactly as battery-only."""
import pytest

from uav_prop_model.bench import real_bridge

LOG = real_bridge.default_log()
pytestmark = pytest.mark.skipif(not LOG.is_file(), reason=f"no {LOG}")


def test_px4_quad_through_the_bridge_keeps_the_measured_current():
    fc = real_bridge.run(LOG, None, with_flight=True)
    bo = real_bridge.run(LOG, None, with_flight=False)
    assert fc["mav_type"] == 2 and fc["position_samples"] > 500
    m = fc["metrics"]
    assert m["soc_2sigma_coverage"] >= 0.95, fc            # was 0.74 (model current)
    assert fc["current_sources"] == ["measured"]
    assert abs(fc["soc_last"] - fc["soc_first"]) < 0.1     # no collapse
    # adding the flight condition never makes the battery-only estimate worse
    assert m["soc_rmse_vs_coulomb"] <= bo["metrics"]["soc_rmse_vs_coulomb"] + 1e-3
    assert m["valid_frac_airborne"] >= bo["metrics"]["valid_frac_airborne"] - 1e-9
