"""The README's figures tables are generated from the make targets' result files."""
import json

import pytest

from uav_prop_model.bench import figures

DEMO = {"sim_s": 3000.0, "wall_s": 57.4, "speed_x_real_time": 52.3, "final_soc_true": 0.1082,
        "final_soc_est": 0.1069, "soc_rmse_after_120s": 0.0037, "endurance_err_median_frac": 0.008,
        "endurance_err_p90_frac": 0.136, "endurance_bounds_cover_frac": 0.99,
        "messages_published": 285114, "lockstep_timeouts": 0}
REPRO = {"docile": {"final_soc": 0.196, "final_voltage_v": 10.95}, "dynamic": {"final_soc": 0.157}}
REAL = {"median": {k: {"median": v} for k, v in dict(
    valid_frac_airborne=1.0, soc_rmse_vs_coulomb=0.0011, soc_2sigma_coverage=1.0,
    voltage_rmse_airborne_v=0.062, soc_rest_gap=0.046, endurance_slope=-0.75).items()},
    "wall_s": 13.0, "jobs": 2}
BENCH = {"speed": {"solve_us": 19.0, "ekf_us": 27.2, "ekf_adaptive_us": 34.2,
                   "mission_x_realtime": 735.0, "mission_x_realtime_battery_ekf": 3965.0},
         "results": {"docile_nominal": {"uav_prop_ekf": {"soc_rmse": 4.1e-5,
                                                         "endurance_err_median": 0.0269}}},
         "targets": {"soc_rmse_max": 0.01, "endurance_err_median_max": 0.03,
                     "endurance_vs_px4_factor_min": 3.0, "cpu_vs_ukf_factor_min": 10.0,
                     "ekf_us_max": 50.0, "solve_us_max": 100.0, "mission_x_realtime_min": 5000.0},
         "assessment": {"uav_prop_ekf": {"a": {"soc_rmse_ok": True}, "b": {"soc_rmse_ok": False}},
                        "uav_prop_ekf_adaptive": {"a": {"soc_rmse_ok": True},
                                                  "b": {"soc_rmse_ok": True}},
                        "speed": {"ekf_us_ok": True, "solve_us_ok": True,
                                  "mission_x_realtime_ok": False}}}


def write(out, skip=None):
    for name, data in (("demo", DEMO), ("reproduce", REPRO), ("realdata", REAL), ("bench", BENCH)):
        if name == skip:
            continue
        path = out / figures.RESULT_FILES[name]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data))


def test_readme_sections_are_rewritten_from_the_results(tmp_path):
    write(tmp_path / "out")
    readme = tmp_path / "README.md"
    readme.write_text("# x\n<!-- figures:bench begin -->\nold\n<!-- figures:bench end -->\n"
                      "text\n<!-- figures:measured begin -->\nold\n<!-- figures:measured end -->\n")
    assert figures.main(["--readme", str(readme), "--out", str(tmp_path / "out")]) == 0
    text = readme.read_text()
    assert "old" not in text and "text" in text
    assert "52.3x real time" in text and "0.1082 / 0.1069" in text
    assert "19.0 us / 27.2 us / 34.2 us (adaptive/fixed 1.26" in text
    assert "| docile nominal | 0.00 / n/a / n/a / n/a | 2.69 / n/a / n/a / n/a |" in text
    assert "| SOC RMSE <= 1 point | fixed 1/2, adaptive 2/2 |" in text
    assert "| `mission_x_realtime` >= 5000 | 735x: no |" in text
    assert "valid airborne 100.0 %" in text and "endurance slope -0.75" in text
    assert text.count("UTC") >= 6     # every row dated


def test_a_missing_result_names_its_make_target(tmp_path):
    write(tmp_path / "out", skip="realdata")
    readme = tmp_path / "README.md"
    readme.write_text("<!-- figures:measured begin -->\n<!-- figures:measured end -->\n")
    with pytest.raises(SystemExit, match="make realdata"):
        figures.main(["--readme", str(readme), "--out", str(tmp_path / "out")])


def test_the_repository_readme_has_both_sections():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    for name in ("measured", "bench"):
        assert f"<!-- figures:{name} begin -->" in text and f"<!-- figures:{name} end -->" in text


def _generated_readme(tmp_path):
    write(tmp_path / "out")
    readme = tmp_path / "README.md"
    readme.write_text("<!-- figures:bench begin -->\n<!-- figures:bench end -->\n"
                      "<!-- figures:measured begin -->\n<!-- figures:measured end -->\n")
    assert figures.main(["--readme", str(readme), "--out", str(tmp_path / "out")]) == 0
    return readme


def test_every_figure_row_states_its_noise(tmp_path):
    text = _generated_readme(tmp_path).read_text()
    rows = [ln for ln in text.splitlines() if ln.startswith("| ") and "---" not in ln
            and not ln.startswith(("| what ", "| scenario ", "| target "))]
    assert len(rows) == 6 + len(figures.BENCH_ROWS) + 7
    for ln in rows:
        assert "last digit ±" in ln or "x/2 (machine load)" in ln, ln


def test_figures_check_passes_within_the_noise_and_names_what_moved(tmp_path, monkeypatch,
                                                                     capsys):
    readme = _generated_readme(tmp_path)
    args = ["--readme", str(readme), "--out", str(tmp_path / "out"), "--check"]
    assert figures.main(args) == 0
    speed = dict(BENCH["speed"])
    # a speed within x/2 and an accuracy figure within its last digit: still matching
    monkeypatch.setitem(BENCH, "speed", dict(speed, mission_x_realtime=735.0 * 1.8))
    monkeypatch.setitem(DEMO, "final_soc_est", 0.1070)
    write(tmp_path / "out")
    assert figures.main(args) == 0
    # an accuracy figure that moved, and a speed off by more than x2: both named, exit 1
    monkeypatch.setitem(DEMO, "final_soc_est", 0.1100)
    monkeypatch.setitem(BENCH, "speed", dict(speed, ekf_us=27.2 * 2.5))
    write(tmp_path / "out")
    capsys.readouterr()
    assert figures.main(args) == 1
    moved = [ln for ln in capsys.readouterr().out.splitlines() if "MOVED" in ln]
    assert any("0.1069 -> 0.1100" in ln for ln in moved)
    assert any("27.2 -> 68.0" in ln for ln in moved)
    assert len(moved) == 3     # the solve/EKF row, the ekf_us target row and the demo row


def test_the_repository_readme_figures_state_their_noise():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    body = text[text.index("<!-- figures:measured begin -->"):
                text.index("<!-- figures:measured end -->")]
    assert figures._rows(body), "no figure row with a stated noise in the README"
