"""Issue 13, the flight ahead without a plan and the figures derived from the forecast: the
'higher' learnt load, log-normal time bounds (PIT, CRPS), the SOC-capacity covariance, an
open loiter (until the reserve) and the range from the forecast -- checked against known
answers and independent computations (scipy's log-normal, numerical integration)."""
import math

import numpy as np
import pytest
from scipy.stats import lognorm

from uav_prop_model.forecast import uncertainty as unc
from uav_prop_model.forecast.load_forecast import LoadLearner
from uav_prop_model.forecast.plan import KIND_LOITER, Leg, Plan, resolve
from uav_prop_model.forecast.plan_forecast import integrate_plan
from uav_prop_model.forecast.power_model import PowerModel
from uav_prop_model.forecast.battery_estimate import BatteryEstimate
from uav_prop_model.forecast.processor import ForecastProcessor
from uav_prop_model.forecast.wind import ground_speed_mps, mean_ground_speed_mps
from uav_prop_model.propulsion.powertrain import Powertrain


@pytest.fixture(scope="module")
def pt():
    return Powertrain.from_config()


# ---- the load forecast without a plan -----------------------------------------------------------
def _feed(ll, t0, t1, p, climb=0.0, dt=0.5):
    t = t0
    while t < t1 - 1e-9:
        ll.update(t, p, p, climb)
        t += dt
    return t


def test_higher_is_the_present_draw_when_it_is_sustained_and_the_mean_otherwise():
    ll = LoadLearner()
    _feed(ll, 0.0, 120.0, 230.0, climb=2.0)          # climb-out: no forecast yet
    assert math.isnan(ll.forecast("higher"))
    assert ll.forecast("recent") == pytest.approx(230.0, rel=1e-3)
    t = _feed(ll, 120.0, 720.0, 70.0)                  # 10 min level at 70 W
    sto = (120.0 * 230.0 + 600.0 * 70.0) / 720.0
    assert ll.forecast("since_takeoff") == pytest.approx(sto, rel=0.01)
    assert ll.forecast("recent") == pytest.approx(70.0, rel=1e-3)
    assert ll.forecast("higher") == pytest.approx(sto, rel=0.01)      # the mean (> 70 W)
    t = _feed(ll, t, t + 240.0, 170.0)                 # a 4 min dash at 170 W
    assert ll.forecast("recent") == pytest.approx(170.0, rel=0.01)   # 8 tau: settled
    assert ll.forecast("higher") == pytest.approx(170.0, rel=0.01)   # the draw (> the mean)
    assert ll.forecast("since_takeoff") < 130.0


def test_higher_is_the_average_when_the_draw_is_a_phase_the_flight_came_back_from():
    """Issue 24: the present mean is not the future mean. A sprint at a level the flight has
    already flown and come back from is a phase of the mix the average holds (the old
    'higher' forecast each repeated sprint as the whole future); a level never flown before
    is still taken as sustained."""
    ll = LoadLearner()
    t = _feed(ll, 0.0, 300.0, 70.0)                    # cruise
    t = _feed(ll, t, t + 120.0, 170.0)                 # sprint 1: a new level -> the draw
    assert ll.forecast("higher") == pytest.approx(ll.forecast("recent"))
    assert ll.forecast("higher") > 160.0
    t = _feed(ll, t, t + 300.0, 70.0)                  # back to cruise
    t = _feed(ll, t, t + 120.0, 172.0)                 # sprint 2: the same level again
    assert ll.forecast("recent") > 165.0
    sto = ll.forecast("since_takeoff")
    assert sto == pytest.approx((600.0 * 70.0 + 120.0 * 170.0 + 120.0 * 172.0) / 840.0,
                                rel=0.01)
    assert ll.forecast("higher") == pytest.approx(sto)   # the flight's average, not 172 W
    t = _feed(ll, t, t + 300.0, 70.0)
    t = _feed(ll, t, t + 240.0, 230.0)                 # a level never flown: sustained
    assert ll.forecast("higher") == pytest.approx(230.0, rel=0.01)


def test_a_payload_after_repeated_sprints_is_no_phase_of_the_flight():
    """The seen-phase rule of 'higher' is judged on the flight-condition power: a payload
    switched on (measured above the model) after sprints is a sustained change, added."""
    ll = LoadLearner()
    t = 0.0
    for p, dur in ((70.0, 300.0), (170.0, 120.0), (70.0, 300.0), (170.0, 120.0),
                   (70.0, 300.0)):                     # sprints, model = measured
        t = _feed(ll, t, t + dur, p)
    assert ll.forecast("higher") == pytest.approx(ll.forecast("since_takeoff"))
    while t < 1500.0:                                  # +40 W the model does not know
        ll.update(t, 110.0, 70.0, 0.0)
        t += 0.5
    assert ll.bias_w == pytest.approx(40.0, rel=0.01)
    # the flight's average flight-condition mix plus the payload, not the average alone
    res_mean = 40.0 * 360.0 / 1500.0                # 360 s of the 1500 s with it
    assert ll.forecast("higher") == pytest.approx(
        ll.forecast("since_takeoff") + 40.0 - res_mean, rel=0.01)
    assert ll.forecast("higher") > 125.0


