"""Fixtures of the rclpy-level tests."""

import pytest


@pytest.fixture()
def context():
    """An rclpy context of the test's own (its DDS participant), shut down after it."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    ctx.try_shutdown()
