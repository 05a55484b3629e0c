"""The ``main()`` of every node process: init, spin, clean shutdown on SIGINT/SIGTERM.

rclpy's EventsExecutor (2-5x faster than the SingleThreadedExecutor here,
TOOLCHAIN.md) does not return from ``spin()`` or
``spin_until_future_complete()`` on a signal (measured: it neither reacts to
rclpy's own handler nor lets a Python handler run). So the process handles
SIGINT and SIGTERM itself, a handler completes the node's ``done`` future,
and the node is spun in short slices (:func:`lss_ros.spin_slices.spin`, bounded
also while a reader is flooded), in a loop that checks it (``spin_once`` per
event costs ~30 µs of Python per event, measured).

The first SIGINT or SIGTERM starts the orderly end; from then on both signals
have their default action again, so a second one (the launcher's escalation to
SIGTERM, a second Ctrl-C relayed by lss run) ends the process at once even when
its shutdown is blocked in a call that holds the GIL (seen: Fast DDS
shared-memory locks in ``destroy_node``), where no Python handler would run.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

#: Wall seconds between wake-ups that let a pending signal handler run.
WAKE_PERIOD = 0.2
#: Wall seconds a finishing node waits for its reliable readers to acknowledge what it published.
ACK_WAIT = 3.0
#: The same after a failure (a non-zero exit code).
FAILED_ACK_WAIT = 0.2


def _wait_for_readers(nodes, timeout: float) -> None:
    """Block until every reliable reader has acknowledged every sample of ``nodes``' publishers.

    A run ends when the manager is done; a reader that is slower than the
    run (a recorder, a test's collector, ``ros2 topic echo``) would lose the
    samples still in flight when the writers are destroyed.
    """
    import time

    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout  # one budget for all: a dead reader must not stall each writer
    for n in nodes:
        for publisher in list(n.publishers):
            left = deadline - time.monotonic()
            if left <= 0:
                return
            try:
                publisher.wait_for_all_acked(Duration(seconds=left))
            except Exception:  # a publisher already destroyed, or a middleware without the call
                continue


def run_node(factory: Callable, program: str, args=None, linger: float = 0.0, pass_executor: bool = False) -> int:
    """Create the node with ``factory()``, spin until ``node.done`` completes, shut down.

    The node must have a ``done`` attribute (an rclpy Future) whose result
    is the exit code. It may instead be a composition with ``nodes`` (all
    are spun), and it may have ``poll()`` (called between spins, the place
    to create nodes) and ``on_shutdown()``. With ``pass_executor`` the
    factory gets the executor. ``linger`` wall seconds of extra spinning
    after ``done`` let the last messages go out (exit code 0 only). Errors in the node's
    parameters or input (ValueError and the project's InputError) print one
    line and exit with 2.
    """
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    from lss_ros import spin_slices

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        executor = EventsExecutor()
        node = factory(executor) if pass_executor else factory()
        for n in getattr(node, "nodes", [node]):
            executor.add_node(n)
        poll = getattr(node, "poll", None)

        def on_signal(signum, frame):
            # A second signal must end the process whatever its shutdown is blocked in: the kernel's action.
            signal.signal(signal.SIGINT, signal.SIG_DFL)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            if not node.done.done():
                node.get_logger().info(f"{signal.Signals(signum).name}: shutting down")
                node.done.set_result(0)

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
        getattr(node, "nodes", [node])[0].create_timer(WAKE_PERIOD, lambda: None)
        node.done.add_done_callback(spin_slices.end_now)
        while not node.done.done():
            # Events are handled in C++ for up to WAKE_PERIOD, then Python runs
            # (pending signal handlers, poll) and the loop checks ``done``.
            spin_slices.spin(executor, WAKE_PERIOD)
            if poll is not None:
                poll()
        code = int(node.done.result() or 0)
        # A failed run does not linger: its last messages need no more than FAILED_ACK_WAIT (a plant
        # SIGKILL must end everything within seconds: docs/faults.md).
        if linger > 0 and code == 0:
            import time

            end = time.monotonic() + linger
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))
        # Every node, a controller stopped at the end of a run too: what it published reaches slow
        # readers (a recorder behind a flood) before its writers go. A failed run does not wait
        # long: a dead peer's readers stay matched until their lease expires. Nor does a node whose
        # parent (the manager that started it) is gone: the run is over, killed or failed.
        from lss_core.processes.parent import parent_gone, watched_parent

        orphan = parent_gone(watched_parent())
        _wait_for_readers(getattr(node, "nodes", [node]), ACK_WAIT if code == 0 and not orphan else FAILED_ACK_WAIT)
    except ValueError as exc:
        print(f"{program}: error: {exc}", file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            shutdown = getattr(node, "on_shutdown", None)
            if shutdown is not None:
                shutdown()
            for n in getattr(node, "nodes", [node]):
                n.destroy_node()
        rclpy.try_shutdown()
    return code
