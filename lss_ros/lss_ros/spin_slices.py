"""Spins of an executor bounded in wall time, also while a reader is flooded.

A process spins its EventsExecutor in slices (:func:`spin`) and does its own
work between them: a controller host creates the controllers it was asked to
load, the plant reads lost controllers' topics again, a signal's handler runs.
rclpy 7.1.6's ``EventsExecutor.spin_until_future_complete(future,
timeout_sec)`` returns at its timeout only once no event waits: while samples
come faster than a reader takes them (a peer without the run's key flooding a
run channel on a loaded machine) it did not return for the whole flood
(measured: one return in a 24 s flood of 12,000 forged states a second, the
reader taking 5,000 a second), so a controller host created no controller and
the run never reached step 0 (``the controllers did not appear``).

A slice therefore waits on a future of its own, and a callback that may be one
of a flood's (:class:`lss_ros.authentic_reader.AuthenticReader`'s) calls
:func:`due`, which completes that future once the slice's time is up: the same
flood then let the loop run every 0.2-0.8 s. :func:`end_now` ends the running
slice at once (the node's ``done`` completed).

One executor loop per process (``lss_ros.node_runtime.run_node``; a host
spins inside its ``poll``, between that loop's slices), so the running slice is
module state.
"""

from __future__ import annotations

import time

#: The running slice: its future and the monotonic time (s) it is due; None between slices.
_running: list = [None, 0.0]


def spin(executor, timeout_sec: float) -> None:
    """Spin ``executor`` for ``timeout_sec`` wall s (less after :func:`end_now`, more by at most one callback
    of a flooded reader that calls :func:`due`)."""
    from rclpy.task import Future

    outer = list(_running)
    piece = Future()
    _running[:] = [piece, time.monotonic() + timeout_sec]
    try:
        executor.spin_until_future_complete(piece, timeout_sec=timeout_sec)
    finally:
        _running[:] = outer


def due() -> None:
    """End the running slice if its time is up (called at the end of a callback that a flood may repeat)."""
    piece, until = _running
    if piece is not None and not piece.done() and time.monotonic() >= until:
        piece.set_result(None)


def end_now(*_args) -> None:
    """End the running slice at once (usable as a future's done callback)."""
    piece = _running[0]
    if piece is not None and not piece.done():
        piece.set_result(None)
