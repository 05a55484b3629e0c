"""Fixtures for the launch tests (helpers in launch_helpers.py)."""

from __future__ import annotations

import contextlib
import os
import signal

import pytest
from launch_helpers import FakeWorld, wait_gone


@pytest.fixture()
def world(tmp_path, monkeypatch):
    """A fake prefix on AMENT_PREFIX_PATH; at the end, asserts that no process it started survives."""
    w = FakeWorld(tmp_path)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(w.prefix))
    yield w
    for p in w.launchers:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=5)
    pids = [pid for pids in w.pids().values() for pid in pids]
    alive = wait_gone(pids)
    for pid in alive:  # never leave anything behind, even when failing
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
    assert not alive, f"processes survived the test: {alive}"
