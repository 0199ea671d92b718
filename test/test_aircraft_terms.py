"""Issue 23 item 3 in flight: the estimator refines the aircraft's power terms recursively
(the same terms and power function as ``uav_prop calibrate``) and keeps them per aircraft in
its state file, so a second flight starts where the first ended.

On a real DJI M100 flight (../shared/data/flights/cmu_m100, CC BY 4.0) with its anemometer
flight condition and the owner's description (aircraft:=dji_m100, which predicts about half
the power this instrumented M100 draws): the in-flight terms move towards the measurement
(the model's error shrinks), and a second estimator on the same state file, started long
after (its SOC snapshot too old to use), starts from them."""
import json
import math

import numpy as np
import pytest

from uav_prop_model.bags.flight_csv import convert, read_m100
from uav_prop_model.propulsion.atmosphere import density_kgpm3
from uav_prop_model.bags.offline import run_offline
from uav_prop_model.bench.realdata import PACK_FLAGS, default_data_dir, overrides
from uav_prop_model.estimation import EstimatorProcessor
from uav_prop_model.estimation.aircraft_terms import FlightPoint, InFlightTerms

CSV = default_data_dir() / "flight_001.csv"
pytestmark = pytest.mark.skipif(not CSV.is_file(), reason=f"no {CSV}")


def _power_error_w(terms: InFlightTerms, values: dict, points) -> float:
    model = terms.filter.power_w
    return float(np.mean([model(values, p) - p.voltage_v * p.current_a for p in points]))


def test_in_flight_terms_learn_and_carry_to_the_next_flight(tmp_path):
    bag = convert(CSV, tmp_path / "m100")
    state = tmp_path / "estimator_state.json"
    over = overrides(PACK_FLAGS + ["aircraft:=dji_m100", f"state_file:={state}"])
    run_offline(bag if not hasattr(bag, "out") else bag.out, tmp_path / "out",
                overwrite=True, propulsion_params=over.get("propulsion_node"),
                estimator_params=over.get("estimator_node"))
    saved = json.loads(state.read_text())["extra"]["aircraft_terms"]["dji_m100"]
    assert saved["n_updates"] > 60                           # ~1 Hz over the flight
    fresh = EstimatorProcessor({"aircraft": "dji_m100"}).terms
    order = saved["term_order"]
    learnt = dict(zip(order, saved["mean"]))
    described = fresh.filter.terms
    # the flight's own airborne samples (every 25th, current above 10 A)
    f = read_m100(CSV)
    points = [FlightPoint(f.airspeed_mps[k], f.climb_rate_mps[k], f.altitude_m[k],
                          density_kgpm3(f.altitude_m[k]), f.voltage_v[k], f.current_a[k])
              for k in range(0, len(f.battery_t_s), 25) if f.current_a[k] > 10.0]
    assert len(points) > 20
    assert abs(_power_error_w(fresh, learnt, points)) < \
        0.5 * abs(_power_error_w(fresh, described, points))
    # the next flight: the SOC snapshot is too old to resume, the aircraft's terms are not
    nxt = EstimatorProcessor({**over["estimator_node"], "aircraft": "dji_m100",
                              "pack_cells_series": 6, "pack_capacity_ah": 4.5,
                              "state_file": str(state), "state_max_age_s": 0.0})
    assert not nxt.resumed
    assert nxt.terms.resumed and nxt.terms.filter.n_updates == saved["n_updates"]
    assert all(math.isclose(nxt.terms.filter.terms[k], learnt[k]) for k in order)
    model = {d.name: d for d in nxt.diagnostics(0.0)}["model"]
    assert "from the last flight" in model.message


def test_an_aircraft_without_identifiable_terms_says_so():
    t = EstimatorProcessor({"aircraft": "paper_uav"}).terms
    assert t.filter is None and "no in-flight terms" in t.text()
