"""One supervised child process: start, exit, restart, and an ordered stop that escalates.

:class:`ChildProcess` holds a child's state; its owner drives it with the
wall-clock time (``time.monotonic()``, wall s) and decides what to print.
``lss launch`` (:mod:`lss_launch.supervisor`, a select loop over the
children's output) and the assembly manager (its controller processes and
controller hosts, from its timer) both do.

* Stop: :meth:`ChildProcess.stop` sends SIGINT; ``sigterm_timeout`` wall s
  later :meth:`ChildProcess.due` says ``"sigterm"``, and ``sigkill_timeout``
  s after the SIGTERM ``"sigkill"``. Without a SIGTERM step
  (``sigterm_timeout=None``) SIGKILL is due ``sigkill_timeout`` s after the
  SIGINT.
* Restart: a child that exits outside a stop is started again
  ``respawn_delay`` s later (:meth:`ChildProcess.schedule_restart`), at most
  ``respawn_max_retries`` times (-1: no limit).
* Signals go to the child's process group when it leads one
  (``own_group``), else to the child alone.

:func:`stop_children` is the blocking form for a program that is ending.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class StopPolicy:
    """How long a stopping child may take: wall s after SIGINT before SIGTERM (None: no SIGTERM step),
    then wall s before SIGKILL."""

    sigterm_timeout: float | None = 5.0
    sigkill_timeout: float = 5.0


@dataclass(frozen=True)
class RestartPolicy:
    """Whether a child that exits on its own is started again, after how many wall s, how often (-1: always)."""

    respawn: bool = False
    delay: float = 0.0
    max_retries: int = -1


class ChildProcess:
    """A child's command, policies and state (see the module docstring)."""

    def __init__(
        self,
        cmd: Sequence[str],
        *,
        own_group: bool = False,
        preexec: Callable[[], None] | None = None,
        restart: RestartPolicy = RestartPolicy(),
        stop: StopPolicy = StopPolicy(),
    ) -> None:
        self.cmd = list(cmd)
        self.own_group = own_group
        self.preexec = preexec
        self.restart = restart
        self.stop_policy = stop
        self.popen: subprocess.Popen | None = None
        self.pid: int | None = None
        self.running = False
        #: Exited for good: no restart is pending.
        self.done = False
        self.retries = 0
        self.respawn_at: float | None = None
        self.sigint_sent = False
        self.term_at: float | None = None
        self.kill_at: float | None = None
        #: A stop that needed SIGTERM or SIGKILL.
        self.escalated = False
        #: The process groups it led, one per start (own_group).
        self.pgids: list[int] = []

    def start(self, **popen_kwargs) -> subprocess.Popen:
        """Start the child (``subprocess.Popen`` keyword arguments: env, cwd, stdout, ...); OSError if it cannot be."""
        self.sigint_sent = self.escalated = False
        self.term_at = self.kill_at = self.respawn_at = None
        self.popen = subprocess.Popen(self.cmd, preexec_fn=self.preexec, **popen_kwargs)
        self.pid, self.running, self.done = self.popen.pid, True, False
        if self.own_group:
            self.pgids.append(self.pid)
        return self.popen

    def send(self, sig: int) -> None:
        """``sig`` to the child (its group when it leads one); nothing if it is gone already."""
        if self.pid is None:
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            if self.own_group:
                os.killpg(self.pid, sig)
            else:
                os.kill(self.pid, sig)

    def poll(self) -> int | None:
        """The exit status if the child exited since the last call (it is then no longer running), else None."""
        if not self.running or self.popen is None:
            return None
        code = self.popen.poll()
        if code is not None:
            self.running = False
        return code

    def exit_was_our_stop(self, code: int) -> bool:
        """Whether exit status ``code`` is the child ending on our SIGINT, with no escalation."""
        return self.sigint_sent and not self.escalated and code in (-signal.SIGINT, 128 + signal.SIGINT)

    def schedule_restart(self, now: float) -> bool:
        """After an exit outside a stop: True if the policy starts it again (at :attr:`respawn_at`), else it is done."""
        policy = self.restart
        if policy.respawn and (policy.max_retries < 0 or self.retries < policy.max_retries):
            self.retries += 1
            self.respawn_at = now + max(0.0, policy.delay)
            return True
        self.done = True
        return False

    def stop(self, now: float) -> bool:
        """Begin an ordered stop: SIGINT now (a restart still pending is cancelled). False if it was not running."""
        if self.respawn_at is not None and not self.running:
            self.respawn_at = None
            self.done = True
        if not self.running:
            return False
        self.send(signal.SIGINT)
        self.sigint_sent = True
        if self.stop_policy.sigterm_timeout is None:
            self.kill_at = now + self.stop_policy.sigkill_timeout
        else:
            self.term_at = now + self.stop_policy.sigterm_timeout
        return True

    def terminate(self, now: float) -> None:
        """SIGTERM now; SIGKILL is due ``sigkill_timeout`` s later."""
        self.send(signal.SIGTERM)
        self.escalated = True
        self.term_at = None
        self.kill_at = now + self.stop_policy.sigkill_timeout

    def kill(self) -> None:
        """SIGKILL now."""
        self.send(signal.SIGKILL)
        self.escalated = True
        self.kill_at = None

    def due(self, now: float) -> str | None:
        """What is due at ``now`` and not done yet: ``"sigkill"``, ``"sigterm"``, ``"respawn"`` or None."""
        if self.running and self.kill_at is not None and now >= self.kill_at:
            return "sigkill"
        if self.running and self.term_at is not None and now >= self.term_at:
            return "sigterm"
        if not self.running and self.respawn_at is not None and now >= self.respawn_at:
            return "respawn"
        return None

    def deadline(self) -> float | None:
        """The earliest time something becomes due (None: nothing pending)."""
        times = [t for t in (self.term_at, self.kill_at, self.respawn_at) if t is not None]
        return min(times) if times else None


def stop_children(children: Sequence[ChildProcess], clock=time.monotonic) -> None:
    """Stop every running child in order and wait until all have exited, escalating as their policies say."""
    now = clock()
    for child in children:
        child.stop(now)
    while True:
        running = [c for c in children if c.running and c.poll() is None]
        if not running:
            return
        now = clock()
        for child in running:
            action = child.due(now)
            if action == "sigkill":
                child.kill()
            elif action == "sigterm":
                child.terminate(now)
        deadlines = [d for d in (c.deadline() for c in running) if d is not None]
        wait = min([0.05, *(max(0.0, d - now) for d in deadlines)])
        with contextlib.suppress(subprocess.TimeoutExpired):
            running[0].popen.wait(wait)
