"""Forecast along the plan, learnt load, way home, best speeds (issue 13): fast checks against
independent computations and known answers."""
import math

import numpy as np
import pytest

from uav_prop_model.forecast import uncertainty as unc
from uav_prop_model.forecast.best_speeds import best_speeds, level_power_curve
from uav_prop_model.forecast.load_forecast import LoadLearner
from uav_prop_model.forecast.plan import (KIND_CLIMB, Leg, Plan, PlanProgress,
                                          plan_from_mission, resolve)
from uav_prop_model.forecast.plan_forecast import integrate_plan
from uav_prop_model.forecast.power_model import PowerModel
from uav_prop_model.forecast.battery_estimate import BatteryEstimate
from uav_prop_model.forecast.processor import ForecastProcessor
from uav_prop_model.forecast.way_home import (point_of_no_return,
                                              point_of_no_return_bounds, return_cost)
from uav_prop_model.forecast.wind import ground_speed_mps, heading_rad
from uav_prop_model.forecast.mission import Mission
from uav_prop_model.propulsion.powertrain import Powertrain
from uav_prop_model.bench.simulation import simulate


@pytest.fixture(scope="module")
def pt():
    return Powertrain.from_config()


# ---- wind triangle ------------------------------------------------------------------------------
def test_wind_triangle_known_answers():
    north, east = 0.0, math.pi / 2
    assert ground_speed_mps(15.0, north, -5.0, 0.0) == pytest.approx(10.0)      # headwind
    assert ground_speed_mps(15.0, north, 5.0, 0.0) == pytest.approx(20.0)       # tailwind
    assert ground_speed_mps(5.0, north, 0.0, 3.0) == pytest.approx(4.0)         # 3-4-5
    assert ground_speed_mps(15.0, east, 0.0, -5.0) == pytest.approx(10.0)       # east, headwind
    assert math.degrees(heading_rad(5.0, north, 0.0, 3.0)) == pytest.approx(
        360.0 - math.degrees(math.asin(0.6)))                                   # crab left
    assert math.isnan(ground_speed_mps(10.0, north, -12.0, 0.0))                # blown back
    assert math.isnan(ground_speed_mps(10.0, north, 0.0, 11.0))                 # cannot hold


def test_mission_length_leg_takes_the_wind():
    m = Mission.from_dict({"wind_north_mps": -5.0, "segments": [
        {"airspeed_mps": 15.0, "length_m": 6000.0, "track_deg": 0.0},
        {"airspeed_mps": 15.0, "length_m": 6000.0, "track_deg": 180.0}]})
    assert m.segments[0].duration_s == pytest.approx(600.0)     # 10 m/s against
    assert m.segments[1].duration_s == pytest.approx(300.0)     # 20 m/s with
    assert m.position_m(600.0) == pytest.approx((6000.0, 0.0), abs=1e-6)
    assert m.position_m(900.0) == pytest.approx((0.0, 0.0), abs=1e-6)


# ---- plan forecast against an independent integration --------------------------------------------
@pytest.mark.parametrize("t0", [0.0, 900.0, 2100.0])
def test_plan_forecast_matches_the_simulation(pt, t0):
    """simulation.simulate flies the whole dynamic mission (powertrain solved every 0.5 s);
    the forecast from its state at t0 must land where it lands and reach the reserve when
    it does."""
    m = Mission.builtin("dynamic")
    dt = 0.5
    rec = simulate(m, pt, dt_s=dt, endurance=False)
    k0 = int(round(t0 / dt))
    x = pt.initial_state(1.0)
    for j in range(k0):
        x = np.array(pt.battery.step_scalar(*x, rec["battery_current_a"][j], dt))
    i = m.segment_index(t0)
    legs = resolve(plan_from_mission(m), i, t0 - m.segments[i].start_time_s,
                   rec["altitude_m"][k0])
    r = integrate_plan(legs, pt.battery, x, PowerModel(pt), 0.2, dt_s=5.0)
    assert r.plan_remaining_s == pytest.approx(m.duration_s - t0, abs=1.0)
    assert r.landing_soc == pytest.approx(float(rec["final_soc"]), abs=0.003)
    assert r.landing_voltage_v == pytest.approx(float(rec["final_voltage_v"]), abs=0.03)
    k_res = int(np.flatnonzero(rec["soc"] <= 0.2)[0])
    assert r.time_to_reserve_s == pytest.approx(rec["t_s"][k_res] - t0, abs=5.0)
    assert r.reserve_reached and r.limit_leg == len(m.segments) - 1


