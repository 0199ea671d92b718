"""Tests of uav_prop_model.propulsion.propeller against the measured UIUC APC 11x7E tables."""
from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
try:
    import uav_prop_model  # noqa: F401
except ImportError:  # plain source checkout, package not installed
    sys.path.insert(0, str(REPO / "src" / "uav_prop_model"))

from uav_prop_model.config import ConfigError, data_dir  # noqa: E402
from uav_prop_model.propulsion.propeller import Propeller, PropellerPoint  # noqa: E402

YAML = REPO / "config" / "propeller.yaml"
DATA = data_dir() / "propellers" / "apce_11x7"
D = 0.2794
RHO = 1.19  # ~1000 ft ISA, kg/m^3


@pytest.fixture(scope="module")
def prop() -> Propeller:
    return Propeller.from_yaml(YAML)


def v_for(j: float, rpm: float) -> float:
    """Airspeed (m/s) giving advance ratio j at rpm for the 11 in propeller."""
    return j * rpm / 60.0 * D


# ------------------------------------------------------------------------------ loading
def test_yaml_loads_expected_propeller(prop):
    assert prop.name == "apce_11x7"
    assert prop.diameter_m == pytest.approx(0.2794)
    assert (prop.rpm_min, prop.rpm_max) == (1000.0, 9000.0)
    assert prop.measured_rpm_range == (3003.0, 6003.0)
    # 3998+3995, 4997+4997 and 5988+6003 joined; 3003 alone
    assert prop.group_rpms == pytest.approx([3003.0, 3996.5, 4997.0, 5995.5])


def test_from_yaml_default_uses_config_dir(monkeypatch):
    monkeypatch.setenv("UAV_PROP_CONFIG_DIR", str(REPO / "config"))
    p = Propeller.from_yaml()
    assert p.coefficients(0.173, 3003.0) == pytest.approx((0.0948, 0.0452), abs=1e-12)


@pytest.mark.parametrize("j, rpm, ct, cp", [
    (0.173, 3003.0, 0.0948, 0.0452),    # first point of kt0535
    (0.786, 3003.0, -0.0041, 0.0071),   # last point of kt0535 (negative thrust, measured)
    (0.103, 4997.0, 0.1029, 0.0454),    # low-J run kt0538, outside the overlap
    (0.785, 4997.0, -0.0006, 0.0083),   # high-J run kt0539, outside the overlap
    (0.132, 3996.5, 0.0995, 0.0452),    # kt0536
    (0.812, 5995.5, -0.0037, 0.0061),   # kt0541
])
def test_measured_points_reproduced_exactly(prop, j, rpm, ct, cp):
    got = prop.coefficients(j, rpm)
    assert got[0] == pytest.approx(ct, abs=1e-12)
    assert got[1] == pytest.approx(cp, abs=1e-12)


def test_static_point_is_interpolated_static_table(prop):
    # static table: 2869 rpm (0.1021, 0.0446), 3158 rpm (0.1031, 0.0442)
    w = (3003.0 - 2869.0) / (3158.0 - 2869.0)
    ct0 = 0.1021 + w * (0.1031 - 0.1021)
    cp0 = 0.0446 + w * (0.0442 - 0.0446)
    assert prop.coefficients(0.0, 3003.0) == pytest.approx((ct0, cp0), abs=1e-12)
    # 5995.5 rpm lies between 5995 (0.1092, 0.0448) and 6320 (0.1093, 0.0448)
    ct, cp = prop.coefficients(0.0, 5995.5)
    assert ct == pytest.approx(0.1092 + 0.5 / 325.0 * 0.0001, abs=1e-12)
    assert cp == pytest.approx(0.0448, abs=1e-12)
    # evaluate at V = 0 gives the static thrust T = CT rho n^2 D^4
    pt = prop.evaluate(3003.0, 0.0, 1.225)
    assert pt.advance_ratio == 0.0
    assert pt.thrust_n == pytest.approx(ct0 * 1.225 * (3003 / 60) ** 2 * D ** 4, rel=1e-12)
    assert pt.efficiency == 0.0


