"""End-to-end reproduction: figures, summary keys, physically sane values."""
import json
import math

import pytest

from uav_prop_model.bench import reproduce


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce")
    reproduce.run(d)
    return d


def test_files(out):
    for name in reproduce.FIGURES:
        p = out / name
        assert p.exists() and p.stat().st_size > 10_000, name
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "comparison.md").read_text().count("\n|") >= 12


def test_summary(out):
    s = json.loads((out / "summary.json").read_text())
    for section, keys in reproduce.SUMMARY_KEYS.items():
        for k in keys:
            assert math.isfinite(s[section][k]), (section, k)
    d, y, m = s["docile"], s["dynamic"], s["map"]
    assert d["duration_s"] == pytest.approx(3000.0)
    assert 0.10 < d["final_soc"] < 0.30
    assert 4000 < d["prop_rpm_min"] < d["prop_rpm_max"] < 7500
    assert 0.65 < d["prop_eff_cruise"] < 0.75
    assert 0.0 <= d["prop_eff_min"] < d["prop_eff_cruise"]
    assert 10 < d["motor_power_in_min_w"] < d["motor_power_in_max_w"] < 250
    assert 0.6 < d["motor_eff_min"] < d["motor_eff_max"] < 0.85
    assert d["esc_eff_start"] > d["esc_eff_end"] > 0.78
    assert 0.8 * 2700 < d["endurance_at_5min_s"] < 1.3 * 2700
    assert d["actual_remaining_at_5min_s"] == pytest.approx(2695.0)
    assert 0.05 < y["final_soc"] < 0.35 and 10.0 < y["final_voltage_v"] < 11.6
    assert 120 < y["endurance_at_33min_s"] < 900
    assert 0.3 < m["max_overall_eff"] < 0.6 and 0.3 <= m["advance_ratio_at_max"] <= 0.7
    assert not d["any_saturated"] and not y["any_saturated"]
