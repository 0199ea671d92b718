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


SOLAR = real_bridge.default_log().parents[1] / "flights" / "solar_surfer"


@pytest.mark.skipif(not SOLAR.is_dir(), reason=f"no {SOLAR}")
def test_solar_surfer_with_its_flight_condition_is_no_worse_than_battery_only(tmp_path):
    """The real fixed-wing (MIT Solar Surfer) with its measured airspeed, altitude and density
    and its owner's description (aircraft:=solar_surfer, 50 % off this flight's power): the
    model is not trusted, never replaces the measured current, and the SOC against the
    coulomb count is what battery-only gives, within 2 sigma >= 90 %."""
    from uav_prop_model.bags.flight_csv import convert
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.bench.realdata_aircraft import run_bag, score

    bag = convert(SOLAR, tmp_path / "ss")
    bag = getattr(bag, "out", bag)
    got = {}
    for kind, only in (("flight_condition", False), ("battery_only", True)):
        fd, d, cap, ocv = run_bag(bag, tmp_path / kind, ["aircraft:=solar_surfer"], only)
        got[kind] = score(fd, cap, ocv)
        if not only:
            with BagReader(tmp_path / kind) as r:
                sources = {deserialize(m.data, m.msgtype).current_source
                           for m in r.messages(["/uav_prop/estimator_state"])
                           if m.topic == "/uav_prop/estimator_state"}
            assert sources == {"measured"}, sources
    fc, bo = got["flight_condition"], got["battery_only"]
    assert fc["soc_2sigma_coverage"] >= 0.9, got
    assert abs(fc["soc_rmse_vs_coulomb"] - bo["soc_rmse_vs_coulomb"]) < 0.005, got
    assert abs(fc["voltage_rmse_airborne_v"] - bo["voltage_rmse_airborne_v"]) < 0.01, got