def test_climb_power_is_not_learnt_as_level_flight_power(pt):
    """Issue 24: a long climb then a survey: the learnt load is the level-flight power, not
    the climb-out's (the climb's battery power above level flight, from the powertrain at
    the flight condition the processor receives, is taken out; the energy drawn is not)."""
    fp = ForecastProcessor(pt)
    pm = PowerModel(pt)
    p_climb, p_level = pm.battery_power_w(14.0, 1.5, 200.0, 0.8), \
        pm.battery_power_w(14.0, 0.0, 200.0, 0.8)
    assert p_climb > 1.8 * p_level
    fp.set_flight(14.0, 200.0)
    t = 0.0
    for climb, p, t1 in ((1.5, p_climb, 400.0), (0.0, p_level, 700.0)):
        while t < t1 - 1e-9:
            fp.on_power(t, p, p, climb)
            t += 0.5
    assert fp.load.energy_j == pytest.approx(400.0 * p_climb + 300.0 * p_level, rel=0.01)
    for name in ("since_takeoff", "higher", "window"):
        assert fp.load.forecast(name) == pytest.approx(p_level, rel=0.02), name


def test_processor_uses_the_higher_load_by_default(pt):
    fp = ForecastProcessor(pt)
    assert fp.s.no_plan_forecast == "higher"
    _feed(fp.load, 0.0, 600.0, 70.0)
    _feed(fp.load, 600.0, 900.0, 150.0)
    c = pt.battery
    bat = BatteryEstimate(c, tuple(c.initial_state(0.8)), 0.8, 0.005)
    o = fp.forecast(900.0, bat, 0.2, 70.0)
    assert o.forecast == "learnt_load"
    assert o.power_w == pytest.approx(fp.load.forecast("recent"), rel=0.01)
    assert o.power_w > 140.0


# ---- log-normal time bounds -----------------------------------------------------------------------
def test_time_bounds_are_log_normal_with_the_forecast_sigma():
    med, sig = 1000.0, 300.0
    s = unc.log_sigma(med, sig)
    assert lognorm.std(s, scale=med) == pytest.approx(sig, rel=1e-9)   # moment matched
    lo, hi = unc.time_interval(med, sig, 0.9)
    assert lo == pytest.approx(lognorm.ppf(0.05, s, scale=med), rel=1e-9)
    assert hi == pytest.approx(lognorm.ppf(0.95, s, scale=med), rel=1e-9)
    assert hi - med > med - lo                      # the long side is longer
    assert unc.pit_time(1400.0, med, sig) == pytest.approx(lognorm.cdf(1400.0, s, scale=med))
    xs = np.linspace(1.0, 30000.0, 600001)           # CRPS = int (F - 1{x >= y})^2 dx
    for y in (400.0, 1000.0, 2500.0):
        f = lognorm.cdf(xs, s, scale=med) - (xs >= y)
        assert unc.crps_time(y, med, sig) == pytest.approx(np.trapezoid(f * f, xs), rel=1e-3)
    # a sigma far above the forecast (a cut-off seconds away): finite, not 0 .. inf
    lo, hi = unc.time_interval(2.0, 200.0)
    assert 0.0 < lo < 2.0 < hi < 1000.0 and math.isfinite(unc.crps_time(700.0, 2.0, 200.0))
    assert unc.time_interval(0.0, 5.0) == (0.0, 0.0)


def test_charge_variance_takes_the_soc_capacity_correlation():
    def src(rho):
        return unc.Sources(sigma_qb_c=300.0, capacity_rel=0.04, dt_s=0.0,
                           soc_capacity_corr=rho)
    usable = 10000.0                              # capacity term 400 C
    assert src(0.0).charge_var_c2(usable) == pytest.approx(300.0 ** 2 + 400.0 ** 2)
    assert src(1.0).charge_var_c2(usable) == pytest.approx(700.0 ** 2)
    assert src(-1.0).charge_var_c2(usable) == pytest.approx(100.0 ** 2)
    assert unc.time_sigma_s(src(1.0), usable, usable, 10.0) == pytest.approx(70.0)


def test_bound_terms_sum_to_the_sigma_the_bounds_use():
    """bench/bound_terms decomposes sigma_T^2 term by term; the terms must be the sigma the
    processor publishes (time_sigma_s), or its shares say nothing about the bounds."""
    from types import SimpleNamespace
    from uav_prop_model.bench.bound_terms import TERMS, _time_terms
    src = unc.Sources(300.0, 0.05, 0.3, 0.04, 0.02, 11.0, 15.0, 5.0, 0.4, 0.2, -0.1)
    traj = SimpleNamespace(limit_current_a=17.0, limit_charge_c=12000.0)
    out = SimpleNamespace(sources=src, trajectory=traj, usable_c=14000.0)
    t = _time_terms(out)
    assert set(t) == set(TERMS)
    assert sum(t.values()) == pytest.approx(
        unc.time_sigma_s(src, 14000.0, 12000.0, 17.0) ** 2, rel=1e-12)
    assert t["load"] == pytest.approx((0.04 * 12000.0 / 17.0) ** 2)
    assert t["charge_capacity"] == pytest.approx(2 * 0.4 * 300.0 * 0.05 * 14000.0 / 17.0 ** 2)