def test_joined_curve_is_continuous_and_between_runs(prop):
    j = np.arange(0.0, 0.95, 1e-4)
    for rpm in prop.group_rpms:
        ct, cp = prop.coefficients(j, np.full_like(j, rpm))
        # largest measured slope |dCT/dJ| is ~0.3, so a 1e-4 step may change CT by < 1e-4
        assert np.max(np.abs(np.diff(ct))) < 1e-4
        assert np.max(np.abs(np.diff(cp))) < 1e-4
    # overlap of kt0536 (3998, ends J=0.656 CT 0.0196) and kt0537 (3995, starts J=0.555):
    # at the end of the low-J run only the high-J run counts and vice versa
    assert prop.coefficients(0.656, 3996.5)[0] == pytest.approx(0.0198, abs=1e-12)
    low_at_0555 = np.interp(0.555, [0.523, 0.558], [0.0416, 0.0360])
    assert prop.coefficients(0.555, 3996.5)[0] == pytest.approx(low_at_0555, abs=1e-9)
    # inside the overlap the joined value lies between the two runs' values
    ct_mid = prop.coefficients(0.590, 3996.5)[0]
    high_at_0590 = np.interp(0.590, [0.588, 0.621], [0.0309, 0.0259])
    assert min(0.0312, high_at_0590) <= ct_mid <= max(0.0312, high_at_0590)


def test_interpolation_between_rpms_is_linear(prop):
    for j in (0.0, 0.25, 0.5, 0.7):
        a = np.array(prop.coefficients(j, 3996.5))
        b = np.array(prop.coefficients(j, 4997.0))
        w = (4500.0 - 3996.5) / (4997.0 - 3996.5)
        assert np.array(prop.coefficients(j, 4500.0)) == pytest.approx(a + w * (b - a),
                                                                        abs=1e-12)
    # and a real value: CT at J=0.5 is between the 4 kRPM and 5 kRPM measured values
    ct = prop.coefficients(0.5, 4500.0)[0]
    assert 0.0454 < ct < 0.0499


def test_array_api_matches_scalar(prop):
    j = np.array([0.0, 0.1, 0.3, 0.79, 1.2, 2.5])
    r = np.array([2000.0, 3500.0, 4500.0, 5500.0, 6500.0, 1000.0])
    ct, cp = prop.coefficients(j, r)
    assert ct.shape == (6,) and cp.shape == (6,)
    for k in range(6):
        assert (ct[k], cp[k]) == pytest.approx(prop.coefficients(float(j[k]), float(r[k])),
                                               abs=1e-12)


# ------------------------------------------------------------------------ extrapolation
def test_rpm_extrapolation_holds_nearest_curve_and_flags(prop):
    for j in (0.0, 0.4, 0.7):
        assert prop.coefficients(j, 7500.0) == prop.coefficients(j, 5995.5)
        assert prop.coefficients(j, 1500.0) == prop.coefficients(j, 3003.0)
    hi = prop.evaluate(7500.0, v_for(0.4, 7500.0), RHO)
    assert hi.regime == "rpm_extrapolated" and hi.rpm_extrapolated and not hi.j_extrapolated
    lo = prop.evaluate(2000.0, v_for(0.3, 2000.0), RHO)
    assert lo.regime == "rpm_extrapolated" and lo.rpm_extrapolated
    mid = prop.evaluate(5000.0, v_for(0.4, 5000.0), RHO)
    assert mid.regime == "measured" and not mid.rpm_extrapolated and not mid.j_extrapolated


def test_j_extrapolation_is_linear_from_last_points_and_flagged(prop):
    # 3003 rpm, last three measured points of kt0535
    jj = np.array([0.705, 0.742, 0.786])
    ct = np.array([0.0097, 0.0037, -0.0041])
    cp = np.array([0.0152, 0.0118, 0.0071])
    s_ct = np.polyfit(jj, ct, 1)[0]
    s_cp = np.polyfit(jj, cp, 1)[0]
    for j in (0.82, 0.9, 1.1):
        got_ct, got_cp = prop.coefficients(j, 3003.0)
        assert got_ct == pytest.approx(-0.0041 + s_ct * (j - 0.786), abs=2e-9)
        assert got_cp == pytest.approx(0.0071 + s_cp * (j - 0.786), abs=2e-9)
    pt = prop.evaluate(3003.0, v_for(0.82, 3003.0), RHO)
    assert pt.j_extrapolated and pt.regime == "j_extrapolated"
    assert pt.thrust_n < 0.0 and pt.shaft_power_w > 0.0 and pt.efficiency == 0.0
    wm = prop.evaluate(3003.0, v_for(1.1, 3003.0), RHO)
    assert wm.regime == "windmill" and wm.cp < 0.0 and wm.shaft_power_w < 0.0
    assert wm.torque_nm == pytest.approx(wm.shaft_power_w / (2 * math.pi * 3003 / 60), rel=1e-12)


