"""The launcher of a run (``lss launch`` of the run's launch file) and the signals that end it.

The launcher runs in a session of its own: a Ctrl-C on the terminal reaches
lss run only, which forwards one SIGINT (the launcher then shuts the graph
down in order; a second signal would make it escalate at once). It gets
SIGTERM if lss run dies, even by SIGKILL
(:func:`lss_core.processes.parent.die_with_parent`), so the graph still ends
in order.

A launcher that has not ended :data:`ENDING_BUDGET` s after the first signal
is killed (SIGKILL); its processes die with it (PR_SET_PDEATHSIG), the
controllers with the manager. So a signal ends ``lss run`` and the graph within
10 s whatever they are blocked in, and lss run still prints its summary.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from lss_core.processes.parent import die_with_parent

#: Signals that end ``lss run``; each ends the graph in order, as Ctrl-C does.
ENDING_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Wall s the launcher has to end the graph after an error in lss run itself, before SIGKILL.
LAUNCHER_GRACE = 30.0
#: Wall s the launcher has to end the graph after the first ending signal, before SIGKILL: its own
#: escalation (SIGINT, 5 s, SIGTERM, 2 s, SIGKILL: lss_cli.run_config) and 1 s more.
ENDING_BUDGET = 8.0
#: Wall s the run's processes left behind by the launcher (a controller host still tearing down its
#: nodes after its manager was killed) get after the launcher's end, when no signal set a deadline.
ORPHAN_GRACE = 3.0
#: prctl option: orphaned descendants are reparented to this process, not to init (linux/prctl.h).
PR_SET_CHILD_SUBREAPER = 36


def run_launcher(
    cmd: list[str],
    env: dict,
    log: Path,
    on_started: Callable[[], object] | None = None,
    ending_budget: float = ENDING_BUDGET,
):
    """Run ``cmd`` (output to ``log``) until it exits, relaying :data:`ENDING_SIGNALS` to it as SIGINT.

    Each signal is relayed (a second one makes the launcher escalate at once); ``ending_budget`` wall s
    after the first, a launcher still running is killed with its process group.

    ``on_started()`` runs once the launcher is started; what it returns is closed (``close()``) at
    the end, whatever happens. Returns (the launcher's exit status, the signals lss run received,
    what ``on_started`` returned).
    """
    received: list[int] = []  # the signals that ended lss run
    proc = None
    deadline = []  # monotonic s by which the launcher must have ended (set by the first signal)

    def on_signal(signum, _frame) -> None:
        received.append(signum)
        if not deadline:
            deadline.append(time.monotonic() + ending_budget)
        if proc is not None and proc.poll() is None:
            # one SIGINT: the launcher shuts the graph down in order; a second signal makes it escalate
            with contextlib.suppress(ProcessLookupError):
                proc.send_signal(signal.SIGINT)

    previous = {s: signal.getsignal(s) for s in ENDING_SIGNALS}
    started = None
    _become_subreaper()
    ours = set(_children_of(os.getpid()))  # lss run's own children (its monitor), not the run's
    try:
        for s in ENDING_SIGNALS:
            signal.signal(s, on_signal)
        with open(log, "wb") as out:
            proc = subprocess.Popen(
                cmd,
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
                preexec_fn=die_with_parent(signal.SIGTERM),
            )
            if received:  # a signal came before the launcher existed
                on_signal(received[-1], None)
            started = on_started() if on_started is not None else None
            while True:
                try:
                    proc.wait(0.2 if deadline else None)
                    break
                except subprocess.TimeoutExpired:
                    if time.monotonic() >= deadline[0]:
                        _kill_tree(proc.pid)
                        with open(log, "ab") as out_log:
                            out_log.write(
                                f"[ERROR] [lss run]: the launcher did not end {ending_budget:g} s after "
                                f"{signal.Signals(received[0]).name}: killed (SIGKILL)\n".encode()
                            )
                        proc.wait()
                        break
                except KeyboardInterrupt:  # pragma: no cover - the handler replaces it
                    on_signal(signal.SIGINT, None)
            _end_orphans(ours, deadline[0] if deadline else time.monotonic() + ORPHAN_GRACE, log)
    finally:
        if proc is not None and proc.poll() is None:  # an error in lss run itself: still end the graph
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(LAUNCHER_GRACE)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if started is not None:
            started.close()
        for s, h in previous.items():
            signal.signal(s, h)
    return proc.returncode, received, started


def _kill_tree(pid: int) -> None:
    """SIGKILL process ``pid``, its group and every descendant (the graph's processes, controllers too)."""
    from lss_cli.process_cpu import descendants

    tree = descendants(pid)
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pid, signal.SIGKILL)
    for child in tree:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(child, signal.SIGKILL)


def _become_subreaper() -> None:
    """Make lss run the child subreaper of its graph: a process whose parent dies (a controller host whose
    manager was killed) becomes lss run's child, so lss run can still end it and reap it."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0)


def _children_of(pid: int) -> list[int]:
    from lss_cli.process_cpu import _children

    return _children(pid)


def _end_orphans(ours: set[int], deadline: float, log: Path) -> None:
    """End the run's processes the launcher left behind (reparented to lss run): SIGTERM when ``deadline``
    (monotonic s) comes, SIGKILL 1 s later; reaped. ``ours``: lss run's own children, left alone."""
    from lss_cli.process_cpu import descendants

    def orphans() -> list[int]:
        me = os.getpid()
        tree = [p for p in descendants(me) if p not in ours]
        for pid in tree:  # reap the ones that ended (zombies reparented to lss run)
            with contextlib.suppress(ChildProcessError, OSError):
                os.waitpid(pid, os.WNOHANG)
        return [p for p in descendants(me) if p not in ours and _alive(p)]

    left = orphans()
    if not left:
        return
    for sig, until in ((signal.SIGTERM, deadline), (signal.SIGKILL, deadline + 1.0)):
        while left and time.monotonic() < until:
            time.sleep(0.05)
            left = orphans()
        if not left:
            return
        with open(log, "ab") as out:
            out.write(
                f"[ERROR] [lss run]: {len(left)} process(es) of the run left after the launcher "
                f"({', '.join(map(str, left))}): {signal.Signals(sig).name}\n".encode()
            )
        for pid in left:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, sig)
    end = time.monotonic() + 2.0
    while orphans() and time.monotonic() < end:
        time.sleep(0.05)


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False