def _flown(filter_cls, capacity_scale, resistance_scale):
    """A filter on the configured pack after 15 min at 15 A of a truth pack aged by
    (capacity_scale, resistance_scale): (params, config, circuit, truth, filter, truth state)."""
    from uav_prop_model.battery.circuit import BatteryCircuit
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.filters.fixed import EstimatorConfig
    params, cfg = BatteryParams.from_yaml(), EstimatorConfig.from_yaml()
    c = BatteryCircuit(params)
    truth = BatteryCircuit(params.aged(capacity_scale, resistance_scale))
    f = filter_cls(c, cfg, soc0=1.0)
    x = tuple(truth.initial_state(1.0))
    for _ in range(900):
        x = truth.step_scalar(*x, 15.0, 1.0)
        f.step(15.0, truth.terminal_voltage_v(x, 15.0), 1.0)
    return params, cfg, c, truth, f, x


def test_fixed_filter_bounds_are_its_consider_priors_and_their_correlation():
    """The fixed filter does not estimate capacity; its consider prior (10 %) both widened its
    SOC sigma (M_qc: the coulombs counted) and makes the charge left uncertain. A truth pack
    with 10 % more capacity: the charge-left error the filter actually makes is
    (M_qc + Q) x 0.1 -- the two ADD (one capacity error) -- and the bound's charge variance
    is built from exactly those terms (not a second 3 % constant in quadrature)."""
    from uav_prop_model.filters.fixed import BatteryEKF
    from uav_prop_model.forecast.battery_estimate import battery_estimate_of
    params, cfg, c, truth, f, x = _flown(BatteryEKF, 1.1, 1.0)
    bat = battery_estimate_of(f, c, capacity_rel_std=0.03)
    (m_qr, m_qc), _, _ = f.consider.M
    v_r, v_c = f.consider.v
    assert bat.capacity_rel_std == pytest.approx(cfg.consider_capacity_rel_std)
    assert bat.resistance_rel_std == pytest.approx(cfg.consider_resistance_rel_std)
    assert m_qc > 0.3 * 900 * 15.0 and bat.soc_capacity_corr > 0.3
    # the error it makes: charge above the reserve, truth minus estimate
    q_true = float(x[0] - truth.initial_state(0.2)[0])
    q_est = float(f.charges_c[0] - c.initial_state(0.2)[0])
    assert q_true - q_est == pytest.approx((m_qc + q_est) * 0.1, rel=0.15)
    # the bound's variance of it: sigma_q^2 + (Q sigma_c)^2 + 2 cov(e_q, e_c) Q, and the
    # resistance term coupled through M_qr
    sq = f.soc_sigma * params.c_max_c
    src = unc.Sources(sq, bat.capacity_rel_std, bat.resistance_rel_std, 0.0, 0.02, 11.0, 15.0,
                      0.0, bat.soc_capacity_corr, bat.soc_resistance_corr)
    g, drawn = 15.0 * 0.02 / 11.0, 5000.0
    expect = sq ** 2 + q_est ** 2 * v_c + 2.0 * m_qc * v_c * q_est \
        + (drawn * g) ** 2 * v_r - 2.0 * m_qr * v_r * drawn * g
    assert src.charge_var_c2(q_est, drawn) == pytest.approx(expect, rel=1e-9)
    assert math.sqrt(src.charge_var_c2(q_est)) > 0.9 * abs(q_true - q_est)


def test_adaptive_filter_bounds_keep_its_published_soc_sigma_and_covariance():
    """The adaptive filter's bounds are its covariance P over (u, k_c, k_r) -- and its
    PUBLISHED SOC sigma, which under a model mismatch also holds the SOC the voltage moved
    (``monitor.moved_soc``: progpy_raw, a pack of another chemistry). The forecast once took
    sqrt(P_00) alone and dropped that hold (bench docile/dynamic_progpy_raw under-covered).
    The hold is uncorrelated with k_c and k_r: the covariances stay P's."""
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    from uav_prop_model.forecast.battery_estimate import battery_estimate_of
    params, _, c, _, f, _ = _flown(AdaptiveBatteryEKF, 1.05, 1.2)
    f.monitor.moved_soc = 0.05                              # as a flagged mismatch holds it
    bat = battery_estimate_of(f, c)
    assert bat.soc_sigma == pytest.approx(f.soc_sigma, rel=1e-12)
    assert f.soc_sigma > 0.049
    P, kc = f.covariance, f.capacity_scale
    cmax = bat.circuit.params.c_max_c                       # the aged pack's: k_c C_max
    assert cmax == pytest.approx(kc * params.c_max_c, rel=2e-3)
    src = unc.Sources(bat.soc_sigma * cmax, bat.capacity_rel_std, dt_s=0.0,
                      soc_capacity_corr=bat.soc_capacity_corr)
    usable = 10000.0
    expect = (kc ** 2 * P[0, 0] + (0.05 * cmax) ** 2) + usable ** 2 * P[3, 3] / kc ** 2 \
        + 2.0 * usable * P[0, 3]
    # rel 1e-3: the aged circuit rounds k_c to 1e-3; the hold alone is ~45 % of the variance
    assert src.charge_var_c2(usable) == pytest.approx(expect, rel=1e-3)


