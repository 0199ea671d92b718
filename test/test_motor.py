"""Orbit 10-18 fit (Table 3, eqs. 6-10) with n in rpm and Q in N*cm."""
import math

import pytest

from uav_prop_model.config import ConfigError
from uav_prop_model.propulsion.motor import MotorFit


@pytest.fixture(scope="module")
def motor():
    return MotorFit.from_yaml()


def test_table3_values(motor):
    assert (motor.v1_v_per_rpm, motor.v2_v_per_ncm, motor.v3_v) == (7.656e-4, 0.0789, -0.854)
    assert (motor.i1_a_per_rpm, motor.i2_a_per_ncm, motor.i3_a) == (-4.801e-5, 1.440, 2.931)


def test_hand_computed_point(motor):
    # n = 5000 rpm, Q = 0.06 N m = 6 N cm
    # Vm = 7.656e-4*5000 + 0.0789*6 - 0.854 = 3.828 + 0.4734 - 0.854 = 3.4474 V
    # Im = -4.801e-5*5000 + 1.440*6 + 2.931 = -0.24005 + 8.64 + 2.931 = 11.33095 A
    # Pin = 39.0623 W ; Pout = 5000*2pi/60*0.06 = 31.4159 W ; eta = 0.80425
    p = motor.operating_point(5000.0, 0.06)
    assert p.voltage_v == pytest.approx(3.4474, abs=1e-9)
    assert p.current_a == pytest.approx(11.33095, abs=1e-9)
    assert p.power_in_w == pytest.approx(3.4474 * 11.33095, rel=1e-12)
    assert p.power_out_w == pytest.approx(10.0 * math.pi, rel=1e-12)
    assert p.efficiency == pytest.approx(0.80425, abs=5e-5)


def test_paper_efficiency_band(motor):
    # Fig. 11: 73-81 %, highest at medium power
    def eta(rpm, p_out):
        return motor.operating_point(rpm, p_out / (rpm * 2 * math.pi / 60)).efficiency
    low, mid, high = eta(5000, 12.0), eta(5500, 60.0), eta(6500, 145.0)
    assert 0.80 < mid < 0.82
    assert mid > high > 0.73
    assert mid > low
    # the rejected N*m reading would give > 100 %:
    q_nm = 35.0 / (5000 * 2 * math.pi / 60)
    v = 7.656e-4 * 5000 + 0.0789 * q_nm - 0.854
    i = -4.801e-5 * 5000 + 1.44 * q_nm + 2.931
    assert 35.0 / (v * i) > 4.0


def test_zero_input_power_gives_zero_efficiency(motor):
    p = motor.operating_point(100.0, 0.0)          # Vm < 0
    assert p.voltage_v < 0 and p.efficiency == 0.0


def test_bad_yaml(tmp_path):
    p = tmp_path / "motor.yaml"
    p.write_text("v1_v_per_rpm: 7.656e-4\nv2_v_per_ncm: 0.0789\nv3_v: -0.854\n"
                 "i1_a_per_rpm: -4.801e-5\ni2_a_per_ncm: 1000\ni3_a: 2.931\n")
    with pytest.raises(ConfigError, match=r"motor\.yaml.*'i2_a_per_ncm'.*\[0, 100\]"):
        MotorFit.from_yaml(p)
