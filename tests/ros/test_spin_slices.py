"""A process's spin slice ends on time while one of its readers is flooded (lss_ros.spin_slices).

Two forger processes (tests/system/forger.py) publish forged assembly states as fast as they go; this
process reads them through an AuthenticReader whose check costs 300 µs a sample, so samples come faster
than it takes them (as a controller host's reader on a loaded machine). rclpy 7.1.6's
``EventsExecutor.spin_until_future_complete(future, timeout_sec=0.2)`` then does not return while the
flood lasts: a host created no controller, and a run never reached step 0. A slice of
``spin_slices.spin`` returns within a callback or two of its time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

msgs = pytest.importorskip("lss_msgs.msg")

from lss_ros import ros_graph, spin_slices  # noqa: E402
from lss_ros.authentic_reader import AuthenticReader  # noqa: E402

FORGER = Path(__file__).parents[1] / "system" / "forger.py"
#: Wall s one refused sample costs the reader (it takes about 3,300 a second; two forgers send more).
CHECK_COST = 300e-6
SLICE = 0.2
#: Wall s the forgers flood.
FLOOD_S = 15


def _slow_refusal(_data: bytes):
    end = time.perf_counter() + CHECK_COST
    while time.perf_counter() < end:
        pass
    return None


def _spin_lengths(spin, count: int) -> list[float]:
    lengths = []
    for _ in range(count):
        start = time.monotonic()
        spin()
        lengths.append(time.monotonic() - start)
    return lengths


def test_a_flooded_reader_does_not_hold_a_spin_slice(context):
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    env = dict(os.environ)
    forgers = [
        subprocess.Popen(
            [sys.executable, str(FORGER), "state", env["ROS_DOMAIN_ID"], "6000", str(FLOOD_S), "-1"],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        for _ in range(2)
    ]
    node = None
    try:
        for f in forgers:
            assert f.stdout.readline().strip() == "started"
        import rclpy

        node = rclpy.create_node("spin_slice_probe", namespace=ros_graph.NAMESPACE, context=context)
        reader = AuthenticReader(
            node,
            msgs.AssemblyState,
            ros_graph.ASSEMBLY_STATE_TOPIC,
            ros_graph.qos_profiles()["assembly_state_reader"],
            _slow_refusal,
            lambda _v: None,
            "assembly state",
        )
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 20
        while reader.rejected < 5000 and time.monotonic() < deadline:  # the flood is here, and a backlog
            spin_slices.spin(executor, SLICE)
        assert reader.rejected >= 5000, reader.rejected

        before = reader.rejected
        sliced = _spin_lengths(lambda: spin_slices.spin(executor, SLICE), 10)
        assert reader.rejected - before >= 1000  # it was flooded all along
        # Each slice ends at the end of the callback running at its time (up to 1000 samples taken at once).
        assert max(sliced) < SLICE + 1000 * CHECK_COST + 0.5, sliced

        # What the slices mend: the executor's own timeout waits for the flood (its spin lasted the rest of
        # the forgers' FLOOD_S here).
        assert all(f.poll() is None for f in forgers), "the flood ended before the plain spin was measured"
        start = time.monotonic()
        executor.spin_until_future_complete(Future(), timeout_sec=SLICE)
        plain = time.monotonic() - start
        assert plain > 2.0, f"the plain spin returned after {plain:.2f} s under the flood: the slices mend nothing"
    finally:
        for f in forgers:
            f.kill()
            f.wait(timeout=10)
        if node is not None:
            node.destroy_node()
