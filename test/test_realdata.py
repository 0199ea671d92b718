"""make realdata: metric definitions on a synthetic flight with known answers; two real flights.

The synthetic flight (0.2 s samples, 400 s): rest at 0.2 A until t = 20 s, 20 A airborne to
t = 319.8 s (a 15 % voltage dip 100-105 s breaks one steady window), then rest at 0.3 A and
22.5 V. The "estimator" outputs are built from the analytic coulomb count with known errors,
so every metric has a closed-form value.
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from uav_prop_model.bench import realdata_metrics as rm

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "flights" / "cmu_m100"
CAP_AH = 4.5


def synthetic():
    t = np.round(np.arange(0.0, 400.0, 0.2), 6)
    air = (t >= 20.0) & (t < 319.9)
    i = np.where(air, 20.0, np.where(t < 20.0, 0.2, 0.3))
    v = np.where(air, 23.0, 24.0)
    v[t >= 320.0] = 22.5
    v[(t >= 100.0) & (t < 105.0)] *= 0.85                   # power dip: window 90-110 unsteady
    soc_cc = 0.9 - 20.0 * np.clip(t - 20.0, 0.0, None) / (CAP_AH * 3600.0)
    err = np.where(t > 20.0, 0.03, 0.0)                     # 0 at take-off by definition
    soc = soc_cc + err
    soc[t > 319.9] = 0.5                                    # after landing: a known value
    soc_std = np.where(t < 170.0, 0.02, 0.01)               # 2 sigma covers 0.03 until 170 s
    valid = (t >= 100.0).astype(float)
    pred = v + 0.07
    pred[0] = math.nan                                      # no prediction for the first sample
    pred[500] = math.nan
    endurance = 1000.0 - 0.8 * (t - 20.0)
    endurance[t < 20.0] = math.inf                          # at rest: unbounded
    return rm.FlightData(t_s=t, voltage_v=v, current_a=i, est_t_s=t, soc=soc, soc_std=soc_std,
                         endurance_s=endurance, valid=valid, state_t_s=t,
                         measured_voltage_v=v, predicted_voltage_v=pred)


def ocv_linear(v):
    return (v - 21.0) / 4.2


def test_metrics_on_a_synthetic_flight_with_known_answers():
    d = synthetic()
    m, ph = rm.flight_metrics(d, CAP_AH, ocv_linear)
    assert ph.t_takeoff_s == pytest.approx(20.0) and ph.t_landing_s == pytest.approx(319.8)
    assert ph.rest_start_s == pytest.approx(320.0) and ph.rest_end_s == pytest.approx(399.8)
    # valid: airborne outputs at t >= 50 s: 50.0 .. 319.8 = 1350, valid from 100 s: 1100
    assert m["valid_frac_airborne"] == pytest.approx(1100 / 1350)
    # in-flight outputs 20.0 .. 319.8 = 1500, all with error 0.03 but the take-off one
    assert m["soc_rmse_vs_coulomb"] == pytest.approx(0.03 * math.sqrt(1499 / 1500), rel=1e-6)
    assert m["soc_at_takeoff"] == pytest.approx(0.9) and m["coulomb_from_s"] == 20.0
    assert m["charge_drawn_ah"] == pytest.approx(20.0 * 299.8 / 3600.0, rel=1e-9)
    # 2 sigma = 0.04 covers 0.03 for 20.0 .. 169.8 (750 outputs), 0.02 does not afterwards
    assert m["soc_2sigma_coverage"] == pytest.approx(750 / 1500)
    assert m["voltage_rmse_airborne_v"] == pytest.approx(0.07, rel=1e-9)
    assert m["soc_rest_ocv"] == pytest.approx(ocv_linear(22.5))
    assert m["soc_rest_gap"] == pytest.approx(0.5 - ocv_linear(22.5))
    # windows of 20 s from 50 s to landing: 50..310 -> 13, minus 90-110 with the dip
    assert len(ph.steady_windows) == 12 and (90.0, 110.0) not in ph.steady_windows
    assert m["endurance_slope"] == pytest.approx(-0.8, rel=1e-9)
    assert m["n_valid_far_off"] == 0                        # 0.03 is within 0.05


def test_valid_outputs_far_off_counted_anywhere_in_the_flight():
    """Issue 27: no valid output more than 0.05 and 2 sigma from the coulomb count."""
    d = synthetic()
    k = (d.est_t_s >= 200.0) & (d.est_t_s < 210.0)          # 50 outputs, valid, sigma 0.01
    d.soc[k] += 0.05                                        # error 0.08 there
    d.soc[(d.est_t_s >= 60.0) & (d.est_t_s < 70.0)] += 0.05  # not valid there: not counted
    m, _ = rm.flight_metrics(d, CAP_AH, ocv_linear)
    assert m["n_valid_far_off"] == 50


def test_missing_phases_give_nan_with_a_reason():
    d = synthetic()
    rest_only = rm.FlightData(**{**d.__dict__, "current_a": np.full_like(d.t_s, 0.1)})
    m, ph = rm.flight_metrics(rest_only, CAP_AH, ocv_linear)
    assert all(math.isnan(m[k]) for k in rm.METRICS)
    assert "no take-off" in ph.notes[0]
    cut = d.t_s < 322.0                                     # log ends 2 s after landing
    short = rm.FlightData(**{k: (v[cut] if len(v) == len(d.t_s) else v)
                             for k, v in d.__dict__.items()})
    m, ph = rm.flight_metrics(short, CAP_AH, ocv_linear)
    assert math.isnan(m["soc_rest_gap"]) and any("post-landing rest" in n for n in ph.notes)
    assert math.isfinite(m["soc_rmse_vs_coulomb"])


def test_summary_medians_and_twice_the_target():
    flights = {"a": {"valid_frac_airborne": 0.97, "endurance_slope": -1.1},
               "b": {"valid_frac_airborne": 0.96, "endurance_slope": -0.9},
               "c": {"valid_frac_airborne": 0.80, "endurance_slope": math.nan}}
    s = rm.summarize(flights, ("valid_frac_airborne", "endurance_slope"))
    v = s["valid_frac_airborne"]
    assert v["median"] == pytest.approx(0.96) and v["median_met"]
    assert v["flights_worse_than_2x_target"] == ["c"] and not v["met"]   # 0.80 < 0.90
    e = s["endurance_slope"]
    assert e["n_flights"] == 2 and e["median"] == pytest.approx(-1.0) and e["met"]
    assert rm.TARGETS["endurance_slope"].within_2x(-1.45)
    assert not rm.TARGETS["endurance_slope"].within_2x(-1.55)
    assert rm.TARGETS["soc_rest_gap"].within_2x(-0.06) and not rm.TARGETS["soc_rest_gap"].met(-0.04)


@pytest.mark.skipif(not DATA.is_dir(), reason=f"real flights not found at {DATA}")
def test_two_real_flights_end_to_end(tmp_path):
    from uav_prop_model.bags.io import BagReader, deserialize
    from uav_prop_model.bench import realdata

    res = realdata.run_all(DATA, tmp_path, flights=["011", "151"], jobs=1)
    saved = json.loads((tmp_path / "results.json").read_text())
    assert set(saved["flights"]) == {"flight_011", "flight_151"}
    f = res["flights"]["flight_011"]
    m = f["metrics"]
    assert 0.0 <= m["valid_frac_airborne"] <= 1.0 and m["n_airborne_outputs"] > 100
    assert 0.0 < m["soc_rmse_vs_coulomb"] < 1.0 and 0.0 < m["voltage_rmse_airborne_v"] < 5.0
    assert 0.2 < m["charge_drawn_ah"] < 1.7            # SOURCE.md: 0.0-1.7 Ah per flight
    assert f["phases"]["t_takeoff_s"] - realdata.T0_S == pytest.approx(6.6, abs=0.3)
    assert Path(f["plot"]).stat().st_size > 10_000
    assert (Path(f["report"]) / "soc.png").is_file()   # the offline runner's own report
    assert "no take-off" in res["flights"]["flight_151"]["phases"]["notes"][0]
    assert saved["median"]["valid_frac_airborne"]["n_flights"] == 1
    # the bag: battery only, MAVROS sign (current negative while discharging)
    t, v, i = realdata.read_flight_csv(DATA / "flight_011.csv")
    with BagReader(tmp_path / "bags" / "flight_011") as r:
        assert list(r.info.topics) == [realdata.BAG_TOPIC]
        msgs = [deserialize(x.data, x.msgtype) for x in r.messages()]
    assert len(msgs) == len(t)
    k = int(np.argmax(i))
    assert msgs[k].current == pytest.approx(-i[k]) and msgs[k].current < -5.0
    assert msgs[k].voltage == pytest.approx(v[k], abs=1e-5)