def test_far_windmill_tail_gives_rpm_independent_drag(prop):
    # at very large J the thrust tends to CT_e rho V^2 D^2 / J_e^2: independent of rpm,
    # finite, negative, proportional to V^2
    t1 = prop.evaluate(1000.0, 14.0, RHO).thrust_n
    t2 = prop.evaluate(1300.0, 14.0, RHO).thrust_n
    t3 = prop.evaluate(1000.0, 28.0, RHO).thrust_n
    assert t1 < -0.5 and math.isfinite(t1)
    assert t2 == pytest.approx(t1, rel=1e-6)
    assert t3 == pytest.approx(4.0 * t1, rel=1e-6)


@pytest.mark.parametrize("v, tol", [(0.0, 0.0), (5.0, 1e-6), (10.0, 1e-6), (14.0, 1e-6),
                                    (18.0, 1e-6), (22.0, 0.01)])
def test_thrust_non_decreasing_in_rpm(prop, v, tol):
    # the solve relies on T(rpm) at fixed V being non-decreasing; only above ~20 m/s the
    # rpm dependence of the windmill-drag level gives a dip of a few mN
    rpm = np.linspace(prop.rpm_min, prop.rpm_max, 4001)
    t = np.array([prop.evaluate(r, v, RHO).thrust_n for r in rpm])
    assert (np.maximum.accumulate(t) - t).max() <= tol
    assert t[-1] > 5.0


# ------------------------------------------------------------------------------- solve
@pytest.mark.parametrize("thrust, v, rho", [
    (3.5, 14.0, 1.19), (3.0, 14.0, 1.19), (8.0, 14.0, 1.19), (1.0, 22.0, 1.19),
    (12.0, 0.0, 1.225), (0.5, 10.0, 1.0), (-0.5, 18.0, 1.19), (6.0, 20.0, 1.1),
])
def test_solve_round_trip(prop, thrust, v, rho):
    sol = prop.solve_rpm_for_thrust(thrust, v, rho)
    assert isinstance(sol, PropellerPoint)
    assert not sol.saturated and sol.regime != "saturated"
    assert prop.rpm_min < sol.rpm < prop.rpm_max
    assert sol.thrust_n == pytest.approx(thrust, abs=1e-7)
    again = prop.evaluate(sol.rpm, v, rho)
    assert again.thrust_n == pytest.approx(thrust, abs=1e-7)
    assert again == sol
    assert sol.advance_ratio == pytest.approx(v / (sol.rpm / 60 * D), rel=1e-12)
    assert sol.shaft_power_w == pytest.approx(sol.cp * rho * (sol.rpm / 60) ** 3 * D ** 5,
                                              rel=1e-12)


def test_paper_cruise_point(prop):
    # Gong & Verstraete: 14 m/s cruise at 1000 ft, mission rpm 5000-6500, efficiency ~70 %
    sol = prop.solve_rpm_for_thrust(3.5, 14.0, 1.19)
    assert 5000.0 < sol.rpm < 6500.0
    assert 0.65 < sol.efficiency < 0.75
    assert sol.efficiency == pytest.approx(sol.ct * sol.advance_ratio / sol.cp, rel=1e-12)
    assert sol.regime == "measured"


def test_saturation(prop):
    sol = prop.solve_rpm_for_thrust(50.0, 10.0, RHO)
    at_max = prop.evaluate(prop.rpm_max, 10.0, RHO)
    assert sol.saturated and sol.regime == "saturated"
    assert sol.rpm == prop.rpm_max
    assert sol.thrust_n == pytest.approx(at_max.thrust_n, rel=1e-12)
    assert 10.0 < sol.thrust_n < 50.0   # achievable, not the requested thrust


def test_windmill_request_returns_min_rpm_point(prop):
    wm = prop.evaluate(prop.rpm_min, 14.0, RHO)
    assert wm.thrust_n < 0.0   # windmilling drag at 14 m/s
    for request in (-20.0, wm.thrust_n):
        sol = prop.solve_rpm_for_thrust(request, 14.0, RHO)
        assert sol.rpm == prop.rpm_min and sol.regime == "windmill" and not sol.saturated
        assert sol.thrust_n == pytest.approx(wm.thrust_n, rel=1e-12)
        assert sol.efficiency == 0.0
    # slightly above the windmill thrust a proper root exists
    sol = prop.solve_rpm_for_thrust(wm.thrust_n + 0.2, 14.0, RHO)
    assert sol.rpm > prop.rpm_min
    assert sol.thrust_n == pytest.approx(wm.thrust_n + 0.2, abs=1e-7)


