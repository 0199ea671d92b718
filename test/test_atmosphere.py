"""ISA troposphere: standard table values."""
import math

import pytest

from uav_prop_model.propulsion import atmosphere as isa


def test_sea_level():
    assert isa.temperature_k(0.0) == pytest.approx(288.15)
    assert isa.pressure_pa(0.0) == pytest.approx(101325.0)
    assert isa.density_kgpm3(0.0) == pytest.approx(1.225, abs=1e-4)


@pytest.mark.parametrize("h, t, p, rho", [
    (304.8, 286.169, 97717.0, 1.18955),      # 1000 ft
    (1000.0, 281.65, 89874.6, 1.11166),
    (5000.0, 255.65, 54019.9, 0.736116),
    (11000.0, 216.65, 22632.0, 0.363918),
])
def test_standard_table(h, t, p, rho):
    s = isa.state(h)
    assert s.temperature_k == pytest.approx(t, abs=1e-3)
    assert s.pressure_pa == pytest.approx(p, rel=2e-5)
    assert s.density_kgpm3 == pytest.approx(rho, rel=2e-5)
    assert isa.density_kgpm3(h) == pytest.approx(s.density_kgpm3, rel=1e-12)


def test_temperature_offset_lowers_density_at_same_pressure():
    hot = isa.density_kgpm3(304.8, delta_t_k=15.0)
    assert hot == pytest.approx(isa.pressure_pa(304.8) / (isa.R_AIR_JPKGK * (286.169 + 15.0)),
                                rel=1e-5)
    assert hot < isa.density_kgpm3(304.8)


@pytest.mark.parametrize("h", [-600.0, 11001.0, math.nan])
def test_out_of_range(h):
    with pytest.raises(ValueError):
        isa.density_kgpm3(h)