def test_adaptive_resistance_sigma_holds_both_resistance_scales():
    """The bound's resistance term is the relative error of the aged pack's DC resistance,
    R_dc = k_r R_fast + k_s R_slow: k_r's and k_s's variances (and their covariance) weighted
    by the resistance each scales -- a k_s known only to its prior once counted for nothing.
    The capacity sigma is the filter's own sqrt(P_kc) / k_c, the one the node's present-power
    bounds use too."""
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    from uav_prop_model.forecast.battery_estimate import battery_estimate_of, capacity_rel_sigma_of
    _, _, c, _, f, _ = _flown(AdaptiveBatteryEKF, 1.05, 1.2)
    P = f.covariance
    aged = f.aged_circuit()
    r_dc, r_slow = aged.dc_resistance_ohm(f.soc), aged.params.r_s_ohm
    g = np.zeros(len(P))
    g[4] = (r_dc - r_slow) / r_dc / f.resistance_scale
    g[6] = r_slow / r_dc / f.slow_resistance_scale
    bat = battery_estimate_of(f, c)
    assert bat.resistance_rel_std == pytest.approx(math.sqrt(g @ P @ g), rel=1e-9)
    assert bat.capacity_rel_std == pytest.approx(math.sqrt(P[3, 3]) / f.capacity_scale)
    assert capacity_rel_sigma_of(f, 0.5) == bat.capacity_rel_std
    # k_s alone uncertain: the DC resistance is uncertain by its share of R_dc
    P2 = np.array(P)
    P2[4, :] = P2[:, 4] = 0.0
    P2[4, 4] = 1e-12
    f.set_state(f.state, P2)
    only_ks = battery_estimate_of(f, c).resistance_rel_std
    expect = r_slow / r_dc * math.sqrt(P2[6, 6]) / f.slow_resistance_scale
    assert only_ks == pytest.approx(expect, rel=1e-3) and only_ks > 0.01


def test_prior_draw_coverage_carries_its_spread_over_the_packs():
    """A pack is covered at nearly every forecast or at none (its error is one persistent
    offset), so the pooled prior-draw coverage is a proportion over the packs: its 95 %
    interval is Wilson's over n packs (scipy's binomtest as the independent reference), and
    12 packs all inside cannot tell a calibrated 90 % from an over-wide 99 %."""
    from scipy.stats import binomtest
    from uav_prop_model.bench.prior_draws import wilson_interval
    for k, n in ((12, 12), (72, 80), (29, 30), (0, 5)):
        ref = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(k / n, n) == pytest.approx((ref.low, ref.high), abs=1e-9)
    lo, hi = wilson_interval(0.998, 12)      # the earlier "99.8 % over 12 draws"
    assert lo < 0.9 < hi
    assert all(math.isnan(v) for v in wilson_interval(0.9, 0))


# ---- an open loiter ----------------------------------------------------------------------------
def test_open_loiter_flies_until_the_reserve(pt):
    c = pt.battery
    x = tuple(c.initial_state(0.9))
    pm = PowerModel(pt)
    plan = Plan("loiter", (Leg(duration_s=600.0, airspeed_mps=14.0),
                           Leg(kind=KIND_LOITER, airspeed_mps=14.0),      # no length/duration
                           Leg(duration_s=300.0, airspeed_mps=20.0)))     # never reached
    legs = resolve(plan, 0, 0.0, 100.0)
    assert len(legs) == 2 and math.isinf(legs[1].duration_s)
    r = integrate_plan(legs, c, x, pm, 0.2)
    long_leg = integrate_plan(resolve(Plan("long", (Leg(duration_s=600.0, airspeed_mps=14.0),
                                                    Leg(duration_s=1e6, airspeed_mps=14.0))),
                                      0, 0.0, 100.0), c, x, pm, 0.2)
    assert r.time_to_reserve_s == pytest.approx(long_leg.time_to_reserve_s, rel=1e-9)
    assert r.time_to_reserve_s > 1800.0
    assert r.landing_soc == pytest.approx(0.2) and r.reserve_reached
    assert math.isinf(r.plan_remaining_s)
    # an explicit infinite duration means the same
    inf_leg = Plan("inf", (plan.legs[0], Leg(kind=KIND_LOITER, airspeed_mps=14.0,
                                             duration_s=math.inf)))
    assert integrate_plan(resolve(inf_leg, 0, 0.0, 100.0), c, x, pm, 0.2).time_to_reserve_s \
        == pytest.approx(r.time_to_reserve_s, rel=1e-9)
    # one flight condition until the reserve: long steps (the node's forecast_held_dt_s)
    coarse = integrate_plan(legs, c, x, pm, 0.2, held_dt_s=30.0)
    assert coarse.time_to_reserve_s == pytest.approx(r.time_to_reserve_s, abs=1.0)
    assert coarse.landing_soc == pytest.approx(0.2) and coarse.reserve_reached
    assert len(coarse.t_s) < 0.4 * len(r.t_s)