@pytest.mark.parametrize("limit", ["reserve_soc", "cutoff_voltage"])
def test_the_held_leg_after_the_plan_takes_long_steps_and_lands_on_the_short_step(pt, limit):
    """After the plan one flight condition is held until the limit: ``held_dt_s`` steps give
    the same limit as the plan's step (a step that would pass the reserve or the cut-off is
    redone at ``dt_s``) in a fraction of the samples."""
    legs = resolve(Plan("p", (Leg(duration_s=120.0, airspeed_mps=14.0),)), 0, 0.0, 100.0)
    x = tuple(pt.battery.initial_state(0.95))
    reserve, cut = (0.2, None) if limit == "reserve_soc" else \
        (0.0, pt.battery.ocv_at_soc_v(0.3))          # the cut-off before any reserve
    fine = integrate_plan(legs, pt.battery, x, PowerModel(pt), reserve, dt_s=5.0,
                          v_cutoff_v=cut)
    held = integrate_plan(legs, pt.battery, x, PowerModel(pt), reserve, dt_s=5.0,
                          v_cutoff_v=cut, held_dt_s=60.0)
    assert fine.limit == held.limit == limit and fine.time_to_reserve_s > 1500.0
    assert held.time_to_reserve_s == pytest.approx(fine.time_to_reserve_s, abs=1.0)
    assert held.limit_charge_c == pytest.approx(fine.limit_charge_c, rel=1e-3)
    assert held.range_m == pytest.approx(fine.range_m, rel=1e-3)
    assert len(held.t_s) < 0.2 * len(fine.t_s)
    assert held.t_s[:25] == fine.t_s[:25]            # the plan itself at its own step
    assert held.t_s[-1] - held.t_s[-2] == pytest.approx(5.0)   # the limit's step: dt_s


def test_after_a_plan_that_ends_descending_the_aircraft_flies_level_at_its_end(pt):
    """After the plan the last leg's airspeed is held in level flight at the plan end's
    altitude and position: a final descent (or landing) does not go on for ever at its lower
    power (it did: the time to reserve of every plan ending in RTL or LAND was the endurance
    of an endless descent), and the way home is from where the plan ends."""
    x = tuple(pt.battery.initial_state(0.9))
    out = Leg(airspeed_mps=14.0, north_m=3000.0, east_m=0.0)
    down = Leg(kind=KIND_CLIMB, airspeed_mps=14.0, target_altitude_m=0.0, climb_rate_mps=-1.0)
    legs = resolve(Plan("p", (out, down)), 0, 0.0, 100.0, (0.0, 0.0))
    level = resolve(Plan("q", (out, down, Leg(airspeed_mps=14.0, duration_s=1e6))), 0, 0.0,
                    100.0, (0.0, 0.0))
    assert legs[-1].climb_rate_mps == pytest.approx(-1.0)
    r = integrate_plan(legs, pt.battery, x, PowerModel(pt), 0.2, dt_s=5.0)
    ref = integrate_plan(level, pt.battery, x, PowerModel(pt), 0.2, dt_s=5.0)
    assert r.limit == ref.limit == "reserve_soc" and r.time_to_reserve_s > r.plan_remaining_s
    assert r.time_to_reserve_s == pytest.approx(ref.time_to_reserve_s, abs=1.0)
    assert legs[-1].position_m(legs[-1].duration_s) == (3000.0, 0.0)   # a descent in place
    assert (r.north_m[-1], r.east_m[-1]) == (3000.0, 0.0)
    assert r.altitude_m[-1] == pytest.approx(0.0)


def test_plan_ends_where_the_flight_ends():
    m = Mission.builtin("dynamic")
    full = plan_from_mission(m)
    assert len(full.legs) == len(m.segments)
    cut = plan_from_mission(m, end_time_s=150.0)       # inside the second climb (61..183 s)
    assert len(cut.legs) == 2
    assert cut.legs[-1].target_altitude_m == pytest.approx(m.sample(150.0).altitude_m)
    legs = resolve(cut, 0, 0.0, 0.0)
    assert sum(tl.duration_s for tl in legs) == pytest.approx(150.0, abs=0.5)


def test_plan_forecast_below_reserve_is_zero(pt):
    x = tuple(pt.battery.initial_state(0.15))
    legs = resolve(Plan("p", (Leg(duration_s=600.0, airspeed_mps=14.0),)), 0, 0.0, 100.0)
    r = integrate_plan(legs, pt.battery, x, PowerModel(pt), 0.2)
    assert r.time_to_reserve_s == 0.0 and r.limit == "reserve_soc"
    assert r.landing_soc < 0.15


