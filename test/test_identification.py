"""identification/: steady segments, the batch fit with a prior (recovery, honest sigma, an
unexcited term stays at its prior), the recursive EKF (converges to the batch, state round trip)."""
import math
from dataclasses import dataclass

import numpy as np
import pytest

from pathlib import Path

from uav_prop_model.aircraft_file import AircraftFile
from uav_prop_model.identification import fit, fixed_wing, recursive, segments

DESC = AircraftFile("synthetic", Path("synthetic.yaml"), "fixed_wing", {
    "vehicle_type": "fixed_wing",
    "airframe": {"wingspan_m": 2.3, "wing_area_m2": 0.5, "aspect_ratio": 10.58,
                 "empty_mass_kg": 3.5, "payload_mass_kg": 0.0, "payload_power_w": 10.0,
                 "cd0": 0.03, "k_induced": 0.05, "cl_min_drag": 0.15},
    "propulsion": {"efficiency": 0.5},
    "uncertainty": {"cd0": 0.01, "k_induced": 0.02, "propulsive_efficiency": 0.1}})
TRUTH = {"cd0": 0.022, "k_induced": 0.042, "propulsive_efficiency": 0.58}   # not the prior


@dataclass
class P:
    airspeed_mps: float
    climb_rate_mps: float
    air_density_kgpm3: float = 1.2
    accel_mps2: float = 0.0


def points(rng, n=25):
    return [P(float(v), float(c)) for v, c in zip(rng.uniform(9, 22, n), rng.uniform(-1, 2, n))]


def synthetic(seed, sigma=3.0, n=25):
    rng = np.random.default_rng(seed)
    model = fixed_wing.FixedWingPower.from_aircraft(DESC)
    pts = points(rng, n)
    meas = [model(TRUTH, p) + rng.normal(0, sigma) for p in pts]
    return model, pts, meas


def test_fit_recovers_the_truth_within_two_sigma():
    model, pts, meas = synthetic(1)
    prior = fixed_wing.prior_from_aircraft(DESC)
    r = fit.fit_terms(model, pts, meas, 3.0, prior, logs=["a", "a", "b"])
    for k, v in TRUTH.items():
        assert abs(r.terms[k] - v) < 2 * r.sigma[k], (k, r.terms[k], r.sigma[k])
        assert r.sigma[k] < prior[k].sigma                     # the data taught something
    assert r.n_segments == 25 and r.logs == ["a", "b"]
    assert r.residual_rms_w == pytest.approx(3.0, rel=0.4)
    assert r.relative_error == pytest.approx(r.residual_rms_w / np.mean(meas))
    d = r.as_dict()
    assert d["term_order"] == list(prior) and len(d["covariance"]) == 3


def test_fit_covariance_is_honest_over_seeds():
    prior = fixed_wing.prior_from_aircraft(DESC)
    inside = {k: 0 for k in TRUTH}
    seeds = range(40)
    for seed in seeds:
        model, pts, meas = synthetic(100 + seed)
        r = fit.fit_terms(model, pts, meas, 3.0, prior)
        for k, v in TRUTH.items():
            inside[k] += abs(r.terms[k] - v) <= 2 * r.sigma[k]
    assert all(n / len(seeds) >= 0.9 for n in inside.values()), inside


def test_understated_noise_is_scaled_up_by_the_residuals():
    model, pts, meas = synthetic(7, sigma=15.0)
    prior = fixed_wing.prior_from_aircraft(DESC)
    stated = fit.fit_terms(model, pts, meas, 3.0, prior, scale_noise=False)
    scaled = fit.fit_terms(model, pts, meas, 3.0, prior)
    assert scaled.noise_scale > 2.5 and stated.noise_scale == 1.0
    assert all(scaled.sigma[k] > stated.sigma[k] for k in TRUTH)


def test_an_unexcited_term_stays_at_its_prior():
    model, pts, meas = synthetic(3)
    prior = dict(fixed_wing.prior_from_aircraft(DESC))
    prior["unused"] = fit.Term(5.0, 2.0)
    r = fit.fit_terms(lambda t, p: model({k: t[k] for k in TRUTH}, p), pts, meas, 3.0, prior)
    assert r.terms["unused"] == pytest.approx(5.0, abs=1e-6)
    assert r.sigma["unused"] == pytest.approx(2.0, rel=1e-3)


def test_recursive_converges_to_the_batch_fit_and_saves_its_state():
    model, pts, meas = synthetic(5)
    prior = fixed_wing.prior_from_aircraft(DESC)
    batch = fit.fit_terms(model, pts, meas, 3.0, prior, scale_noise=False)
    ekf = recursive.RecursiveTerms(model, prior, measurement_sigma_w=3.0)
    for _ in range(3):     # the same points again: like a longer flight at the same speeds
        for p, z in zip(pts, meas):
            ekf.update(p, z, dt_s=1.0)
    many = fit.fit_terms(model, pts * 3, meas * 3, 3.0, prior, scale_noise=False)
    for k in TRUTH:
        assert ekf.terms[k] == pytest.approx(many.terms[k], abs=1.5 * many.sigma[k]), k   # EKF: linearised early
        assert ekf.sigma[k] == pytest.approx(many.sigma[k], rel=0.25), k
        assert abs(ekf.terms[k] - batch.terms[k]) < 2 * batch.sigma[k]
    state = ekf.get_state()
    second = recursive.RecursiveTerms(model, prior, measurement_sigma_w=3.0,
                                      random_walk={"cd0": 1e-4})
    second.set_state(state)
    assert second.terms == pytest.approx(ekf.terms) and second.n_updates == 75
    second.predict(100.0)
    assert second.sigma["cd0"] > ekf.sigma["cd0"]
    assert second.sigma["k_induced"] == pytest.approx(ekf.sigma["k_induced"])
    assert math.isnan(second.update(pts[0], math.nan))
    bad = dict(state, term_order=["k_induced", "cd0", "propulsive_efficiency"])
    with pytest.raises(ValueError, match="not this filter's"):
        second.set_state(bad)


def _log(rng):
    """60 s powered at 12 m/s (200 W), 30 s glide (0.3 A), 30 s gusty (+-4 m/s), 5 Hz."""
    t = np.arange(0, 120.2, 0.2)
    v = np.where(t < 90, 12.0, 12.0 + 4.0 * np.sin(t)) + rng.normal(0, 0.2, len(t))
    cur = np.where((t >= 60) & (t < 90), 0.3, 200.0 / 15.0) + rng.normal(0, 0.3, len(t))
    return segments.FlightLog(t, v, np.zeros(len(t)), np.full(len(t), 100.0),
                              np.full(len(t), np.nan), t, np.full(len(t), 15.0), cur, "syn")


def test_steady_segments_pick_the_powered_steady_part():
    log = _log(np.random.default_rng(0))
    segs = segments.steady_segments(log, segments.SegmentCriteria(window_s=10.0))
    assert len(segs) == 6 and all(s.t_end_s <= 60.0 + 1e-9 for s in segs)
    for s in segs:
        assert s.power_w == pytest.approx(200.0, rel=0.02)
        assert 0 < s.power_sem_w < 5.0 and s.n_samples == 50 and s.log == "syn"
        assert s.air_density_kgpm3 == pytest.approx(1.213, abs=0.002)   # ISA at 100 m
        assert abs(s.accel_mps2) < 0.1
    allw = segments.window_means(log, segments.SegmentCriteria(window_s=30.0))
    assert len(allw) == 4                      # glide and gusts included, no steadiness test
    assert allw[2].power_w == pytest.approx(0.3 * 15.0, rel=0.2)
