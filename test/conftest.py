"""Shared pytest fixtures: an isolated rclpy context per test that needs ROS."""
import os
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the tests use the sources directly (scripts/env.sh does the same for the make targets)
sys.path.insert(0, str(ROOT / "src" / "uav_prop_model"))
os.environ.setdefault("UAV_PROP_CONFIG_DIR", str(ROOT / "config"))
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def rclpy_context():
    """A fresh rclpy context (init/shutdown around the test), isolated from other tests."""
    rclpy = pytest.importorskip("rclpy")
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


# Test files that start DDS participants (rclpy.init, node processes, the demo, a replay into a
# live graph) run one after another on one pytest-xdist worker (``make test`` runs two): they
# pick their ROS domains from the pid, and two of them at once could share one. Everything
# else spreads over the workers.
_DDS_USE = re.compile(r"rclpy\.init\(|ROS_DOMAIN_ID|rclpy_context|create_node|cli\.demo|"
                      r"[\"']demo[\"']|bringup|launch_ros|[\"']ros2[\"']|_node[\"']|replay|"
                      r"[\"']record[\"']")
_dds_files: dict = {}


def _uses_dds(path: Path) -> bool:
    if path not in _dds_files:
        _dds_files[path] = bool(_DDS_USE.search(path.read_text(errors="replace")))
    return _dds_files[path]


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _uses_dds(Path(item.path)):
            item.add_marker(pytest.mark.xdist_group("dds"))
