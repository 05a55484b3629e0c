"""The launcher of a run (``lss launch`` of the run's launch file) and the signals that end it.

The launcher runs in a session of its own: a Ctrl-C on the terminal reaches
lss run only, which forwards one SIGINT (the launcher then shuts the graph
down in order; a second signal would make it escalate at once). It gets
SIGTERM if lss run dies, even by SIGKILL
(:func:`lss_core.processes.parent.die_with_parent`), so the graph still ends
in order.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Callable
from pathlib import Path

from lss_core.processes.parent import die_with_parent

#: Signals that end ``lss run``; each ends the graph in order, as Ctrl-C does.
ENDING_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: Wall s the launcher has to end the graph after an error in lss run itself, before SIGKILL.
LAUNCHER_GRACE = 30.0


def run_launcher(cmd: list[str], env: dict, log: Path, on_started: Callable[[], object] | None = None):
    """Run ``cmd`` (output to ``log``) until it exits, relaying :data:`ENDING_SIGNALS` to it as one SIGINT.

    ``on_started()`` runs once the launcher is started; what it returns is closed (``close()``) at
    the end, whatever happens. Returns (the launcher's exit status, the signals lss run received,
    what ``on_started`` returned).
    """
    received: list[int] = []  # the signals that ended lss run
    proc = None

    def on_signal(signum, _frame) -> None:
        received.append(signum)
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
