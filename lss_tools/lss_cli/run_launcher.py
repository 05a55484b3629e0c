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