def test_plan_progress_from_time_and_item():
    plan = Plan("p", (Leg(duration_s=100.0, autopilot_item_index=3),
                      Leg(duration_s=50.0, autopilot_item_index=4), Leg(duration_s=10.0)))
    pr = PlanProgress()
    pr.set_plan(plan, 0, 20.0, 1000.0, 100.0)
    assert pr.at(1050.0) == (0, pytest.approx(70.0))
    assert pr.at(1090.0) == (1, pytest.approx(10.0))
    assert pr.at(1200.0) == (2, pytest.approx(70.0))
    assert pr.at(1010.0, autopilot_item=4)[0] == 1


# ---- learnt load and the payload the model does not know -----------------------------------------
def test_unmodelled_payload_shows_within_a_minute(pt):
    ll = LoadLearner()
    t = 0.0
    while t < 600.0:
        ll.update(t, 80.0, 80.0, 0.0)
        t += 0.1
    assert abs(ll.bias_w) < 1e-9
    t_on = t
    while t < t_on + 60.0:
        ll.update(t, 120.0, 80.0, 0.0)          # +40 W the model does not know
        t += 0.1
    assert ll.bias_w > 0.95 * 40.0
    # and the plan forecast shortens accordingly: P + 40 W instead of P
    fp = ForecastProcessor(pt)
    fp.load = ll
    fp.set_flight(14.0, 300.0)
    fp.set_plan(Plan("p", (Leg(duration_s=7200.0, airspeed_mps=14.0),)), 0, 0.0, t)
    c = pt.battery
    bat = BatteryEstimate(c, tuple(c.initial_state(0.8)), 0.8, 0.005)
    with_bias = fp.forecast(t, bat, 0.2)
    ll.bias_w = 0.0
    without = fp.forecast(t, bat, 0.2)
    assert with_bias.forecast == "plan"
    ratio = with_bias.time_to_reserve_s / without.time_to_reserve_s
    p = PowerModel(pt).battery_power_w(14.0, 0.0, 300.0, 0.5)
    assert ratio == pytest.approx(p / (p + 40.0), rel=0.03)


def test_learnt_load_forecasts():
    ll = LoadLearner(window_s=300.0)
    t = 0.0
    while t <= 1200.0:                          # 10 min level at 70 W, 10 min climbing at 200 W
        climbing = t >= 600.0
        p = 200.0 if climbing else 70.0
        ll.update(t, p, p, 2.0 if climbing else 0.0)
        t += 0.5
    assert ll.forecast("since_takeoff") == pytest.approx(135.0, rel=0.01)
    assert ll.forecast("window") == pytest.approx(200.0, rel=0.01)
    assert ll.forecast("level") == pytest.approx(70.0, rel=0.01)
    climb_out = LoadLearner()
    for k in range(3000):                      # 300 s of climbing only: no level forecast
        climb_out.update(0.1 * k, 230.0, 230.0, 2.0)
    assert math.isnan(climb_out.forecast("level"))
    assert climb_out.forecast("since_takeoff") == pytest.approx(230.0)
    assert 0.3 < ll.relative_sigma("since_takeoff") < 0.7


def test_realised_error_measures_the_forecast():
    from uav_prop_model.forecast.load_forecast import RealisedError

    r = RealisedError(horizons_s=(300.0,), every_s=30.0)
    e = 0.0
    for k in range(2000):                     # the flight draws 100 W, the forecast says 80
        t = float(k)
        r.update(t, e)
        r.offer(t, e, lambda h: 80.0 * h)
        e += 100.0
    assert r.sigma() == pytest.approx(0.25, rel=1e-3)
    r.update(0.0, 0.0)                        # time went back: start over
    assert math.isnan(r.sigma())


# ---- bounds --------------------------------------------------------------------------------------
def test_bounds_and_scores():
    assert unc.z_of(0.9) == pytest.approx(1.6449, abs=1e-4)
    src = unc.Sources(sigma_qb_c=100.0, capacity_rel=0.0, load_rel=0.0)
    assert unc.time_sigma_s(src, 10000.0, 10000.0, 10.0) == pytest.approx(10.0)
    src = unc.Sources(sigma_qb_c=0.0, load_rel=0.1)
    assert unc.time_sigma_s(src, 10000.0, 10000.0, 10.0) == pytest.approx(100.0)
    assert unc.interval(100.0, 10.0) == pytest.approx((100 - 16.449, 100 + 16.449), abs=1e-3)
    # CRPS of a Gaussian at its mean: sigma (sqrt(2) - 1) / sqrt(pi)
    assert unc.crps_gaussian(0.0, 0.0, 1.0) == pytest.approx(
        (math.sqrt(2) - 1) / math.sqrt(math.pi))
    assert unc.pit(1.0, 0.0, 1.0) == pytest.approx(0.8413, abs=1e-4)


