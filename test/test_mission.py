"""Mission YAML: segment timing, altitudes, validation errors."""
import pytest

from uav_prop_model.propulsion.atmosphere import FT_TO_M
from uav_prop_model.config import ConfigError
from uav_prop_model.forecast.mission import Mission


def test_docile_timing_and_altitudes():
    m = Mission.builtin("docile")
    names = [s.name for s in m.segments]
    assert names[:6] == ["climb 2 m/s", "climb 1 m/s", "climb 0.5 m/s", "cruise out",
                         "descent", "orbit"]
    s = m.segments
    assert s[0].duration_s == pytest.approx(400 * FT_TO_M / 2.0)            # 60.96 s
    assert s[1].duration_s == pytest.approx(400 * FT_TO_M / 1.0)            # 121.92 s
    assert s[2].duration_s == pytest.approx(200 * FT_TO_M / 0.5)            # 121.92 s
    assert s[3].start_time_s == pytest.approx(304.8)                        # cruise at ~5 min
    assert s[3].duration_s == 900.0 and s[5].duration_s == 300.0
    assert s[4].end_altitude_m == pytest.approx(300 * FT_TO_M)
    assert s[5].start_time_s == pytest.approx(304.8 + 900 + 700 * FT_TO_M / 0.5)   # 27.2 min
    assert s[5].end_time_s == pytest.approx(s[5].start_time_s + 300.0)
    assert m.duration_s == pytest.approx(3000.0)
    assert m.segments[-1].end_altitude_m == pytest.approx(1000 * FT_TO_M)
    assert all(seg.airspeed_mps == 14.0 for seg in s)


def test_sample_interpolates():
    m = Mission.builtin("docile")
    f = m.sample(30.0)
    assert (f.airspeed_mps, f.climb_rate_mps) == (14.0, 2.0)
    assert f.altitude_m == pytest.approx(60.0)
    f = m.sample(1000.0)
    assert f.climb_rate_mps == 0.0 and f.altitude_m == pytest.approx(304.8)
    f = m.sample(m.duration_s)
    assert f.altitude_m == pytest.approx(304.8)
    with pytest.raises(ValueError):
        m.sample(m.duration_s + 10.0)


def test_dynamic_mission():
    m = Mission.builtin("dynamic")
    ret = [s for s in m.segments if s.name == "rapid return"][0]
    assert ret.airspeed_mps == 22.0 and ret.duration_s == 480.0
    assert 32 * 60 < ret.start_time_s < 34 * 60
    lows = [s for s in m.segments if s.name == "descent to 200 ft"]
    assert len(lows) == 3
    assert all(s.end_altitude_m == pytest.approx(200 * FT_TO_M) for s in lows)
    assert min(m.sample(t).altitude_m for t in range(600, int(m.duration_s))) == \
        pytest.approx(200 * FT_TO_M, abs=0.5)


def _write(tmp_path, text):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("body, match", [
    ("segments:\n  - {climb_rate_mps: 1, duration_s: 10}\n", r"missing required key 'airspeed_mps'"),
    ("segments:\n  - {airspeed_mps: 14, duration_s: 10, until_altitude_m: 50}\n",
     r"exactly one end condition"),
    ("segments:\n  - {airspeed_mps: 14}\n", r"exactly one end condition"),
    ("segments:\n  - {airspeed_mps: 14, climb_rate_mps: -1, until_altitude_m: 100}\n",
     r"cannot reach until_altitude_m"),
    ("segments:\n  - {airspeed_mps: 10, climb_rate_mps: 12, duration_s: 5}\n",
     r"climb_rate_mps.*below airspeed_mps"),
    ("segments:\n  - {airspeed_mps: 14, duraton_s: 5}\n", r"unknown key"),
    ("segments:\n  - {airspeed_mps: 500, duration_s: 5}\n", r"'airspeed_mps'.*\[1, 150\]"),
    ("segments: []\n", r"non-empty list"),
    ("segments:\n  - repeat: 0\n    segments: [{airspeed_mps: 14, duration_s: 1}]\n",
     r"'repeat' must be an integer"),
    ("segments:\n  - {airspeed_mps: 14, duration_s: 100}\n  - {airspeed_mps: 14, until_time_s: 50}\n",
     r"until_time_s.*before the segment start"),
    ("foo: 1\nsegments:\n  - {airspeed_mps: 14, duration_s: 1}\n", r"unknown top-level"),
])
def test_bad_yaml(tmp_path, body, match):
    p = _write(tmp_path, body)
    with pytest.raises(ConfigError, match=match) as exc:
        Mission.from_yaml(p)
    assert "m.yaml" in str(exc.value)


def test_user_mission_with_repeat(tmp_path):
    p = _write(tmp_path, "name: mine\ninitial_altitude_ft: 100\nsegments:\n"
                         "  - repeat: 2\n    segments:\n"
                         "      - {airspeed_mps: 15, climb_rate_mps: 1, until_altitude_m: 40.48}\n"
                         "      - {airspeed_mps: 15, climb_rate_mps: -1, until_altitude_ft: 100}\n")
    m = Mission.from_yaml(p)
    assert m.name == "mine" and len(m.segments) == 4
    assert m.duration_s == pytest.approx(4 * 10.0)
    assert m.sample(15.0).altitude_m == pytest.approx(30.48 + 5.0)
