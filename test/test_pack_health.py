"""Pack health: a flight's learnt pack with its prior divided out, the trend across flights,
the replace rule, and a simulated fleet of known ageing through the real pipeline."""
import json
import math

import numpy as np
import pytest

from uav_prop_model.estimation.pack_health import (MIN_INFORMATION, FlightPackEstimate,
                                                    flight_likelihood, pack_health, trend)


def _posterior(prior_m, prior_s, lik_m, lik_s):
    info = 1 / prior_s ** 2 + 1 / lik_s ** 2
    return (prior_m / prior_s ** 2 + lik_m / lik_s ** 2) / info, 1 / math.sqrt(info)


def test_dividing_the_prior_out_gives_back_what_the_data_said():
    post = _posterior(4.5, 0.225, 3.8, 0.30)
    m, s = flight_likelihood(*post, 4.5, 0.225)
    assert m == pytest.approx(3.8, abs=1e-9) and s == pytest.approx(0.30, rel=1e-9)
    # a flight that added (almost) nothing: no likelihood rather than a huge-sigma guess
    post = _posterior(4.5, 0.225, 3.0, 0.225 / math.sqrt(MIN_INFORMATION / 2))
    assert flight_likelihood(*post, 4.5, 0.225) is None
    assert flight_likelihood(math.nan, 0.1, 4.5, 0.225) is None


def test_averaging_posteriors_would_pull_to_the_nameplate_the_likelihoods_do_not():
    rng = np.random.default_rng(3)
    true, lik_s = 3.6, 0.6                        # weak flights: each says 3.6 +/- 0.6
    posts = [_posterior(4.5, 0.225, true + rng.normal(0, lik_s), lik_s) for _ in range(30)]
    naive = np.mean([p[0] for p in posts])
    liks = [flight_likelihood(m, s, 4.5, 0.225) for m, s in posts]
    tr = trend(range(30), [m for m, _ in liks], [s for _, s in liks])
    assert naive > 4.2                            # the prior counted 30 times
    assert abs(tr.now - true) < 2.5 * tr.now_sigma   # slope free: 'now' is the line's end


def test_trend_recovers_a_line_and_its_sigma_grows_with_the_scatter():
    x = np.arange(20.0)
    y = 4.4 - 0.01 * x
    tr = trend(x, y, np.full(20, 0.02))
    assert tr.slope_per_flight == pytest.approx(-0.01) and tr.now == pytest.approx(4.21)
    assert tr.direction == "falling" and tr.chi2_dof == pytest.approx(0.0, abs=1e-12)
    rng = np.random.default_rng(0)
    noisy = y + rng.normal(0, 0.1, 20)            # scatter 5x the stated sigma
    tn = trend(x, noisy, np.full(20, 0.02))
    assert tn.chi2_dof > 10 and tn.now_sigma > 3 * tr.now_sigma
    assert abs(tn.now - 4.21) < 3 * tn.now_sigma
    assert trend([], [], []).n == 0 and math.isnan(trend([1.0], [2.0], [0.1]).slope_per_flight)


def _flight(pid, n, cap, cap_s, r=1.0, r_s=0.05):
    # a posterior from a prior (4.5 +/- 0.225, k_r 1 +/- 1) and this flight's data
    pm, ps = _posterior(4.5, 0.225, cap, cap_s)
    rm, rs = _posterior(1.0, 1.0, r, r_s)
    return FlightPackEstimate(pid, f"f{n}", 1e9 + n, 4.5, pm, ps, 4.5, 0.225, rm, rs, 1.0, 1.0)


def test_the_replace_rule():
    ok = pack_health([_flight("A", n, 4.3, 0.05) for n in range(10)])
    assert not ok.replace_soon and ok.capacity.direction == "steady"
    low = pack_health([_flight("B", n, 3.4, 0.05) for n in range(10)])
    assert low.replace_soon and "below" in low.reasons[0]
    fading = pack_health([_flight("C", n, 4.0 - 0.04 * n, 0.02) for n in range(10)])
    assert fading.capacity.direction == "falling" and fading.replace_soon
    assert "fading" in fading.reasons[0]
    hot = pack_health([_flight("D", n, 4.4, 0.05, r=2.6, r_s=0.1) for n in range(10)])
    assert hot.replace_soon and "resistance" in hot.reasons[0]
    # flights are ordered by their start, whatever order they come in
    shuffled = pack_health([_flight("C", n, 4.0 - 0.04 * n, 0.02) for n in (5, 1, 9, 0, 3,
                                                                             2, 4, 8, 7, 6)])
    assert shuffled.capacity.slope_per_flight == pytest.approx(-0.04, rel=1e-6)


def test_a_high_resistance_pack_says_its_capacity_is_biased_low():
    """By the prior division the capacity of a pack at 2-3x resistance is biased low
    (docs/fleet.md); the pack's health says so beside the figure. A healthy pack's does not,
    nor one whose flights have their rests (rest to rest: no prior), which are used."""
    from dataclasses import replace
    hot = pack_health([_flight("D", n, 4.4, 0.05, r=2.6, r_s=0.1) for n in range(10)])
    assert hot.caveats and "10 of 10 flights" in hot.caveats[0] and \
        "biased low" in hot.caveats[0]
    ok = pack_health([_flight("A", n, 4.3, 0.05, r=1.2) for n in range(10)])
    assert ok.caveats == []
    rested = [replace(_flight("E", n, 4.4, 0.05, r=2.6, r_s=0.1), capacity_rest_ah=3.1,
                      capacity_rest_sigma_ah=0.1) for n in range(10)]
    h = pack_health(rested)
    assert h.caveats == [] and h.capacity.now == pytest.approx(3.1)
    # seen charged above the chemistry's full once: its OCV curve is not this pack's
    above = rested[:3] + [replace(rested[3], voltage_offset_v=0.4)] + rested[4:]
    h = pack_health(above)
    assert any("not this pack's" in c for c in h.caveats)
    assert h.capacity.now != pytest.approx(3.1)      # the rests are not used