def test_never_nan_and_bad_inputs_raise(prop):
    for args in [(0.0, 0.0, RHO), (0.0, 14.0, RHO), (0.1, 0.0, RHO), (1e-6, 30.0, 0.5),
                 (2.0, -1.0, RHO)]:
        p = prop.solve_rpm_for_thrust(*args)
        vals = [p.rpm, p.advance_ratio, p.ct, p.cp, p.cq, p.thrust_n, p.torque_nm,
                p.shaft_power_w, p.efficiency]
        assert all(math.isfinite(x) for x in vals), args
    with pytest.raises(ValueError):
        prop.solve_rpm_for_thrust(float("nan"), 14.0, RHO)
    with pytest.raises(ValueError):
        prop.solve_rpm_for_thrust(3.0, 14.0, 0.0)
    with pytest.raises(ValueError):
        prop.evaluate(0.0, 14.0, RHO)
    with pytest.raises(ValueError):
        prop.coefficients(float("inf"), 4000.0)


# ---------------------------------------------------------------------------- generality
def test_same_data_in_renamed_directory_and_files(tmp_path, prop):
    d1 = tmp_path / "some_other_dir"
    shutil.copytree(DATA, d1)
    p1 = Propeller.from_uiuc_dir(d1, D)
    assert p1.name == "apce_11x7"   # from the file prefix
    d2 = tmp_path / "renamed"
    d2.mkdir()
    for f in DATA.glob("apce_11x7_*.txt"):
        (d2 / f.name.replace("apce_11x7", "myprop")).write_bytes(f.read_bytes())
    p2 = Propeller.from_uiuc_dir(d2, D, rpm_min=1500.0, rpm_max=8000.0)
    assert p2.name == "myprop" and (p2.rpm_min, p2.rpm_max) == (1500.0, 8000.0)
    j = np.linspace(0, 1.5, 31)
    for rpm in (2500.0, 4200.0, 5600.0, 7000.0):
        for p in (p1, p2):
            assert np.array(p.coefficients(j, rpm)) == pytest.approx(
                np.array(prop.coefficients(j, rpm)), abs=1e-15)


def _write(path: Path, header: str, rows) -> None:
    path.write_text(header + "\n" + "\n".join("  ".join(f"{x:.4f}" for x in r) for r in rows)
                    + "\n")


def _synthetic_dir(tmp_path: Path) -> Path:
    """Tiny UIUC-format propeller: CT = a - 0.12 J, CP = b - 0.04 J, a/b depending on rpm."""
    d = tmp_path / "synth"
    d.mkdir()

    def rows(a, b, js):
        return [(j, a - 0.12 * j, b - 0.04 * j, (a - 0.12 * j) * j / (b - 0.04 * j)) for j in js]

    # 2000 rpm split in a low-J and a high-J run (2000 and 2020 rpm, overlap 0.3-0.4)
    _write(d / "toy_r01_2000.txt", "J       CT       CP       eta", rows(0.10, 0.05, [0.1, 0.2, 0.3, 0.4]))
    _write(d / "toy_r02_2020.txt", "J       CT       CP       eta", rows(0.10, 0.05, [0.3, 0.4, 0.5, 0.6]))
    _write(d / "toy_r03_4000.txt", "J       CT       CP       eta", rows(0.12, 0.06, [0.1, 0.3, 0.5, 0.7]))
    _write(d / "toy_static_r00.txt", "RPM    CT       CP", [(1000, 0.09, 0.045), (5000, 0.13, 0.065)])
    (d / "toy_geom.txt").write_text("r/R c/R beta\n0.5 0.1 20\n")   # ignored
    return d


def test_synthetic_uiuc_directory(tmp_path):
    p = Propeller.from_uiuc_dir(_synthetic_dir(tmp_path), 0.2, rpm_min=500.0, rpm_max=6000.0)
    assert p.name == "toy"
    assert p.group_rpms == pytest.approx([2010.0, 4000.0])
    assert p.measured_rpm_range == (2000.0, 4020.0 - 20.0)
    # the data are linear in J, so the joined/PCHIP curve reproduces the line
    for j in (0.1, 0.25, 0.35, 0.45, 0.6):
        assert p.coefficients(j, 2010.0) == pytest.approx((0.10 - 0.12 * j, 0.05 - 0.04 * j),
                                                          abs=1e-9)
    # static J = 0 value interpolated at 2010 rpm: 0.09 + 0.04 * 1010/4000
    assert p.coefficients(0.0, 2010.0)[0] == pytest.approx(0.09 + 0.04 * 1010 / 4000, abs=1e-12)
    # linear in rpm between the curves
    assert p.coefficients(0.3, 3005.0)[0] == pytest.approx(0.5 * (0.064 + 0.084), abs=1e-9)
    # linear J extrapolation beyond 0.7 at 4000 rpm
    assert p.coefficients(0.9, 4000.0) == pytest.approx((0.12 - 0.108, 0.06 - 0.036), abs=1e-9)
    sol = p.solve_rpm_for_thrust(0.8, 10.0, 1.2)
    assert 500.0 < sol.rpm < 6000.0 and not sol.saturated
    assert p.evaluate(sol.rpm, 10.0, 1.2).thrust_n == pytest.approx(0.8, abs=1e-7)
    # at 6000 rpm, V = 10 m/s: n = 100 1/s, J = 0.5, CT = 0.12 - 0.06 = 0.06 (held 4000 curve)
    sat = p.solve_rpm_for_thrust(2.0, 10.0, 1.2)
    assert sat.saturated and sat.thrust_n == pytest.approx(0.06 * 1.2 * 100 ** 2 * 0.2 ** 4)