# ---- range from the forecast ------------------------------------------------------------------
def test_mean_ground_speed_over_tracks():
    assert mean_ground_speed_mps(15.0, 0.0, 0.0) == pytest.approx(15.0)
    g = mean_ground_speed_mps(15.0, 5.0, 0.0)
    brute = np.mean([ground_speed_mps(15.0, a, 5.0, 0.0)
                     for a in np.linspace(0.0, 2 * math.pi, 3600, endpoint=False)])
    assert g == pytest.approx(brute, rel=1e-4) and g < 15.0
    assert math.isnan(mean_ground_speed_mps(10.0, 12.0, 0.0))   # some track cannot be held


def test_range_is_the_forecast_distance_not_the_present_ground_speed(pt):
    c = pt.battery
    bat = BatteryEstimate(c, tuple(c.initial_state(0.8)), 0.8, 0.005)
    wind = (0.0, 6.0)                                 # towards the east
    fp = ForecastProcessor(pt)
    fp.set_flight(14.0, 300.0)
    fp.set_navigation(0.0, 0.0, 0.0, 300.0, *wind)
    _feed(fp.load, 0.0, 300.0, 80.0)
    # no plan: the learnt load's time at the mean ground speed over all tracks in the wind
    o = fp.forecast(300.0, bat, 0.2, 80.0)
    assert o.forecast == "learnt_load"
    assert o.range_m == pytest.approx(o.time_to_reserve_s * mean_ground_speed_mps(14.0, *wind),
                                      rel=0.02)
    assert o.range_lower_m < o.range_m < o.range_upper_m
    # a plan: 5 km east with the wind (20 m/s), 5 km back against it (8 m/s), then held
    fp.set_plan(Plan("p", (Leg(airspeed_mps=14.0, length_m=5000.0, north_m=0.0, east_m=5000.0),
                           Leg(airspeed_mps=14.0, length_m=5000.0, north_m=0.0, east_m=0.0))),
                0, 0.0, 300.0)
    o = fp.forecast(300.0, bat, 0.2, 80.0)
    assert o.forecast == "plan" and o.plan_remaining_s == pytest.approx(250.0 + 625.0)
    held = (o.time_to_reserve_s - o.plan_remaining_s) * mean_ground_speed_mps(14.0, *wind)
    assert o.range_m == pytest.approx(10000.0 + held, rel=0.01)


# ---- what a forecast without the plan can know (bench/no_plan_limit.py) -------------------------
def test_minimax_bound_of_two_futures():
    from uav_prop_model.bench.no_plan_limit import minimax_relative_error

    t1, t2 = 1000.0, 1500.0
    b = minimax_relative_error(t1, t2)
    assert b == pytest.approx(0.2)
    x = 2.0 * t1 * t2 / (t1 + t2)                    # the forecast that attains it
    assert max(abs(x - t1) / t1, abs(x - t2) / t2) == pytest.approx(b)
    for y in np.linspace(500.0, 2500.0, 201):        # no forecast does better on both
        assert max(abs(y - t1) / t1, abs(y - t2) / t2) >= b - 1e-12
    assert math.isnan(minimax_relative_error(0.0, 10.0))


def test_counterfactual_cruise_replaces_only_the_dash():
    from uav_prop_model.bench.no_plan_limit import cruise_instead_of_dash

    t = np.arange(0.0, 1000.0, 0.1)
    v = np.where(t >= 800.0, 22.0, 14.0)
    prof = {"t_s": t, "power_w": np.where(t >= 800.0, 170.0, 73.0), "airspeed_mps": v,
            "current_a": np.zeros_like(t), "altitude_m": np.zeros_like(t)}
    cf, k = cruise_instead_of_dash(prof)
    assert t[k] == pytest.approx(800.0)
    assert np.all(cf["power_w"] == 73.0) and np.all(cf["airspeed_mps"] == 14.0)
    assert np.all(prof["power_w"][k:] == 170.0)         # the original is left alone
    with pytest.raises(ValueError):
        cruise_instead_of_dash({**prof, "airspeed_mps": np.full_like(t, 14.0)})


def test_the_oracle_tells_a_no_plan_miss_of_the_load_from_the_battery():
    """On the sprints mission the battery state discharged at the truth's mean power ahead
    (an oracle, bench/plan_aware.py) gives the time to reserve within a few percent, so the
    learnt forecast's 17 % is its load's (four sprints, none after the last: the past is not
    the future). An oracle at the forecast's own load would give the learnt error."""
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.bench.plan_aware import LEARNT_EST, run_forecasts
    from uav_prop_model.bench.scenarios import mission_profile, plan_scenarios
    from uav_prop_model.bench.settings import load_bench_config
    from uav_prop_model.filters import EstimatorConfig
    from uav_prop_model.propulsion.powertrain import Powertrain

    scn = next(s for s in plan_scenarios() if s.name == "sprints_nominal")
    bs, adaptive, _ = load_bench_config()
    r = run_forecasts(scn, BatteryParams.from_yaml(), mission_profile(scn.mission), bs,
                      EstimatorConfig.from_yaml(), adaptive, Powertrain.from_config(),
                      with_pnr=False)[LEARNT_EST]
    assert r["oracle_err_median"] < 0.03, r
    assert r["endurance_err_median"] > 0.10 and r["load_err_median"] > 0.10, r


