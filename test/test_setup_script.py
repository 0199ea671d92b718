"""Set-up stops with a message that says what is missing and how to get it."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SETUP = ROOT / "scripts" / "setup.sh"


def _run(env_extra, tmp_path):
    env = dict(os.environ)
    env.pop("VIRTUAL_ENV", None)
    env.update({"UAV_PROP_VENV": str(tmp_path / "venv"), "UAV_PROP_MODE": "venv"}, **env_extra)
    return subprocess.run(["bash", str(SETUP)], env=env, capture_output=True, text=True, timeout=300)


def test_wrong_python_version_is_reported(tmp_path):
    other = shutil.which("python3.11") or "/usr/bin/python3"
    res = _run({"PYTHON312": other}, tmp_path)
    assert res.returncode != 0
    assert "Python 3.12 was not found" in res.stderr
    assert "pyenv install 3.12" in res.stderr and "apt install python3.12" in res.stderr
    assert "Traceback" not in res.stderr


def test_failed_wheel_install_is_reported(tmp_path):
    res = _run({"PYTHON312": sys.executable if sys.version_info[:2] == (3, 12) else "",
                "PIP_INDEX_URL": "http://127.0.0.1:9/simple", "PIP_RETRIES": "0",
                "PIP_TIMEOUT": "2", "PIP_NO_CACHE_DIR": "1", "PIP_FIND_LINKS": ""}, tmp_path)
    assert res.returncode != 0
    assert "pip could not install the pinned requirements" in res.stderr
    assert "missing:" in res.stderr and "PIP_INDEX_URL" in res.stderr
    assert not (tmp_path / "venv" / ".uav_prop_requirements.sha256").exists(), \
        "a failed install must not be recorded as done"
