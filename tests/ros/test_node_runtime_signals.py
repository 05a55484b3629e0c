"""A node process ends on its first SIGINT/SIGTERM in order, and on a second one at once.

Seen at N = 1000: the plant and the manager, stuck in their shutdown, ignored the launcher's SIGINT
for 5 s and its SIGTERM for 5 more and were killed. Here a node's shutdown blocks for a minute (as
one blocked in Fast DDS would); the second signal must end the process within a second, by the
signal's default action (which a call holding the GIL cannot hold up).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

NODE = """
import sys, time
from rclpy.task import Future
from lss_ros.node_runtime import run_node

class Node:
    def __init__(self):
        import rclpy
        self.node = rclpy.create_node("lss_test_blocked_shutdown")
        self.done = Future()
    def __getattr__(self, name):
        return getattr(self.node, name)
    @property
    def nodes(self):
        return [self.node]
    def on_shutdown(self):
        print("shutting down", flush=True)
        time.sleep(60)

print("spinning", flush=True)
sys.exit(run_node(Node, "blocked"))
"""


@pytest.mark.parametrize("second", [signal.SIGTERM, signal.SIGINT])
def test_a_second_signal_ends_a_node_whose_shutdown_blocks(second):
    proc = subprocess.Popen([sys.executable, "-c", NODE], stdout=subprocess.PIPE, text=True, env=os.environ)
    try:
        assert proc.stdout.readline().strip() == "spinning"
        time.sleep(1.0)  # into its spin loop, its handlers installed
        proc.send_signal(signal.SIGINT)
        assert proc.stdout.readline().strip() == "shutting down"
        t0 = time.monotonic()
        proc.send_signal(second)
        code = proc.wait(10)
        took = time.monotonic() - t0
        assert took < 1.0, f"the node took {took:.1f} s to end on the second signal"
        assert code == -second
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
