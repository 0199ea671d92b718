"""A flight's capacity from its rests (estimation/rest_capacity.py): what pack health counts
per flight. Truth: the estimator's circuit aged (k_c, k_r, slow pair 0.8 k_r), as
bench/fleet_sim flies it -- a sanity check of the arithmetic, not evidence about real packs."""
import json
import math

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.bench import fleet_sim as fs
from uav_prop_model.estimation import EstimatorProcessor
from uav_prop_model.estimation.pack_health import learnt_from
from uav_prop_model.estimation.samples import BatterySample

PACK = {"pack_cells_series": 6, "pack_capacity_ah": 4.5}


def _fly(kc, kr, seed, rest_before_s=20.0, rest_after_s=90.0, air_s=600.0, soc0=0.95,
         params=None, restart_at_s=None):
    """One fleet_sim-like flight (17 A hover with variations) into a fresh processor;
    ``restart_at_s``: the node restarted then (a new processor on ``params``, which name its
    state file, resumed from it: 2 s down)."""
    clock = [1000.0]
    params = dict(PACK) if params is None else params
    proc = EstimatorProcessor(params, wall_clock=lambda: clock[0])
    c = BatteryCircuit(proc.filter.params.aged(kc, kr, 0.8 * kr))
    rng = np.random.default_rng(seed)
    x = c.initial_state(soc0)
    air_s = min(air_s, (soc0 - 0.25) * kc * 4.5 * 3600.0 / 17.0)
    for k in range(int((rest_before_s + air_s + rest_after_s) / fs.DT_S)):
        t = k * fs.DT_S
        if restart_at_s is not None and t >= restart_at_s:
            clock[0] += 2.0
            proc, restart_at_s = EstimatorProcessor(params, wall_clock=lambda: clock[0]), None
            assert proc.resumed
        clock[0] += fs.DT_S
        flying = rest_before_s <= t < rest_before_s + air_s
        i = fs._current(t - rest_before_s, 17.0, rng) if flying else 0.2
        v = c.terminal_voltage_v(x, i) + rng.normal(0.0, 0.01)
        proc.on_battery(BatterySample(fs.T0_S + t, float(v), -float(i + rng.normal(0, 0.1))),
                        fs.T0_S + t)
        x = c.step(x, i, fs.DT_S)
    return proc, learnt_from(proc.filter, "P", "f", fs.T0_S)


@pytest.mark.parametrize("kc, kr", [(0.70, 2.9), (0.95, 1.5), (1.0, 1.0)])
def test_the_capacity_between_the_rests_is_the_pack_s(kc, kr):
    """The aged, high-resistance pack is the case the prior division got wrong: its flight
    said nothing (None) or 0.5-1 sigma low on every flight (docs/fleet.md)."""
    _, est = _fly(kc, kr, seed=3)
    lik = est.capacity_likelihood()
    assert lik is not None
    mean, sigma = lik
    assert (mean, sigma) == (est.capacity_rest_ah, est.capacity_rest_sigma_ah)
    assert abs(mean - kc * 4.5) <= 2.0 * sigma, (mean, sigma)
    assert sigma <= 0.2 * kc * 4.5       # it says something of the capacity


def test_no_rest_before_the_load_no_estimate():
    """A log that starts airborne has no rest before the load: the flight falls back to the
    posterior with the prior divided out."""
    _, est = _fly(0.9, 1.2, seed=4, rest_before_s=0.0)
    assert math.isnan(est.capacity_rest_ah)


def test_too_little_drawn_no_estimate():
    _, est = _fly(0.9, 1.2, seed=5, air_s=40.0)
    assert math.isnan(est.capacity_rest_ah)


def test_a_restart_in_flight_keeps_the_rest_before_take_off(tmp_path):
    """The state file carries the rests: a node restarted mid-flight (resumed from its state
    file) still has the rest before take-off, so the flight's capacity is from its rests, as
    the same flight without the restart, not the prior division (issue 25: on board)."""
    params = dict(PACK, state_file=str(tmp_path / "state.json"), state_save_period_s=1.0)
    _, est = _fly(0.8, 1.8, seed=6, air_s=500.0, params=params, restart_at_s=270.0)
    assert math.isfinite(est.capacity_rest_ah), "the rest before take-off was lost"
    assert abs(est.capacity_rest_ah - 0.8 * 4.5) <= 2.0 * est.capacity_rest_sigma_ah


def test_the_rests_round_trip_and_a_bad_section_leaves_none():
    proc, est = _fly(0.9, 1.2, seed=7)
    rests = proc.filter.rests
    state = rests.get_state()
    again = proc.filter._new_rests()
    again.set_state(json.loads(json.dumps(state)))
    assert again.estimate(proc.filter.circuit, proc.filter.circuit.capacity_c) == \
        rests.estimate(proc.filter.circuit, proc.filter.circuit.capacity_c)
    for bad in (None, [], {"charge_c": "x"}, dict(state, start=[1, 2]),
                dict(state, last_rest=[1, 2, 3, [1, 1], [0, 0, 0]])):
        again.set_state(bad)
        assert again.start is None and again.last_rest is None and again.charge_c == 0.0