def test_phase_summary_splits_the_forecasts_at_the_change():
    from uav_prop_model.bench.no_plan_limit import phase_summary

    rows = []
    for t in range(0, 100, 10):          # before: 50 % long, inside the bounds half the time
        rows.append({"t_s": float(t), "true_s": 100.0, "pred_s": 150.0,
                     "lower_s": 90.0 if t < 50 else 120.0, "upper_s": 200.0,
                     "power_w": 70.0, "true_power_w": 105.0, "load_rel_sigma": 0.3})
    for t in (100.0, 110.0, 120.0):      # after: 10 % short, covered
        rows.append({"t_s": t, "true_s": 50.0, "pred_s": 45.0, "lower_s": 40.0,
                     "upper_s": 60.0, "power_w": 160.0, "true_power_w": 150.0,
                     "load_rel_sigma": 0.1})
    ph = phase_summary(rows, 100.0)
    b, a = ph["before"], ph["after"]
    assert b["n"] == 10 and a["n"] == 3
    assert b["err_abs_median"] == pytest.approx(0.5)
    assert b["err_signed_median"] == pytest.approx(0.5)
    assert b["coverage"] == pytest.approx(0.5)
    assert (b["power_w"], b["true_power_w"], b["load_rel_sigma"]) == (70.0, 105.0, 0.3)
    assert a["err_signed_median"] == pytest.approx(-0.1)
    assert a["err_abs_median"] == pytest.approx(0.1) and a["coverage"] == 1.0
    empty = phase_summary(rows, 1e9)["after"]
    assert empty["n"] == 0 and math.isnan(empty["coverage"])


def test_a_capacity_prior_the_data_conflict_with_widens_the_capacity_sigma():
    """Issue 24 item 4: a pack aged 15 % (3 prior sigmas of k_c) that the adaptive filter is
    still learning. Its posterior k_c is pulled toward the prior, and its sigma says it is
    closer than it is (bench dynamic_aged_pack at 23 min: k_c 0.913 +/- 0.037, truth 0.85).
    Letting the prior go where the data conflict with it gives the data's own spread; data
    that agree with the prior keep the filter's sigma; no data yet, the prior's."""
    from uav_prop_model.forecast.battery_estimate import (capacity_prior_conflict,
                                                          capacity_prior_conflict_var)
    s0 = 0.05
    v = capacity_prior_conflict_var(0.913, 0.037 ** 2, s0)
    info_d = 1 / 0.037 ** 2 - 1 / s0 ** 2          # what the data alone say
    m_d = (0.913 / 0.037 ** 2 - 1 / s0 ** 2) / info_d
    assert m_d == pytest.approx(0.808, abs=2e-3)
    assert math.sqrt(v) > abs(0.913 - 0.85) / 1.645 > 0.037   # covers the truth at 90 %
    assert math.sqrt(v) <= math.sqrt(1 / info_d)               # never wider than the data's
    assert capacity_prior_conflict_var(0.99, 0.037 ** 2, s0) == pytest.approx(0.037 ** 2)
    assert capacity_prior_conflict_var(0.9, s0 ** 2, s0) == s0 ** 2
    # the mean moves with it: between the filter's and the data's, nearer the truth 0.85
    m, _ = capacity_prior_conflict(0.913, 0.037 ** 2, s0)
    assert m_d < m < 0.913 and abs(m - 0.85) < abs(0.913 - 0.85) / 2
    assert capacity_prior_conflict(0.99, 0.037 ** 2, s0) == (0.99, 0.037 ** 2)


def _aged_pack_in_conflict(filter_cls):
    """(circuit, filter): a nameplate trusted to 5 % (the default prior is 0.15 since issue 27:
    0.913 +/- 0.037 is then no conflict), and the filter where the bench's aged pack had it at
    23 min with that prior: k_c 0.913 +/- 0.037."""
    from dataclasses import replace
    _, _, c, _, f, _ = _flown(filter_cls, 0.85, 1.5)
    f.adaptive = replace(f.adaptive, initial_capacity_scale_sigma=0.05)
    x, P = np.array(f.state, float).ravel(), np.array(f.covariance)
    k = 0.037 / math.sqrt(P[3, 3])
    P[3, :] *= k
    P[:, 3] *= k
    x[3] = 0.913
    f.set_state(tuple(x), P)
    return c, f


