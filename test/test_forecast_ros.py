"""The plan and navigation through the nodes' processors (no DDS): mission_player ->
propulsion -> battery_sim -> estimator, the first 150 s of the dynamic mission."""
import math

import pytest

from uav_prop_model.forecast.wind import ground_speed_mps, mean_ground_speed_mps
from uav_prop_model.forecast.mission import Mission
from uav_prop_model.ros.battery_sim_node import BatterySimProcessor
from uav_prop_model.ros.estimator_node import EstimatorMsgProcessor
from uav_prop_model.ros.forecast_io import latlon_from_local, local_from_latlon, plan_from_msg
from uav_prop_model.ros.mission_player_node import MissionPlayerProcessor
from uav_prop_model.ros.propulsion_node import PropulsionMsgProcessor
from uav_prop_model.bench.simulation import simulate


def _fly(with_plan: bool, until_s: float = 150.0, mission: str = "dynamic"):
    pl = MissionPlayerProcessor({"mission": mission, "rate_hz": 10.0})
    prop, sim = PropulsionMsgProcessor({}), BatterySimProcessor({})
    est = EstimatorMsgProcessor({"initial_soc": 1.0})
    forecasts, ends = [], []
    while not pl.done and (pl.last_tick_s or 0.0) < until_s:
        fc = pl.next_tick(0.0)
        t = pl.last_tick_s
        pm = pl.plan_message(t)
        if pm is not None and with_plan:
            est.on_plan(pm, t)
        nav = pl.navigation_message(t)
        if nav is not None:
            est.on_navigation(nav, t)
        ps = prop.on_flight_condition(fc, t)
        est.on_propulsion(ps, t)
        for meas, _ in sim.on_propulsion(ps, t):
            prop.on_battery(meas, t)
            out = est.on_battery(meas, t)
            if out.plan_forecast is not None:
                forecasts.append(out.plan_forecast)
            if out.endurance is not None:
                ends.append(out.endurance)
    return forecasts, ends


@pytest.fixture(scope="module")
def with_plan():
    return _fly(True)


def test_plan_forecast_published_at_1hz_and_used(with_plan):
    forecasts, ends = with_plan
    assert 140 <= len(forecasts) <= 152
    last = forecasts[-1]
    assert last.valid and last.plan_name == "dynamic"
    assert ends[-1].forecast == "plan" and ends[-1].valid
    # the plan lands where the whole mission simulated on the nominal pack lands
    final = float(simulate(Mission.builtin("dynamic"), dt_s=1.0, endurance=False)["final_soc"])
    assert last.landing_soc == pytest.approx(final, abs=0.03)
    assert last.landing_soc_lower < last.landing_soc < last.landing_soc_upper
    assert last.reserve_reached          # the paper's dynamic mission lands below 20 %
    assert last.time_to_reserve_lower_s < ends[-1].endurance_s < last.time_to_reserve_upper_s
    # the way home (the player gives positions): north of home, PNR before the reserve
    assert 1000.0 < last.home_distance_m < 3000.0
    assert 0.0 < last.point_of_no_return_s < last.time_to_reserve_s
    assert 8.0 < last.best_endurance_airspeed_mps < last.best_range_airspeed_mps < 25.0
    # range from the plan's legs (the 22 m/s return included), not endurance x present speed:
    # the mission's horizontal distance (no wind) from now until the forecast reserve time
    e = ends[-1]
    m, t_now = Mission.builtin("dynamic"), e.header.stamp.sec + 1e-9 * e.header.stamp.nanosec
    ahead = 0.0
    for k in range(int(e.endurance_s)):
        fc = m.sample(t_now + k + 0.5)
        ahead += math.sqrt(fc.airspeed_mps ** 2 - fc.climb_rate_mps ** 2)
    assert e.range_m == pytest.approx(ahead, rel=0.01)
    assert e.range_m > 1.05 * e.endurance_s * e.speed_mps
    assert e.range_lower_m < e.range_m < e.range_upper_m


def test_without_plan_learnt_load():
    forecasts, ends = _fly(False, 400.0)
    # climbing out (to 305 s) the present level-flight power, then the learnt level load
    at = {round(e.header.stamp.sec): e.forecast for e in ends if e.valid}
    assert at[200] == "present_power" and at[399] == "learnt_load"
    assert forecasts[-1].plan_name == "" and math.isnan(forecasts[-1].landing_soc)


def test_present_power_range_does_not_assume_the_headwind_ahead():
    """No plan, nothing learnt yet (level flight has not lasted a block): the endurance is the
    node's present-power one, but the range is at the present airspeed averaged over all
    tracks in the wind (the forecast's), not endurance x the present speed: on the outbound
    leg of out_and_back (15 m/s into a 6 m/s headwind) the ground speed is ~9 m/s, and the
    propulsion's flight condition (speed_mps) knows only the airspeed."""
    _, ends = _fly(False, 115.0, "out_and_back")
    e = [m for m in ends if m.valid][-1]
    assert e.forecast == "present_power"
    m = Mission.builtin("out_and_back")
    gs_mean = mean_ground_speed_mps(15.0, m.wind_north_mps, m.wind_east_mps)
    gs_leg = ground_speed_mps(15.0, 0.0, m.wind_north_mps, m.wind_east_mps)
    assert gs_leg < 10.0 < gs_mean < 0.97 * e.speed_mps
    assert e.range_m == pytest.approx(e.endurance_s * gs_mean, rel=0.01)
    assert e.range_lower_m == pytest.approx(e.endurance_lower_s * gs_mean, rel=0.01)
    assert e.range_upper_m == pytest.approx(e.endurance_upper_s * gs_mean, rel=0.01)


def test_plan_message_round_trip():
    pl = MissionPlayerProcessor({"mission": "out_and_back"})
    msg = pl.plan_message(0.0)
    plan = plan_from_msg(msg, pl.home)
    ref = pl.plan.legs
    for a, b in zip(plan.legs, ref):
        if math.isfinite(b.north_m):
            assert a.north_m == pytest.approx(b.north_m, abs=0.5)
            assert a.east_m == pytest.approx(b.east_m, abs=0.5)
    home = (47.0, 8.0)
    assert local_from_latlon(home, *latlon_from_local(home, 9000.0, -3000.0)) == \
        pytest.approx((9000.0, -3000.0), abs=0.5)
