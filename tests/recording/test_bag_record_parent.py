"""``lss bag record`` ties its recorder to itself with the project's one die-with-parent code
(lss_core.processes.parent), not a copy of its own (issue 20 item 6): killed, its recorder still
finalizes the bag."""

from __future__ import annotations

import inspect
import os
import signal
import subprocess
import sys
import time

import pytest


def test_bag_record_uses_the_shared_die_with_parent():
    from lss_cli import bag

    source = inspect.getsource(bag)
    assert "prctl" not in source and "PR_SET_PDEATHSIG" not in source
    assert "from lss_core.processes.parent import die_with_parent" in source


def test_a_killed_lss_bag_record_still_finalizes_the_bag(tmp_path):
    pytest.importorskip("rclpy")
    out = tmp_path / "bag"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "bag", "record", "--out", str(out)],
        env=dict(os.environ),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not list(out.glob("*.mcap")):
            time.sleep(0.1)
        assert list(out.glob("*.mcap")), "the recorder did not start"
        os.kill(proc.pid, signal.SIGKILL)  # lss itself: no chance to forward anything
        proc.wait(10)
        end = time.monotonic() + 30
        while time.monotonic() < end and not (out / "metadata.yaml").is_file():
            time.sleep(0.1)
        assert (out / "metadata.yaml").is_file(), "the recorder did not finalize the bag after lss was killed"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