def test_an_aged_pack_the_filter_is_learning_widens_the_bounds_along_k_c():
    """The widened k_c variance goes along k_c's own direction of P: the SOC correlated with it
    (the coulombs counted into too large a pack) widens too, and the bounds' capacity sigma is
    the one the node's present-power bounds use."""
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    from uav_prop_model.forecast.battery_estimate import (battery_estimate_of,
                                                          capacity_prior_conflict,
                                                          capacity_prior_conflict_var,
                                                          capacity_rel_sigma_of)
    c, f = _aged_pack_in_conflict(AdaptiveBatteryEKF)
    kc, P = f.capacity_scale, f.covariance
    m, v = capacity_prior_conflict(kc, P[3, 3], f.adaptive.initial_capacity_scale_sigma)
    assert v == capacity_prior_conflict_var(kc, P[3, 3],
                                            f.adaptive.initial_capacity_scale_sigma)
    assert v > 1.2 * P[3, 3]                         # the prior is in conflict here
    assert m < kc - 0.05                             # the estimate moves toward the data
    bat = battery_estimate_of(f, c)
    assert bat.capacity_rel_std == pytest.approx(math.sqrt(v) / m, rel=1e-9)
    assert capacity_rel_sigma_of(f) == bat.capacity_rel_std
    # the forecast's pack: the moved capacity, the charge moved with it along P
    assert bat.circuit.params.c_max_c == pytest.approx(m * c.params.c_max_c, rel=2e-3)
    beta = P[0, 3] / P[3, 3]
    assert bat.soc == pytest.approx(f.soc + beta * (m - kc) / c.params.c_max_c, abs=1e-9)
    assert bat.circuit.soc(bat.state) == pytest.approx(bat.soc, abs=1e-9)
    p00 = P[0, 0] + beta ** 2 * (v - P[3, 3])
    assert bat.soc_sigma >= math.sqrt(p00) / c.params.c_max_c * (1 - 1e-9)
    assert abs(0.85 - m) < 1.645 * math.sqrt(v)


def test_the_measured_load_sigma_grows_with_the_forecast_horizon():
    """Issue 24 item 3: a learnt load's sigma is measured against what followed, at each
    horizon it can already be checked at; a forecast reaching further than the longest one
    measured has more of its future unseen, so the measured RMS grows as sqrt(T / h) (a mean
    power drifting like a random walk), never shrinks below it."""
    from uav_prop_model.forecast.load_forecast import RealisedError
    r = RealisedError(horizons_s=(300.0, 600.0), every_s=30.0)
    for k in range(0, 60):                   # forecasts expect 100 W; 110 W follow
        t = 30.0 * k
        r.update(t, 110.0 * t)
        r.offer(t, 110.0 * t, lambda h: 100.0 * h)
    assert r.sigma() == pytest.approx(0.10, rel=1e-6)        # the longest horizon's RMS
    # the largest grown RMS: the 300 s one grown to T (a bias alike at all horizons is
    # overstated by it; a long horizon's few overlapping samples are not trusted to narrow it)
    assert r.sigma(600.0) == pytest.approx(0.10 * math.sqrt(2.0), rel=1e-6)
    assert r.sigma(100.0) == pytest.approx(0.10, rel=1e-6)   # shorter: not below it
    assert r.sigma(2400.0) == pytest.approx(0.10 * math.sqrt(8.0), rel=1e-6)
    assert RealisedError().sigma(2400.0) != RealisedError().sigma(2400.0)   # NaN: unmeasured


def test_a_phase_a_long_horizon_averaged_out_still_widens_the_sigma():
    """Issue 24 (h24b): climbs and descents alternating every 300 s: each 300 s forecast is
    +/-40 % off, a 1200 s one averages them out (~0). The long horizon's few overlapping
    samples have not seen what a 1200 s future can be; the 300 s RMS grown to T still shows
    it, and the sigma is the largest of the grown RMSs (on main: the 1200 s RMS alone)."""
    from uav_prop_model.forecast.load_forecast import RealisedError
    r = RealisedError(horizons_s=(300.0, 1200.0), every_s=300.0, keep=100)
    e, t = 0.0, 0.0
    for k in range(40):                      # 300 s blocks at 140 W and 60 W; forecast 100 W
        for _ in range(300):
            t += 1.0
            e += 140.0 if k % 2 == 0 else 60.0
            r.update(t, e)
        r.offer(t, e, lambda h: 100.0 * h)
    rms300 = math.sqrt(np.mean(np.square(r._errors[300.0])))
    assert rms300 == pytest.approx(0.40, rel=1e-6)
    assert max(abs(v) for v in r._errors[1200.0]) < 1e-9      # averaged out
    assert r.sigma(1200.0) == pytest.approx(0.40 * 2.0, rel=1e-6)
    assert r.sigma(300.0) == pytest.approx(0.40, rel=1e-6)


