"""Waiting on events in the system tests: a message, a process exit, a line in a file.

Every wait has a timeout; when what it waits for does not happen in time it
raises an AssertionError naming what and after how long. None waits a fixed time:

- ``wait_for`` blocks on a ``threading.Condition`` that the state's producer
  notifies on every change (the collector notifies per message it receives);
- ``wait_for_exit`` and ``wait_for_processes_gone`` block in ``poll()`` on
  pidfds, which become readable when the process ends (children and other
  processes alike), then reap children with ``Popen.wait``;
- ``wait_for_file`` is the one place that polls (see there why).
"""

import os
import select
import threading
import time
from collections.abc import Callable, Iterable
from pathlib import Path


def _timed_out(what: str, waited: float, detail: Callable[[], str] | None = None) -> AssertionError:
    text = f"{what}: did not happen within {waited:.1f} s"
    if detail is not None:
        text += "\n" + detail()
    return AssertionError(text)


def wait_for(
    condition: threading.Condition,
    predicate: Callable[[], bool],
    timeout: float,
    what: str,
    detail: Callable[[], str] | None = None,
) -> None:
    """Block until ``predicate()`` is true; it is checked each time ``condition`` is notified.

    The predicate runs with the condition's lock held, so it may read the state
    the notifier guards.
    """
    t0 = time.monotonic()
    with condition:
        if not condition.wait_for(predicate, timeout):
            raise _timed_out(what, time.monotonic() - t0, detail)


def _wait_pids(pids: Iterable[int], deadline: float) -> set:
    """Block until each of ``pids`` has ended (or the deadline); return those still running."""
    fds = {}
    try:
        for pid in pids:
            try:
                fds[os.pidfd_open(pid)] = pid
            except ProcessLookupError:  # already gone
                continue
        poller = select.poll()
        for fd in fds:
            poller.register(fd, select.POLLIN)
        running = set(fds)
        while running:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            for fd, _event in poller.poll(left * 1000):
                poller.unregister(fd)
                running.discard(fd)
        return {fds[fd] for fd in running}
    finally:
        for fd in fds:
            os.close(fd)


def wait_for_exit(
    procs: list, timeout: float, what: str = "the processes' exit", detail: Callable[[], str] | None = None
) -> list:
    """Block until every ``subprocess.Popen`` of ``procs`` has exited; return their exit codes."""
    t0 = time.monotonic()
    running = _wait_pids([p.pid for p in procs if p.poll() is None], t0 + timeout)
    if running:
        names = ", ".join(" ".join(map(str, p.args))[-80:] for p in procs if p.pid in running)
        raise _timed_out(f"{what} (still running: {names})", time.monotonic() - t0, detail)
    return [p.wait() for p in procs]  # all have ended: this only reaps them


def wait_for_processes_gone(list_pids: Callable[[], list], timeout: float, what: str) -> None:
    """Block until ``list_pids()`` is empty: wait for the exit of those it lists, then ask again
    (a process may have started meanwhile)."""
    t0 = time.monotonic()
    while pids := list_pids():
        running = _wait_pids(pids, t0 + timeout)
        if running:
            raise _timed_out(f"{what} (still running: pids {sorted(running)})", time.monotonic() - t0)


def wait_for_file(path: Path, text: str, timeout: float, interval: float = 0.1) -> str:
    """Block until the file ``path`` exists and contains ``text``; return its content.

    The single place in the system tests that polls: the file is written by a
    process the test does not own the output of (``lss run`` writes the
    launcher's output to ``launch.log`` itself), and the standard library has
    no file-change notification (no inotify), so the file is read again every
    ``interval`` seconds.
    """
    t0 = time.monotonic()
    tick = threading.Event()  # never set: its wait() is the polling interval
    while True:
        if path.is_file():
            content = path.read_text(errors="replace")
            if text in content:
                return content
        if time.monotonic() - t0 >= timeout:
            raise _timed_out(f"{text!r} in {path}", time.monotonic() - t0)
        tick.wait(interval)
