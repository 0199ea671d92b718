"""bench.compare_runs: two runs' result files compared value by value (a refactor's check)."""
import json
import math

from uav_prop_model.bench import compare_runs

SUMMARY = {"final_soc_true": 0.1082, "soc_rmse_after_120s": 0.0037, "wall_s": 57.4,
           "status": "ok", "per_leg": [0.1, math.nan], "speed_x_real_time": 52.3}


def write(out, summary):
    path = out / "demo" / "summary.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary))


def test_the_same_run_twice_is_the_same(tmp_path, capsys):
    write(tmp_path / "a", SUMMARY)
    write(tmp_path / "b", dict(SUMMARY, wall_s=80.0, speed_x_real_time=40.0))   # not figures
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 0
    assert "demo/summary.json: 5 values compared, 0 differ" in capsys.readouterr().out


def test_a_changed_figure_is_found_and_fails(tmp_path, capsys):
    write(tmp_path / "a", SUMMARY)
    write(tmp_path / "b", dict(SUMMARY, soc_rmse_after_120s=0.0038, status="degraded"))
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b")]) == 1
    out = capsys.readouterr().out
    assert "2 differ" in out and "soc_rmse_after_120s: 0.0037 -> 0.0038" in out
    # within a stated tolerance a float difference is the same; a changed string never is
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b"), "--rel-tol", "0.1"]) == 1
    write(tmp_path / "b", dict(SUMMARY, soc_rmse_after_120s=0.0038))
    assert compare_runs.main([str(tmp_path / "a"), str(tmp_path / "b"), "--rel-tol", "0.1"]) == 0


def test_a_missing_key_or_item_is_a_difference():
    n, diffs = compare_runs.compare_values({"a": [1, 2]}, {"a": [1, 2, 3], "b": 1})
    assert {d[1].split(":")[0] for d in diffs} == {".a", ".b"}
