"""Shared pytest fixtures: an isolated rclpy context per test that needs ROS."""
import os
import pytest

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