def test_fading_at_the_limit_is_replace_soon():
    """A pack fading by more than 2 sigma whose capacity now is at the 80 % limit, though
    not below it by 2 sigma, is to be replaced soon (it fell between the rule's two
    clauses: 'below by 2 sigma' and 'reaches it within 10 flights' from above)."""
    h = pack_health([_flight("F", n, 3.80 - 0.025 * n, 0.05) for n in range(10)])
    assert h.capacity.direction == "falling"
    assert abs(h.capacity.now - 3.6) < 2 * h.capacity.now_sigma
    assert h.replace_soon and "now" in h.reasons[0]


def test_a_simulated_fleet_of_known_ageing(tmp_path):
    """Two packs flown through the real pipeline (bags -> fleet in process -> packs table):
    each pack's final capacity within 2 sigma of the truth and its trend's sign right (six
    flights landing at 25 % say too little of the capacity for the fade to be significant:
    its sigma says so), the resistance growth found (rising beyond 2 sigma), the flights keyed
    by the battery's serial number although the packs swap aircraft."""
    import duckdb
    from uav_prop_model.bench.fleet_sim import SimPack, pack_params, simulate_fleet
    from uav_prop_model.fleet.flight import FleetOptions
    from uav_prop_model.fleet.runner import run_fleet
    packs = (SimPack("T-1", 1.00, -0.030, 1.0, 0.10), SimPack("T-2", 0.90, -0.020, 1.6, 0.10))
    truth = simulate_fleet(tmp_path / "sim", flights_per_pack=6, packs=packs, seed=5)
    assert {f["aircraft"] for f in truth["flights"] if f["pack_id"] == "T-1"} == \
        {"quad-1", "quad-2"}
    res = run_fleet([str(tmp_path / "sim" / "logs")], tmp_path / "out",
                    FleetOptions(params=pack_params()), workers=0, quiet=True,
                    log=lambda *a: None)
    assert res.failed == 0 and len(res.rows) == 12
    rows = duckdb.sql(f"select * from '{res.files['packs']}' order by pack_id").df()
    assert list(rows.pack_id) == ["T-1", "T-2"]
    for _, r in rows.iterrows():
        t = truth["packs"][r.pack_id]
        assert abs(r.capacity_now_ah - t["final_capacity_ah"]) <= 2 * r.capacity_now_sigma_ah, r
        assert r.capacity_trend_ah_per_flight < 0 and r.capacity_direction != "rising", r
        assert r.resistance_direction == "rising", r
        assert r.caveats == "", r     # every flight has its rests: rest to rest
    page = (tmp_path / "out" / "fleet_report.html").read_text()
    assert page.count("data:image/png;base64") == 2 and "T-2" in page


def _fly(proc, circuit, t0, seconds, amps, serial="SN-42", x=None):
    from uav_prop_model.estimation import BatterySample
    rng = np.random.default_rng(int(t0) % 1000)
    x = circuit.initial_state(1.0) if x is None else x
    for k in range(int(seconds / 0.1)):
        t = t0 + 0.1 * k
        i = 0.2 if k < 200 or k > int(seconds / 0.1) - 300 else amps + 3 * math.sin(k / 70)
        v = circuit.terminal_voltage_v(x, i) + rng.normal(0, 0.01)
        proc.on_battery(BatterySample.discharging(t, v, i, serial_number=serial), t)
        x = circuit.step(x, i, 0.1)
    return x


def test_the_state_file_carries_the_packs_history_from_flight_to_flight(tmp_path):
    """Each flight's learnt pack is kept per serial number in the state file; a restart that
    resumes the snapshot goes on with the same flight, a new flight adds a record."""
    from uav_prop_model.battery.circuit import BatteryCircuit
    from uav_prop_model.estimation import EstimatorProcessor
    from uav_prop_model.estimation.state_file import saved_section
    state = tmp_path / "state.json"
    clock = [1000.0]
    params = {"pack_cells_series": 6, "pack_capacity_ah": 4.5, "state_file": str(state)}
    proc = EstimatorProcessor(params, wall_clock=lambda: clock[0])
    truth = BatteryCircuit(proc.filter.params.aged(0.9, 1.3))
    x = _fly(proc, truth, 1e6, 300.0, 18.0)
    sec = saved_section(state, "pack_history")
    assert list(sec["packs"]) == ["SN-42"] and len(sec["packs"]["SN-42"]) == 1
    first = sec["packs"]["SN-42"][0]
    assert first["nameplate_ah"] == pytest.approx(4.5) and first["capacity_sigma_ah"] > 0
    # a restart within the snapshot's age resumes: the same flight, still one record
    proc = EstimatorProcessor(params, wall_clock=lambda: clock[0])
    assert proc.resumed
    _fly(proc, truth, 1e6 + 300.0, 60.0, 18.0, x=x)
    assert len(saved_section(state, "pack_history")["packs"]["SN-42"]) == 1
    # the next day: the snapshot is too old, the filter starts from the voltage: a new flight
    clock[0] += 86400.0
    proc = EstimatorProcessor(params, wall_clock=lambda: clock[0])
    assert not proc.resumed
    _fly(proc, truth, 2e6, 300.0, 18.0)
    flights = saved_section(state, "pack_history")["packs"]["SN-42"]
    assert len(flights) == 2 and flights[0]["flight"] != flights[1]["flight"]
    assert flights[0] == first or flights[0]["start_stamp_s"] == first["start_stamp_s"]
    assert proc.history.health("SN-42").flights[-1].flight == flights[1]["flight"]
