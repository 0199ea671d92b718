"""The files that carry parameter defaults (config/<node>.yaml, config/estimator.yaml,
docs/parameters.md) are the ones generated from the declarations (uav_prop_model.params.Param):
nothing is edited by hand, so no copy of a default can drift."""
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from uav_prop_model.cli.params_files import generated_files, main  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def test_committed_files_are_the_generated_ones():
    files = generated_files(ROOT / "config", ROOT / "docs")
    stale = [str(p) for p, text in files.items() if not p.exists() or p.read_text() != text]
    assert not stale, f"{stale}: run python -m uav_prop_model.cli.params_files"


def test_check_mode_reports_a_stale_file(tmp_path, capsys):
    (tmp_path / "config").mkdir()
    (tmp_path / "docs").mkdir()
    args = ["--dir", str(tmp_path / "config"), "--docs", str(tmp_path / "docs")]
    assert main(args) == 0
    assert main(["--check", *args]) == 0
    path = tmp_path / "config" / "estimator.yaml"
    path.write_text(path.read_text().replace("gate_sigma: 5.0", "gate_sigma: 6.0"))
    assert main(["--check", *args]) == 1
    assert "estimator.yaml" in capsys.readouterr().err