# ---- way home ------------------------------------------------------------------------------------
def test_return_cost_with_the_wind(pt):
    c = pt.battery
    x = tuple(c.initial_state(0.8))
    pm = PowerModel(pt)
    # 6 km north of home, wind 5 m/s towards the south: a tailwind on the way home
    tail = return_cost(c, x, pm, 6000.0, 0.0, 100.0, 15.0, (-5.0, 0.0))
    head = return_cost(c, x, pm, 6000.0, 0.0, 100.0, 15.0, (5.0, 0.0))
    assert tail.time_s == pytest.approx(300.0) and head.time_s == pytest.approx(600.0)
    assert head.charge_c == pytest.approx(2.0 * tail.charge_c, rel=0.01)
    assert tail.energy_j == pytest.approx(tail.power_w * 300.0)


def test_point_of_no_return_flying_away(pt):
    """Out at 15 m/s ground speed from home at constant power, back at 15 m/s: PNR where the
    charge left equals the return's; the forecast's PNR against a direct search."""
    c = pt.battery
    pm = PowerModel(pt)
    plan = Plan("away", (Leg(airspeed_mps=15.0, length_m=60000.0, north_m=60000.0,
                             east_m=0.0),))
    legs = resolve(plan, 0, 0.0, 100.0, (0.0, 0.0))
    x0 = tuple(c.initial_state(0.9))
    traj = integrate_plan(legs, c, x0, pm, 0.2, dt_s=5.0)
    src = unc.Sources(sigma_qb_c=50.0, load_rel=0.02, dt_s=5.0)
    t_pnr, sig, here = point_of_no_return(traj, c, pm, 0.2, 15.0, src, (0.0, 0.0), 0.0,
                                          (0.0, 0.0))
    # direct search: fly out t seconds (circuit at the leg's power), then home at 15 m/s
    p = pm.battery_power_w(15.0, 0.0, 100.0, 0.6)

    def lands_above(t_out):
        x = x0
        for _ in range(2 * int(t_out)):      # out, and the same distance back at 15 m/s
            x = c.step_scalar(*x, c.current_for_power(x, p), 1.0)
            if c.soc(x) <= 0.2:
                return False
        return True

    lo, hi = 0.0, traj.time_to_reserve_s
    while hi - lo > 2.0:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lands_above(mid) else (lo, mid)
    assert t_pnr == pytest.approx(0.5 * (lo + hi), rel=0.01)
    assert 0.0 < sig < 0.05 * t_pnr
    assert here.distance_m == 0.0


def test_point_of_no_return_bounds_where_the_margin_stops_shrinking(pt):
    """Out 15 km and back along a plan, then a loiter over home: the margin (charge left
    after turning home) shrinks at ~2I outbound, stays flat inbound (the way home shortens as
    fast as the charge goes) and shrinks at I over home. The PNR lies just before the turn;
    a pack with z sigma more charge need not turn before it is home. The bounds are where the
    margin's quantiles cross zero, so they must equal the PNRs of the plan flown from q_b -/+
    z sigma (a direct computation); a symmetric t -/+ z sigma/rate at the crossing cannot."""
    c, pm = pt.battery, PowerModel(pt)
    plan = Plan("out_back", (Leg(airspeed_mps=15.0, length_m=15000.0, north_m=15000.0,
                                 east_m=0.0),
                             Leg(airspeed_mps=15.0, length_m=15000.0, north_m=0.0, east_m=0.0),
                             Leg(airspeed_mps=15.0, duration_s=4000.0)))
    legs = resolve(plan, 0, 0.0, 100.0, (0.0, 0.0))
    x0 = tuple(c.initial_state(0.72))
    z, sq = unc.z_of(0.9), 300.0

    def pnr(dq, sigma):
        traj = integrate_plan(legs, c, (x0[0] + dq, x0[1], x0[2]), pm, 0.2, dt_s=5.0)
        return point_of_no_return_bounds(traj, c, pm, 0.2, 15.0,
                                         unc.Sources(sigma_qb_c=sigma, dt_s=5.0), (0.0, 0.0),
                                         0.0, (0.0, 0.0), coverage=0.9)

    r = pnr(0.0, sq)
    assert 900.0 < r.t_s < 1000.0                      # before the turn at 1000 s
    assert r.lower_s == pytest.approx(pnr(-z * sq, 0.0).t_s, abs=10.0)
    assert r.upper_s == pytest.approx(pnr(z * sq, 0.0).t_s, abs=10.0)
    assert r.upper_s - r.t_s > 10.0 * (r.t_s - r.lower_s)   # home first: far later
    assert r.sigma_s == pytest.approx((r.upper_s - r.lower_s) / (2.0 * z))


