"""Drag polar (eq. 1) and thrust required in climb/descent."""
import math

import pytest

from uav_prop_model.propulsion.aerodynamics import AIRCRAFT_PARAMS, Aircraft
from uav_prop_model.config import ConfigError, config_dir, read_yaml

G = 9.80665


@pytest.fixture(scope="module")
def ac():
    return Aircraft.from_yaml()


def test_table1_values(ac):
    assert (ac.wingspan_m, ac.wing_area_m2, ac.aspect_ratio) == (2.3, 0.5, 11.0)
    assert ac.mass_kg == pytest.approx(3.55)          # 3.05 (incl. battery) + 0.5 payload
    assert ac.payload_power_w == 20.0
    assert ac.drag_coefficient(0.1536) == pytest.approx(0.02142)
    assert ac.drag_coefficient(0.6536) == pytest.approx(0.02142 + 0.0459 * 0.25)


def test_level_cruise_hand_computed(ac):
    # q = 0.5*1.225*14^2 = 120.05 Pa, qS = 60.025 N, W = 3.55*9.80665 = 34.8136 N
    p = ac.evaluate(14.0, 0.0, 1.225)
    assert p.weight_n == pytest.approx(34.8136, abs=1e-4)
    assert p.cl == pytest.approx(34.8136 / 60.025, rel=1e-5)           # 0.57998
    assert p.cd == pytest.approx(0.02142 + 0.0459 * (0.57998 - 0.1536) ** 2, rel=1e-4)
    assert p.drag_n == pytest.approx(1.7866, abs=1e-3)
    assert p.thrust_required_n == pytest.approx(p.drag_n)
    assert p.gamma_rad == 0.0 and not p.stall


def test_climb_and_descent(ac):
    rho = 1.19
    level = ac.evaluate(14.0, 0.0, rho)
    climb = ac.evaluate(14.0, 2.0, rho)
    g = math.asin(2.0 / 14.0)
    assert climb.gamma_rad == pytest.approx(g)
    assert climb.lift_n == pytest.approx(level.weight_n * math.cos(g))
    assert climb.thrust_required_n == pytest.approx(climb.drag_n + level.weight_n * 2.0 / 14.0)
    assert climb.thrust_required_n == pytest.approx(6.74, abs=0.02)
    desc = ac.evaluate(14.0, -0.5, rho)
    assert desc.thrust_required_n == pytest.approx(desc.drag_n - level.weight_n * 0.5 / 14.0)
    assert 0.0 < desc.thrust_required_n < level.thrust_required_n
    steep = ac.evaluate(14.0, -2.0, rho)
    assert steep.thrust_required_n < 0.0             # needs drag: propeller would windmill


def test_acceleration_and_bank(ac):
    a = ac.evaluate(14.0, 0.0, 1.225, accel_mps2=0.5)
    b = ac.evaluate(14.0, 0.0, 1.225)
    assert a.thrust_required_n - b.thrust_required_n == pytest.approx(3.55 * 0.5)
    turn = ac.evaluate(14.0, 0.0, 1.225, bank_angle_rad=math.radians(30))
    assert turn.lift_n == pytest.approx(b.weight_n / math.cos(math.radians(30)))
    assert turn.drag_n > b.drag_n


def test_bad_inputs(ac):
    with pytest.raises(ValueError):
        ac.evaluate(0.0, 0.0, 1.2)
    with pytest.raises(ValueError):
        ac.evaluate(10.0, 12.0, 1.2)


def test_yaml_missing_and_out_of_range(tmp_path):
    data = read_yaml(config_dir() / "aircraft.yaml")
    bad = dict(data)
    del bad["cd0"]
    p = tmp_path / "a.yaml"
    p.write_text("\n".join(f"{k}: {v}" for k, v in bad.items()))
    with pytest.raises(ConfigError, match=r"a\.yaml.*'cd0'.*\[0\.001, 0\.5\]"):
        Aircraft.from_yaml(p)
    bad = dict(data, wing_area_m2=-1)
    p.write_text("\n".join(f"{k}: {v}" for k, v in bad.items()))
    with pytest.raises(ConfigError, match="wing_area_m2"):
        Aircraft.from_yaml(p)
    assert set(AIRCRAFT_PARAMS) >= set(data)
