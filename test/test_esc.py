"""ESC eq. 11 with Ri*I_motor and PWS = P_motor/(V * 80 A)."""
import pytest

from uav_prop_model.config import ConfigError
from uav_prop_model.propulsion.esc import Esc


@pytest.fixture(scope="module")
def esc():
    return Esc.from_yaml()


def test_params(esc):
    assert (esc.ri_esc_ohm, esc.ptf_v, esc.max_current_a, esc.max_duty) == (0.0035, 2.1, 80.0, 1.0)


def test_hand_computed_point(esc):
    # V = 12, P_m = 48 W, Vm = 4 V, Im = 12 A: PWS = 48/960 = 0.05
    # eta = (12 - 0.0035*12 - 2.1*0.95)/12 = 9.963/12 = 0.83025
    p = esc.operating_point(12.0, 48.0, 4.0, 12.0)
    assert p.power_setting == pytest.approx(0.05)
    assert p.efficiency == pytest.approx(0.83025, abs=1e-12)
    assert p.input_power_w == pytest.approx(48.0 / 0.83025)
    assert p.input_current_a == pytest.approx(48.0 / 0.83025 / 12.0)
    assert p.duty == pytest.approx(1 / 3) and not p.saturated


def test_paper_trends(esc):
    # higher at high power, lower at low voltage (Fig. 12)
    start = esc.efficiency(12.3, 43.0, 12.3)
    end = esc.efficiency(11.2, 43.0, 12.3)
    climb_late = esc.efficiency(11.3, 193.0, 33.3)
    assert start > 0.83 and 0.81 < end < 0.82
    assert climb_late > end
    assert esc.efficiency(12.0, 960.0, 0.0) == pytest.approx(1.0)   # PWS = 1, no loss


def test_saturation(esc):
    assert esc.operating_point(11.0, 100.0, 11.5, 9.0).saturated          # Vm > V
    assert esc.operating_point(12.0, 1000.0, 11.0, 90.0).saturated        # I > 80 A
    with pytest.raises(ValueError):
        esc.operating_point(0.0, 10.0, 1.0, 1.0)


def test_bad_yaml(tmp_path):
    p = tmp_path / "esc.yaml"
    p.write_text("ri_esc_ohm: 0.0035\nptf_v: 2.1\n")
    with pytest.raises(ConfigError, match=r"esc\.yaml.*'max_current_a'"):
        Esc.from_yaml(p)
