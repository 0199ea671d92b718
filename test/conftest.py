"""Shared pytest fixtures: an isolated rclpy context per test that needs ROS."""
import os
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
