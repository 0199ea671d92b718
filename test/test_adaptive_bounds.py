"""A learnt scale at its bound (issue 27 follow-up): the adaptive filter's k_c, k_r, k_s are
kept within their configured bounds by projecting the whole state back along its covariance
(filters.scale_bounds.project_onto_bounds), not by clipping the one scale, so the SOC does not
keep the part of an update that only compensated the scale the clip undid.

The case that found it, without DDS (test_ros_integration's graph, the same processors): an
estimator started 30 SOC points low (initial_soc 0.7) on a full nominal pack, the docile
mission from the end of its climb. The voltage corrects the SOC at once; with a plain clip
k_r and k_s then sat at 0.3, the load step at ~65 s gave 45 gate rejections and a jump of
b_v and k_c (0.97 -> 1.37 within 90 s, 1.5 at its clip), and the calibration check flagged
"usable capacity 1.41x the nameplate": nothing valid from then on."""
import math

import numpy as np
import pytest

from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.circuit import BatteryCircuit
from uav_prop_model.bench.fault_cases import Run
from uav_prop_model.filters.adaptive import AdaptiveBatteryEKF
from uav_prop_model.filters.scale_bounds import project_onto_bounds

T0 = 240.0      # where in the docile mission the flight starts (test_ros_integration's T0)


def _started_30_points_off(seconds):
    r = Run(est_params={"initial_soc": 0.7}, sim_params={"initial_soc": 1.0})
    r.t_mission = T0
    kc = []
    on_battery = r.est.on_battery

    def keep(msg, t):
        out = on_battery(msg, t)
        f = r.est.core.filter.ekf
        if f.initialized:
            kc.append(f.capacity_scale)
        return out
    r.est.on_battery = keep
    return r.fly(seconds), np.array(kc)


def test_started_30_points_off_no_false_capacity_walk():
    r, kc = _started_30_points_off(240.0)
    rows = r.rows
    assert abs(rows[0].soc - rows[0].truth) > 0.25               # really started wrong
    late = [x for x in rows if x.t >= 120.0]
    err = np.array([x.soc - x.truth for x in late])
    assert np.all(np.abs(err) <= 0.02), np.abs(err).max()
    assert all(x.valid for x in late)
    assert not any("usable capacity" in x.text for x in rows)
    # the capacity is not learnt from a SOC error the voltage corrected: k_c stays within
    # its 1-sigma prior (0.15) of the nameplate
    assert np.all(np.abs(kc - 1.0) <= 0.15), (kc.min(), kc.max())


def test_a_scale_beyond_its_bound_takes_back_the_correlated_part_of_the_update():
    c = BatteryCircuit(BatteryParams.from_yaml())
    f = AdaptiveBatteryEKF(c, soc0=0.6)
    f.initialize(11.6, 0.0)
    lo = f.adaptive.resistance_scale_min
    x = f.kf.x.copy()
    P = f.kf.P.copy()
    P[0, 4] = P[4, 0] = 0.8 * math.sqrt(P[0, 0] * P[4, 4])      # u and k_r correlated
    x[4, 0] = lo - 0.2                                            # an update left k_r below
    y = x.copy()
    assert project_onto_bounds(y, P, f._bounds) == (4,)
    # k_r back at its bound, and u moved with it by the regression P_u,kr / P_kr,kr
    assert y[4, 0] == lo
    du = float(y[0, 0] - x[0, 0])
    assert math.isclose(du, P[0, 4] / P[4, 4] * 0.2, rel_tol=1e-9)
    assert du > 0.0
    # the uncorrelated states are not moved, a scale within its bounds neither
    assert y[5, 0] == x[5, 0] and y[3, 0] == x[3, 0]
    z = f.kf.x.copy()
    assert project_onto_bounds(z, P, f._bounds) == () and np.array_equal(z, f.kf.x)


@pytest.mark.parametrize("outside", [(3,), (3, 4), (3, 4, 6)])
def test_projection_by_hand_is_the_solve(outside):
    """The one- and two-scale projections written out equal P D^T (D P D^T)^-1 (d - D x)."""
    import numpy as np
    from uav_prop_model.filters.scale_bounds import project_onto_bounds
    rng = np.random.default_rng(3)
    A = rng.normal(size=(7, 7))
    P = A @ A.T + 7.0 * np.eye(7)
    x = np.array([[1e4], [5.0], [2.0], [1.2], [1.0], [0.01], [1.0]])
    bounds = tuple((i, 0.0, 0.5 if i in outside else 9.0) for i in (3, 4, 6))
    idx = list(outside)
    want = x.copy()
    d = 0.5 - want[idx, 0]
    want += (P[:, idx] @ np.linalg.solve(P[np.ix_(idx, idx)], d))[:, None]
    assert project_onto_bounds(x, P, bounds) == tuple(outside)
    assert np.allclose(x, want, rtol=1e-12, atol=1e-12) and (x[idx, 0] == 0.5).all()