# ---- best speeds ---------------------------------------------------------------------------------
def test_best_speeds(pt):
    pm = PowerModel(pt)
    curve = level_power_curve(pm, 100.0, 0.7)
    still = best_speeds(pm, 100.0, 0.7)
    v_grid_min = min(curve, key=lambda vp: vp[1])[0]
    assert abs(still.best_endurance_airspeed_mps - v_grid_min) <= 0.5
    assert still.best_range_airspeed_mps > still.best_endurance_airspeed_mps
    head = best_speeds(pm, 100.0, 0.7, track_rad=0.0, wind=(-6.0, 0.0))
    tail = best_speeds(pm, 100.0, 0.7, track_rad=0.0, wind=(6.0, 0.0))
    assert head.best_range_airspeed_mps > still.best_range_airspeed_mps > \
        tail.best_range_airspeed_mps
    assert head.best_range_ground_speed_mps == pytest.approx(
        head.best_range_airspeed_mps - 6.0, abs=1e-6)


def test_reserve_not_reached_within_the_plan_only_when_the_lower_bound_says_so(pt):
    """Issue 24 item 4: with the plan ending a little after the forecast reaches the reserve
    (bench aged pack: 74 % of forecasts said 'not reached', it was, 164 s before the end), the
    flag follows the lower bound of the time to reserve, not the median."""
    c = pt.battery

    def flag(plan_s, soc_sigma):
        fp = ForecastProcessor(pt)
        fp.set_flight(14.0, 300.0)
        fp.set_plan(Plan("p", (Leg(duration_s=plan_s, airspeed_mps=14.0),)), 0, 0.0, 0.0)
        o = fp.forecast(0.0, BatteryEstimate(c, tuple(c.initial_state(0.8)), 0.8, soc_sigma),
                        0.2)
        return o

    t_res = flag(36000.0, 0.001).time_to_reserve_s
    o = flag(0.95 * t_res, 0.05)           # the median after the plan end, the bound before
    assert o.time_to_reserve_s > o.plan_remaining_s > o.time_to_reserve_lower_s
    assert o.reserve_reached
    o = flag(0.7 * t_res, 0.001)           # even the lower bound after the plan end
    assert o.time_to_reserve_lower_s > o.plan_remaining_s and not o.reserve_reached
    assert flag(1.1 * t_res, 0.001).reserve_reached


def test_a_forecast_that_reaches_its_horizon_says_so(pt):
    """Idling on the pad (a few W, no plan) the reserve lies beyond the forecast's horizon:
    the time is the horizon and its bounds are unknown, which the status says (it read "ok"
    with a 21600 s time and NaN bounds on the shared ArduCopter log's pad)."""
    c = pt.battery
    fp = ForecastProcessor(pt)
    bat = BatteryEstimate(c, tuple(c.initial_state(0.9)), 0.9, 0.01)
    idle = fp.forecast(0.0, bat, 0.2, 2.0)              # present power 2 W
    assert idle.time_to_reserve_s == fp.s.horizon_s and idle.valid
    assert "reserve not reached within the 21600 s horizon at 2 W" in idle.status_text
    flying = fp.forecast(1.0, bat, 0.2, 80.0)
    assert flying.time_to_reserve_s < fp.s.horizon_s and "horizon" not in flying.status_text


def test_climb_power_on_its_grid_is_the_exact_difference_and_solves_once_per_cell(pt):
    """The learnt load asks the climb power of every battery sample; a measured flight
    condition's noise made each a new cache key (2 solves per sample on bags/docile). On the
    grid (bilinear between airspeeds 0.5 m/s and climb rates 0.1 m/s apart) it is within 1 W of
    the exact difference at 14 m/s, and noisy samples around one condition reuse its cells."""
    import random
    exact = PowerModel(pt)
    pm = PowerModel(pt)
    rng = random.Random(3)
    for _ in range(200):
        v, c = 14.0 + rng.gauss(0.0, 0.3), 1.0 + rng.gauss(0.0, 0.2)
        want = exact.battery_power_w(v, c, 300.0, 0.7) - exact.battery_power_w(v, 0.0, 300.0,
                                                                                0.7)
        assert pm.climb_power_w(v, c, 300.0, 0.7) == pytest.approx(want, abs=1.0)
    assert pm.solves < exact.solves / 3, (pm.solves, exact.solves)