def test_the_measured_load_sigma_widens_the_spread_prior_never_narrows_it(pt):
    """The learnt load's sigma once measured against what followed is at least the spread of
    the drawn power's blocks the flight has shown (the prior): a few overlapping samples
    that happen to agree with the forecast do not narrow the bounds below the spread (on
    main: the measured 1 % replaced a 40 % spread)."""
    from uav_prop_model.battery.circuit import BatteryCircuit
    from uav_prop_model.battery.chemistry import BatteryParams
    from uav_prop_model.forecast.load_forecast import RealisedError
    fp = ForecastProcessor(pt)
    for k in range(20):                      # 60 s blocks alternating 60 W / 140 W, level
        _feed(fp.load, 60.0 * k, 60.0 * (k + 1), 140.0 if k % 2 else 60.0)
    prior = fp.load.relative_sigma(fp.s.no_plan_forecast)
    assert prior > 0.3
    r = fp.realised["learnt_load"] = RealisedError(horizons_s=(300.0,), every_s=30.0)
    for k in range(10):                      # what followed agreed within 1 %
        r._errors[300.0].append(0.01 * (-1) ** k)
    c = BatteryCircuit(BatteryParams.from_yaml())
    bat = BatteryEstimate(c, tuple(c.initial_state(0.8)), 0.8, 0.01)
    o = fp.forecast(1200.0, bat, 0.2, 100.0)
    assert o.forecast == "learnt_load"
    assert o.load_rel_sigma == pytest.approx(prior, rel=1e-9)
    for k in range(10):                      # what followed was 2 x prior off: it widens
        r._errors[300.0].append(2.0 * prior * (-1) ** k)
    o = fp.forecast(1201.0, bat, 0.2, 100.0)
    assert o.load_rel_sigma > 1.9 * prior


def test_present_power_endurance_is_that_of_the_pack_the_forecasts_see():
    """Issue 24 (h24b) item 1: an aged pack the adaptive filter is still learning, the
    capacity prior in conflict with the data: the node's present-power endurance is computed
    from the same battery estimate (moved capacity and charge) as the learnt-load forecast,
    so at the same power the two agree -- no jump when the forecast takes over -- and differ
    from the filter's own (unmoved) capacity."""
    from uav_prop_model.battery.endurance import endurance_quasi_steady
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    from uav_prop_model.forecast.battery_estimate import battery_estimate_of
    from uav_prop_model.forecast.constant_power import (constant_power_result,
                                                        present_power_endurance)
    c, f = _aged_pack_in_conflict(AdaptiveBatteryEKF)
    bat = battery_estimate_of(f, c)
    own_c, own_x, _ = f.endurance_model()
    own = endurance_quasi_steady(own_c, [own_x], 160.0, 0.2)[0].endurance_s
    res, lo, hi = present_power_endurance(bat, 160.0, 150.0, 170.0, 0.2, 2.0)
    fc = constant_power_result(bat.circuit, bat.state, 160.0, 0.2, 7200.0)
    assert res.endurance_s == pytest.approx(fc.time_to_reserve_s, rel=1e-9)
    assert res.endurance_s < 0.97 * own            # the moved capacity, not the filter's own
    assert lo < res.endurance_s * (1.0 - 2.0 * bat.capacity_rel_std) < res.endurance_s < hi


def test_weak_data_that_place_the_capacity_outside_any_pack_do_not_move_it():
    """Issue 24 (h24b) item 1: 3 min into a real M100 flight the adaptive filter had k_c
    1.008 +/- 0.0498 against its prior 1 +/- 0.05 -- almost no capacity information, so the
    data's own estimate m_d = (k_c - 1) / (1 - P33 / s0^2) is ~1.97 +/- 0.56, a capacity no
    pack has (the filter clips k_c to [0.5, 1.5]). Judged with m_d inside the filter's clip
    range the conflict is none: the forecast keeps the filter's capacity (on main it swung
    to ~1.2 and back, the endurance slope of flight_051 -0.77 -> -2.46). The aged pack the
    filter has learnt (m_d 0.81 +/- 0.055, inside the range) still moves."""
    from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
    from uav_prop_model.forecast.battery_estimate import (battery_estimate_of,
                                                          capacity_prior_conflict)
    from dataclasses import replace
    _, _, c, _, f, _ = _flown(AdaptiveBatteryEKF, 1.0, 1.0)
    f.adaptive = replace(f.adaptive, initial_capacity_scale_sigma=0.05)   # the prior then
    s0 = f.adaptive.initial_capacity_scale_sigma
    x, P = np.array(f.state, float).ravel(), np.array(f.covariance)
    k = s0 * 0.996 / math.sqrt(P[3, 3])
    P[3, :] *= k
    P[:, 3] *= k
    x[3] = 1.0078
    f.set_state(tuple(x), P)
    m_free, _ = capacity_prior_conflict(1.0078, P[3, 3], s0)     # no clip: it would move
    assert m_free > 1.03
    bat = battery_estimate_of(f, c)
    assert bat.circuit.params.c_max_c == pytest.approx(f.capacity_scale * c.params.c_max_c,
                                                       rel=2e-3)
    assert bat.capacity_rel_std == pytest.approx(math.sqrt(P[3, 3]) / f.capacity_scale,
                                                 rel=1e-9)
    m, _ = capacity_prior_conflict(0.913, 0.037 ** 2, s0, 1.0, (0.5, 1.5))
    assert m < 0.913 - 0.02
