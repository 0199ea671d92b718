"""The quasi-steady endurance fast path agrees with the forward simulation (the reference)."""
import itertools
import math
from dataclasses import replace

import numpy as np
import pytest

from uav_prop_model.battery.circuit import BatteryCircuit, PowerLimitError
from uav_prop_model.battery.chemistry import BatteryParams
from uav_prop_model.battery.endurance import (LIMIT_CUTOFF, LIMIT_HORIZON, LIMIT_NO_LOAD, LIMIT_POWER,
                                      LIMIT_RESERVE, endurance_quasi_steady, forward_endurance)


def _aged(p: BatteryParams, kc: float, kr: float) -> BatteryParams:
    """Capacity fade (charges and Cb x kc: same OCV curve) and resistance growth x kr."""
    return replace(p, q_max_c=p.q_max_c * kc, c_max_c=p.c_max_c * kc,
                   c_b0_f=p.c_b0_f * kc, c_b1_f=p.c_b1_f * kc, c_b2_f=p.c_b2_f * kc,
                   c_b3_f=p.c_b3_f * kc, r_i_ohm=p.r_i_ohm * kr, r_s_ohm=p.r_s_ohm * kr,
                   r_cp0_ohm=p.r_cp0_ohm * kr, r_cp1_ohm=p.r_cp1_ohm * kr)


BASE = BatteryParams.from_yaml()
PACKS = {"nominal": BASE, "fade10": _aged(BASE, 0.9, 1.0), "r+30": _aged(BASE, 1.0, 1.3),
         "old": _aged(BASE, 0.8, 1.6), "4S_10Ah": BASE.scaled(4, 10.0),
         "1S_2.2Ah": BASE.scaled(1, 2.2)}


def _state(c: BatteryCircuit, soc: float, rc_frac: float, power_w: float):
    """State at ``soc`` with both RC branches at rc_frac x their steady state for power_w."""
    x = c.initial_state(soc)
    if rc_frac == 0.0:
        return x
    i = c.current_for_power(x, power_w * rc_frac)
    tau_p = c.polarization_resistance_ohm(soc) * c.polarization_capacitance_f(soc)
    return np.array([x[0], tau_p * i, c.tau_s_s * i])


def _close(fast, ref) -> bool:
    if math.isinf(ref.endurance_s):
        return fast.endurance_s == ref.endurance_s
    err = abs(fast.endurance_s - ref.endurance_s)
    return err <= 5.0 or err <= 0.005 * ref.endurance_s


@pytest.mark.parametrize("name", list(PACKS))
def test_quasi_steady_matches_forward_simulation(name):
    c = BatteryCircuit(PACKS[name])
    n_fast = 0
    for soc, p, rc in itertools.product((0.21, 0.3, 0.5, 0.8, 1.0),
                                        (5.0, 30.0, 73.0, 150.0, 230.0, 400.0, 800.0),
                                        (0.0, 0.5, 1.0, 2.0)):
        try:
            x = _state(c, soc, rc, p)
        except PowerLimitError:
            continue
        ref = forward_endurance(c, x, p, 0.2)
        fast = endurance_quasi_steady(c, [x], p, 0.2)[0]
        assert fast.limit == ref.limit, (name, soc, p, rc, ref, fast)
        assert _close(fast, ref), (name, soc, p, rc, ref, fast)
        n_fast += fast.method == "quasi_steady"
    assert n_fast >= 60     # the fast path is really taken, not only the fallback


def test_quasi_steady_cutoff_limit_identified():
    # a worn pack at high power with a high cut-off: the cut-off voltage ends the flight
    c = BatteryCircuit(_aged(BASE, 0.8, 2.0))
    for soc, p, v_cut in ((1.0, 150.0, 11.0), (0.8, 100.0, 11.0), (1.0, 73.0, 11.2)):
        x = c.initial_state(soc)
        ref = forward_endurance(c, x, p, 0.05, v_cutoff_v=v_cut)
        fast = endurance_quasi_steady(c, [x], p, 0.05, v_cutoff_v=v_cut)[0]
        assert ref.limit == LIMIT_CUTOFF == fast.limit
        assert fast.method == "quasi_steady"
        assert _close(fast, ref), (soc, p, ref, fast)
        assert fast.final_voltage_v == pytest.approx(v_cut)
        assert fast.final_soc == pytest.approx(ref.final_soc, abs=0.002)


def test_quasi_steady_batch_equals_single_and_bounds_order():
    c = BatteryCircuit(BASE)
    x = c.initial_state(0.7)
    dq = 0.03 * c.capacity_c
    xs = [x, x - [dq, 0, 0], x + [dq, 0, 0]]
    batch = endurance_quasi_steady(c, xs, [73.0, 90.0, 60.0])
    singles = [endurance_quasi_steady(c, [xx], pp)[0] for xx, pp in zip(xs, (73.0, 90.0, 60.0))]
    assert [r.endurance_s for r in batch] == [r.endurance_s for r in singles]
    assert batch[1].endurance_s < batch[0].endurance_s < batch[2].endurance_s


def test_quasi_steady_edge_cases_as_reference():
    c = BatteryCircuit(BASE)
    x = c.initial_state(0.8)
    # at/below reserve, no load, power limit, horizon, non-finite: same limit as the reference
    for xx, p, kw in ((c.initial_state(0.2), 73.0, {}), (c.initial_state(0.1), 73.0, {}),
                      (x, 0.0, {}), (x, -5.0, {}), (x, 1e5, {}), (x, 0.5, {}),
                      (x, 73.0, {"horizon_s": 600.0}), (x, math.nan, {})):
        ref = forward_endurance(c, xx, p, 0.2, **kw)
        fast = endurance_quasi_steady(c, [xx], p, 0.2, **kw)[0]
        assert fast.limit == ref.limit, (p, kw, ref, fast)
        if math.isfinite(ref.endurance_s):
            assert _close(fast, ref), (p, kw, ref, fast)
        else:
            assert not math.isfinite(fast.endurance_s) or math.isnan(p)
    assert endurance_quasi_steady(c, [x], 0.0)[0].limit == LIMIT_NO_LOAD
    assert endurance_quasi_steady(c, [x], 1e5)[0].limit == LIMIT_POWER
    assert endurance_quasi_steady(c, [x], 73.0, horizon_s=600.0)[0].limit == LIMIT_HORIZON
    assert endurance_quasi_steady(c, [c.initial_state(0.1)], 73.0)[0].limit == LIMIT_RESERVE