def test_synthetic_without_static_file_extrapolates_to_j0(tmp_path):
    d = _synthetic_dir(tmp_path)
    (d / "toy_static_r00.txt").unlink()
    p = Propeller.from_uiuc_dir(d, 0.2)
    assert p.coefficients(0.0, 4000.0) == pytest.approx((0.12, 0.06), abs=1e-9)


# ------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("name, text, match", [
    ("toy_r03_4000.txt", "J CT CP eta\n0.1 0.1 0.05 0.2\n0.2 abc 0.05 0.3\n", "not numeric"),
    ("toy_r03_4000.txt", "X CT CP eta\n0.1 0.1 0.05 0.2\n0.2 0.09 0.05 0.3\n", "header"),
    ("toy_r03_4000.txt", "J CT CP eta\n0.1 0.1 0.05 0.2\n", "at least 2"),
    ("toy_r03_4000.txt", "J CT CP eta\n0.1 0.1 0.05\n0.2 0.09\n", "finite numbers"),
    ("toy_r03_4000.txt", "", "empty"),
    ("toy_static_r00.txt", "RPM CT\n1000 0.1\n2000 0.1\n", "header"),
    ("toy_r03_4000.txt", "J CT CP eta\n0.1 0.1 0.05 0.2\n0.1 0.09 0.05 0.3\n", "repeated"),
])
def test_bad_data_file_raises_config_error_naming_file(tmp_path, name, text, match):
    d = _synthetic_dir(tmp_path)
    (d / name).write_text(text)
    with pytest.raises(ConfigError, match=match) as err:
        Propeller.from_uiuc_dir(d, 0.2)
    assert name in str(err.value)


def test_bad_directories(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        Propeller.from_uiuc_dir(tmp_path / "nope", 0.2)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no UIUC run files"):
        Propeller.from_uiuc_dir(tmp_path / "empty", 0.2)
    d = _synthetic_dir(tmp_path)
    shutil.copy(d / "toy_r03_4000.txt", d / "other_r09_4000.txt")
    with pytest.raises(ConfigError, match="several propellers"):
        Propeller.from_uiuc_dir(d, 0.2)


YAML_OK = ("data_dir: propellers/apce_11x7\nname: apce_11x7\ndiameter_m: 0.2794\n"
           "rpm_min: 1000\nrpm_max: 9000\n")


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.replace("diameter_m: 0.2794\n", ""), r"missing required key 'diameter_m'.*\[0.05, 2\] m"),
    (lambda s: s.replace("rpm_max: 9000", "rpm_max: 90000"), r"'rpm_max' = 90000 is outside.*\[200, 50000\] rpm"),
    (lambda s: s.replace("rpm_min: 1000", "rpm_min: 9500"), "rpm_min .* must be below rpm_max"),
    (lambda s: s.replace("data_dir: propellers/apce_11x7\n", ""), "missing required key 'data_dir'"),
    (lambda s: s + "rpm_maxx: 3\n", "unknown key"),
    (lambda s: s.replace("propellers/apce_11x7", "propellers/nothing_here"), "not found"),
    (lambda s: s.replace("diameter_m: 0.2794", "diameter_m: eleven"), "must be a number"),
])
def test_bad_yaml_raises_config_error(tmp_path, edit, match):
    f = tmp_path / "propeller.yaml"
    f.write_text(edit(YAML_OK))
    with pytest.raises(ConfigError, match=match) as err:
        Propeller.from_yaml(f)
    if "not found" not in match:
        assert str(f) in str(err.value)


def test_yaml_absolute_data_dir(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text(YAML_OK.replace("propellers/apce_11x7", str(_synthetic_dir(tmp_path))))
    p = Propeller.from_yaml(f)
    assert p.group_rpms == pytest.approx([2010.0, 4000.0])
